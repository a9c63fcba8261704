/* client/session.c: a stream run to its end, with signals and --duration (see session.h). */
#include "session.h"

#include <stdio.h>
#include <string.h>

#include "output.h"
#include "report.h"

/* ---- Ending ---------------------------------------------------------------------------- */

/* The command's loop runs uv_run(UV_RUN_ONCE) until done. libuv 1.44 runs the due timers at
 * the top of a turn and then polls: when such a timer ends the session (an unsubscribe that
 * timed out, late because the process was descheduled), the poll that follows would wait for
 * ever on the still-open socket. uv_stop makes that poll return at once. */
static void finish(struct session *s)
{
    s->done = true;
    stream_stop_renewing(&s->st);
    uv_timer_stop(&s->duration);
    uv_signal_stop(&s->sigint);
    uv_signal_stop(&s->sigterm);
    uv_stop(&s->c->loop);
}

static void on_unsubscribed(struct session *s, enum conn_result r, const struct msg_reply *rep)
{
    if (r != CONN_REPLY) {
        report_no_reply(s->c, r, "unsubscribe");
        if (s->status == CLI_OK)
            s->status = CLI_ENOREPLY;
    } else if (rep->op != MSG_REPLY_ACK) {
        report_error(rep);
        if (s->status == CLI_OK)
            s->status = CLI_EDAEMON;
    } else if (s->a->verbose) {
        fprintf(stderr, "orientctl: unsubscribed\n");
    }
    finish(s);
}

static void start_unsubscribe(struct session *s)
{
    s->unsubscribing = true;
    int rc = stream_unsubscribe(&s->st);
    if (rc != 0) {
        fprintf(stderr, "orientctl: unsubscribe: %s\n", uv_strerror(rc));
        finish(s);
    }
}

void session_stop(struct session *s, int status)
{
    if (s->stopping) {
        /* A second Ctrl-C while the unsubscribe is in flight: stop waiting for it. */
        if (s->unsubscribing && !s->done)
            finish(s);
        return;
    }
    s->stopping = true;
    s->status = status;
    stream_stop_renewing(&s->st);
    uv_timer_stop(&s->duration);
    if (!s->c->pend.active) /* else the pending request's end starts the unsubscribe */
        start_unsubscribe(s);
}

void session_request_finished(struct session *s)
{
    if (s->stopping && !s->unsubscribing && !s->done)
        start_unsubscribe(s);
}

static void on_signal(uv_signal_t *sig, int signum)
{
    struct session *s = sig->data;
    if (s->a->verbose)
        fprintf(stderr, "orientctl: signal %d, unsubscribing\n", signum);
    session_stop(s, CLI_OK);
}

static void on_duration(uv_timer_t *t)
{
    session_stop(t->data, CLI_OK);
}

/* ---- The stream's events --------------------------------------------------------------- */

static void subscribed(struct session *s, enum conn_result r, const struct msg_reply *rep)
{
    s->answered = true;
    if (r != CONN_REPLY || rep->op != MSG_REPLY_SUBSCRIBED) {
        if (r != CONN_REPLY)
            report_no_reply(s->c, r, "subscribe");
        else
            report_error(rep);
        s->status = r != CONN_REPLY ? CLI_ENOREPLY : CLI_EDAEMON;
        finish(s);
        return;
    }
    if (s->a->tap && !rep->tap) { /* a daemon without taps took it for a subscription */
        fprintf(stderr, "orientctl: orientd at %s port %u does not tap (an older version?)\n",
                s->c->host, (unsigned)s->c->port);
        session_stop(s, CLI_EDAEMON); /* and unsubscribe what it granted */
        return;
    }
    if (s->a->verbose && rep->tap)
        fprintf(stderr, "orientctl: tapped for %g s, at most %g entries a second\n", rep->expires,
                rep->tap_rate);
    else if (s->a->verbose)
        fprintf(stderr, "orientctl: subscribed for %g s at %g Hz (every %u ticks)\n", rep->expires,
                rep->hz, (unsigned)rep->every);
    if (s->stopping) { /* a signal or the last frame came with the subscribed reply */
        stream_stop_renewing(&s->st);
        session_request_finished(s);
    } else if (s->a->duration > 0) {
        uv_timer_start(&s->duration, on_duration, (uint64_t)(s->a->duration * 1e3 + 0.5), 0);
    }
}

static void renew_failed(struct session *s, enum conn_result r, const struct msg_reply *rep)
{
    if (r != CONN_REPLY) {
        report_no_reply(s->c, r, "renewing the subscription");
        session_stop(s, CLI_ENOREPLY);
    } else {
        report_error(rep);
        session_stop(s, CLI_EDAEMON);
    }
}

static void on_event(struct stream *st, enum stream_event ev, enum conn_result r,
                     const struct msg_reply *rep, void *ctx)
{
    struct session *s = ctx;
    (void)st;
    if (ev == STREAM_SUBSCRIBED) {
        subscribed(s, r, rep);
    } else if (ev == STREAM_UNSUBSCRIBED) {
        on_unsubscribed(s, r, rep);
    } else if (ev == STREAM_ERROR) {
        /* Not an answer to our request (e.g. rate_limited): say so, keep watching. */
        fprintf(stderr, "orientctl: orientd sent error %s: ", msg_err_name(rep->code));
        out_text(stderr, rep->detail, strlen(rep->detail));
        fputc('\n', stderr);
    } else if (s->stopping) { /* a renewal ended while stopping */
        start_unsubscribe(s);
    } else if (ev == STREAM_RENEW_FAILED) {
        renew_failed(s, r, rep);
    } else if (s->a->verbose) {
        fprintf(stderr, "orientctl: subscription renewed for %g s\n", rep->expires);
    }
}

static void on_frame(struct stream *st, const char *buf, size_t len, const struct msg_reply *hdr,
                     void *ctx)
{
    struct session *s = ctx;
    (void)st;
    if (!s->stopping)
        s->on_frame(s, buf, len, hdr, s->ctx);
}

/* ---- Start ----------------------------------------------------------------------------- */

static int build_subscribe(const struct cli_args *a, struct msg_request *sub)
{
    memset(sub, 0, sizeof *sub);
    sub->op = MSG_OP_SUBSCRIBE;
    for (int i = a->glob_first; i < a->npos; i++) {
        size_t n = strlen(a->pos[i]);
        struct msg_glob *g = &sub->filters[sub->n_filters++];
        if (n == 0 || n > MSG_GLOB_MAX)
            return cli_usage_error(a, "GLOB must be 1 to %d bytes", MSG_GLOB_MAX);
        memcpy(g->text, a->pos[i], n + 1);
        g->len = (uint8_t)n;
    }
    sub->tap = a->tap;
    if (a->tap) /* a tap has no rate, space or velocities: every update as it arrives */
        return CLI_OK;
    sub->has_hz = a->hz > 0;
    sub->hz = a->hz;
    sub->sub_space = a->local ? MSG_SPACE_LOCAL : MSG_SPACE_WORLD;
    sub->velocity = a->velocity;
    return CLI_OK;
}

static void init_handles(struct session *s)
{
    uv_loop_t *loop = &s->c->loop;
    uv_timer_init(loop, &s->duration);
    uv_signal_init(loop, &s->sigint);
    uv_signal_init(loop, &s->sigterm);
    s->duration.data = s->sigint.data = s->sigterm.data = s;
    uv_signal_start(&s->sigint, on_signal, SIGINT);
    uv_signal_start(&s->sigterm, on_signal, SIGTERM);
}

static void close_handles(struct session *s)
{
    stream_close(&s->st);
    uv_close((uv_handle_t *)&s->duration, NULL);
    uv_close((uv_handle_t *)&s->sigint, NULL);
    uv_close((uv_handle_t *)&s->sigterm, NULL);
    uv_run(&s->c->loop, UV_RUN_NOWAIT); /* let the close callbacks run while s is alive */
}

int session_run(struct session *s, struct conn *c, const struct cli_args *a,
                session_frame_cb on_frame_cb, void *ctx)
{
    struct msg_request sub;
    memset(s, 0, sizeof *s);
    s->c = c;
    s->a = a;
    s->on_frame = on_frame_cb;
    s->ctx = ctx;
    int rc = build_subscribe(a, &sub);
    if (rc != CLI_OK)
        return rc;
    init_handles(s);
    stream_init(&s->st, c, &sub, on_frame, on_event, s);
    rc = stream_subscribe(&s->st);
    if (rc != 0) {
        c->last_error = rc;
        report_no_reply(c, CONN_FAILED, "subscribe");
        s->status = CLI_ENOREPLY;
    } else {
        while (!s->done)
            uv_run(&c->loop, UV_RUN_ONCE);
    }
    close_handles(s);
    return s->status;
}
