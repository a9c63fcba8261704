/* client/session.c: subscribe, renew, stop, unsubscribe (see session.h). */
#include "session.h"

#include <stdio.h>
#include <string.h>

#include "output.h"

/* ---- Ending ---------------------------------------------------------------------------- */

static void finish(struct session *s)
{
    s->done = true;
    uv_timer_stop(&s->renew);
    uv_timer_stop(&s->duration);
    uv_signal_stop(&s->sigint);
    uv_signal_stop(&s->sigterm);
}

static void on_unsubscribed(struct conn *c, enum conn_result r, const char *buf, size_t len,
                            const struct msg_reply *rep, void *ctx)
{
    struct session *s = ctx;
    (void)buf, (void)len;
    if (r != CONN_REPLY) {
        conn_report_no_reply(c, r, "unsubscribe");
        if (s->status == CLI_OK)
            s->status = CLI_ENOREPLY;
    } else if (rep->op != MSG_REPLY_ACK) {
        conn_report_error(rep);
        if (s->status == CLI_OK)
            s->status = CLI_EDAEMON;
    } else if (s->a->verbose) {
        fprintf(stderr, "orientctl: unsubscribed\n");
    }
    finish(s);
}

static void start_unsubscribe(struct session *s)
{
    struct msg_request req = {.op = MSG_OP_UNSUBSCRIBE};
    s->unsubscribing = true;
    int rc = conn_start(s->c, &req, on_unsubscribed, s);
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
    uv_timer_stop(&s->renew);
    uv_timer_stop(&s->duration);
    if (!s->c->pend.active) /* else the renewal's reply starts the unsubscribe */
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

/* ---- Renewal --------------------------------------------------------------------------- */

static void on_renew_timer(uv_timer_t *t);

/* after_s comes from the daemon's reply: clamped before the conversion to integer ms, which
 * is undefined behaviour out of range (and gave a renewal storm for 1e300 and 1e999). */
static void schedule_renewal(struct session *s, double after_s)
{
    double ms = after_s * 1e3;
    if (!(ms >= 1)) /* NaN too */
        ms = 1;
    if (ms > SESSION_RENEW_MAX_S * 1e3)
        ms = SESSION_RENEW_MAX_S * 1e3;
    uv_timer_start(&s->renew, on_renew_timer, (uint64_t)ms, 0);
}

/* A subscribed reply: remember what the daemon granted, renew before it runs out. */
static void granted(struct session *s, const struct msg_reply *rep)
{
    s->expires = rep->expires > 0 ? rep->expires : 1.0;
    s->hz = rep->hz;
    s->every = rep->every ? rep->every : 1;
    schedule_renewal(s, s->expires * (1.0 - SESSION_RENEW_FRACTION));
}

static void on_renewed(struct conn *c, enum conn_result r, const char *buf, size_t len,
                       const struct msg_reply *rep, void *ctx)
{
    struct session *s = ctx;
    (void)buf, (void)len;
    if (s->stopping) {
        start_unsubscribe(s);
        return;
    }
    if (r != CONN_REPLY) {
        conn_report_no_reply(c, r, "renewing the subscription");
        session_stop(s, CLI_ENOREPLY);
    } else if (rep->op != MSG_REPLY_SUBSCRIBED) {
        conn_report_error(rep);
        session_stop(s, CLI_EDAEMON);
    } else {
        if (s->a->verbose)
            fprintf(stderr, "orientctl: subscription renewed for %g s\n", rep->expires);
        granted(s, rep);
    }
}

static void on_renew_timer(uv_timer_t *t)
{
    struct session *s = t->data;
    if (s->c->pend.active) {
        uv_timer_start(&s->renew, on_renew_timer, SESSION_RETRY_MS, 0);
        return;
    }
    int rc = conn_start(s->c, &s->sub, on_renewed, s);
    if (rc != 0) {
        fprintf(stderr, "orientctl: renewing the subscription: %s\n", uv_strerror(rc));
        session_stop(s, CLI_ENOREPLY);
    }
}

/* ---- Frames and start ------------------------------------------------------------------ */

static void on_datagram(struct conn *c, const char *buf, size_t len, const struct msg_reply *rep,
                        void *ctx)
{
    struct session *s = ctx;
    (void)c;
    if (rep->op == MSG_REPLY_STATE) {
        if (!s->stopping)
            s->on_frame(s, buf, len, rep, s->ctx);
    } else if (rep->op == MSG_REPLY_ERROR) {
        /* Not an answer to our request (e.g. rate_limited): say so, keep watching. */
        fprintf(stderr, "orientctl: orientd sent error %s: ", msg_err_name(rep->code));
        out_text(stderr, rep->detail, strlen(rep->detail));
        fputc('\n', stderr);
    }
}

static int build_subscribe(struct session *s)
{
    const struct cli_args *a = s->a;
    memset(&s->sub, 0, sizeof s->sub);
    s->sub.op = MSG_OP_SUBSCRIBE;
    for (int i = 0; i < a->npos; i++) {
        size_t n = strlen(a->pos[i]);
        if (n == 0 || n > MSG_GLOB_MAX)
            return cli_usage_error(a, "GLOB must be 1 to %d bytes", MSG_GLOB_MAX);
        memcpy(s->sub.filters[i].text, a->pos[i], n + 1);
        s->sub.filters[i].len = (uint8_t)n;
    }
    s->sub.n_filters = (size_t)a->npos;
    s->sub.has_hz = a->hz > 0;
    s->sub.hz = a->hz;
    s->sub.sub_space = a->local ? MSG_SPACE_LOCAL : MSG_SPACE_WORLD;
    s->sub.velocity = a->velocity;
    return CLI_OK;
}

static void init_handles(struct session *s)
{
    uv_loop_t *loop = &s->c->loop;
    uv_timer_init(loop, &s->renew);
    uv_timer_init(loop, &s->duration);
    uv_signal_init(loop, &s->sigint);
    uv_signal_init(loop, &s->sigterm);
    s->renew.data = s->duration.data = s->sigint.data = s->sigterm.data = s;
    uv_signal_start(&s->sigint, on_signal, SIGINT);
    uv_signal_start(&s->sigterm, on_signal, SIGTERM);
}

static void close_handles(struct session *s)
{
    conn_cancel(s->c); /* a reply now must not reach a closed session */
    uv_close((uv_handle_t *)&s->renew, NULL);
    uv_close((uv_handle_t *)&s->duration, NULL);
    uv_close((uv_handle_t *)&s->sigint, NULL);
    uv_close((uv_handle_t *)&s->sigterm, NULL);
    uv_run(&s->c->loop, UV_RUN_NOWAIT); /* let the close callbacks run while s is alive */
}

int session_run(struct session *s, struct conn *c, const struct cli_args *a,
                session_frame_cb on_frame, void *ctx)
{
    memset(s, 0, sizeof *s);
    s->c = c;
    s->a = a;
    s->on_frame = on_frame;
    s->ctx = ctx;
    int rc = build_subscribe(s);
    if (rc != CLI_OK)
        return rc;
    init_handles(s);
    conn_set_datagram_handler(c, on_datagram, s);
    struct msg_reply rep;
    enum conn_result r = conn_call(c, &s->sub, NULL, 0, NULL, &rep);
    if (r != CONN_REPLY) {
        conn_report_no_reply(c, r, "subscribe");
        rc = CLI_ENOREPLY;
    } else if (rep.op != MSG_REPLY_SUBSCRIBED) {
        conn_report_error(&rep);
        rc = CLI_EDAEMON;
    } else {
        if (a->verbose)
            fprintf(stderr, "orientctl: subscribed for %g s at %g Hz (every %u ticks)\n",
                    rep.expires, rep.hz, (unsigned)rep.every);
        granted(s, &rep);
        if (s->stopping) { /* a signal or the last frame came with the subscribed reply */
            uv_timer_stop(&s->renew);
            session_request_finished(s);
        } else if (a->duration > 0)
            uv_timer_start(&s->duration, on_duration, (uint64_t)(a->duration * 1e3 + 0.5), 0);
        while (!s->done)
            uv_run(&c->loop, UV_RUN_ONCE);
        rc = s->status;
    }
    conn_set_datagram_handler(c, NULL, NULL);
    close_handles(s);
    return rc;
}
