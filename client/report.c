/* client/report.c: orientctl's messages about the connection (see report.h). */
#include "report.h"

#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "output.h"

void report_no_reply(const struct conn *c, enum conn_result result, const char *what)
{
    if (result == CONN_FAILED)
        fprintf(stderr,
                "orientctl: %s: cannot reach orientd at %s port %u (%s): %s; is orientd running "
                "there (orientd --port %u)?\n",
                what, c->host, (unsigned)c->port, c->peer_text, uv_strerror(c->last_error),
                (unsigned)c->port);
    else
        fprintf(stderr,
                "orientctl: %s: no answer from orientd at %s port %u (%s) within %u ms; is "
                "orientd running there (orientd --port %u)?\n",
                what, c->host, (unsigned)c->port, c->peer_text, c->timeout_ms, (unsigned)c->port);
}

void report_error(const struct msg_reply *rep)
{
    if (rep->op == MSG_REPLY_ERROR) {
        const char *d = rep->detail[0] ? rep->detail : msg_err_description(rep->code);
        fprintf(stderr, "orientctl: orientd answered error %s: ", msg_err_name(rep->code));
        out_text(stderr, d, strlen(d)); /* the daemon's words: never raw to a terminal */
        fputc('\n', stderr);
    } else
        fprintf(stderr, "orientctl: unexpected reply \"%s\" from orientd\n",
                msg_reply_op_name(rep->op));
}

void report_open_failed(const struct conn *c, const char *host, uint16_t port, int rc)
{
    const char *step = c->open_err ? c->open_err : "socket";
    if (strcmp(step, "loop") == 0)
        fprintf(stderr, "orientctl: cannot start the event loop: %s\n", uv_strerror(rc));
    else if (strcmp(step, "resolve") == 0)
        fprintf(stderr, "orientctl: cannot resolve host \"%.200s\" (port %u): %s\n", host,
                (unsigned)port, uv_strerror(rc));
    else
        fprintf(stderr, "orientctl: cannot open a UDP socket to %s port %u: %s\n", c->host,
                (unsigned)port, uv_strerror(rc));
}

static void print_trace(void *ctx, enum conn_trace what, enum msg_err err, const char *buf,
                        size_t len)
{
    int verbose = *(const int *)ctx;
    if (what == CONN_TRACE_MALFORMED) {
        fprintf(stderr, "orientctl: ignoring a malformed datagram (%s: %.*s)\n", msg_err_name(err),
                (int)len, buf);
    } else if (verbose < 2) {
        return;
    } else if (what == CONN_TRACE_CHALLENGE) {
        fprintf(stderr, "orientctl: answering the challenge with its cookie\n");
    } else {
        fprintf(stderr, "orientctl: %s ", what == CONN_TRACE_SEND ? ">" : "<");
        out_raw_line(stderr, buf, len > 2000 ? 2000 : len); /* escaped: it may be anything */
    }
}

void report_trace(struct conn *c, const int *verbose)
{
    if (*verbose <= 0)
        return;
    conn_set_trace(c, print_trace, (void *)verbose);
    if (*verbose >= 2)
        fprintf(stderr, "orientctl: %s port %u is %s\n", c->host, (unsigned)c->port, c->peer_text);
}

int report_ack(struct conn *c, enum conn_result r, const struct msg_reply *rep, const char *what)
{
    if (r != CONN_REPLY) {
        report_no_reply(c, r, what);
        return CLI_ENOREPLY;
    }
    if (rep->op != MSG_REPLY_ACK) {
        report_error(rep);
        return CLI_EDAEMON;
    }
    return CLI_OK;
}
