/* lib/stream.c: subscribe, renew, unsubscribe (see stream.h). */
#include "stream.h"

#include <string.h>

static void on_renew_timer(uv_timer_t *t);

/* after_s comes from the daemon's reply: clamped before the conversion to integer ms, which
 * is undefined behaviour out of range (and gave a renewal storm for 1e300 and 1e999). */
void stream_renew_after(struct stream *s, double after_s)
{
    double ms = after_s * 1e3;
    if (!(ms >= 1)) /* NaN too */
        ms = 1;
    if (ms > STREAM_RENEW_MAX_S * 1e3)
        ms = STREAM_RENEW_MAX_S * 1e3;
    uv_update_time(&s->c->loop); /* from now, not from the loop's last turn */
    uv_timer_start(&s->renew, on_renew_timer, (uint64_t)ms, 0);
}

void stream_stop_renewing(struct stream *s)
{
    uv_timer_stop(&s->renew);
}

/* A subscribed reply: remember what the daemon granted, renew before it runs out. */
static void granted(struct stream *s, const struct msg_reply *rep)
{
    s->expires = rep->expires > 0 ? rep->expires : 1.0;
    s->hz = rep->hz;
    s->every = rep->every ? rep->every : 1;
    stream_renew_after(s, s->expires * (1.0 - STREAM_RENEW_FRACTION));
}

/* The pending request just ended: did it need a fresh cookie? (conn keeps the pending
 * request's record until the next one starts.) */
static void note_cookie(struct stream *s, enum conn_result r)
{
    s->new_cookie = r == CONN_REPLY && (s->c->pend.challenges > 0 || s->c->pend.cookie_retry);
}

static void on_subscribed(struct conn *c, enum conn_result r, const char *buf, size_t len,
                          const struct msg_reply *rep, void *ctx)
{
    struct stream *s = ctx;
    (void)c, (void)buf, (void)len;
    note_cookie(s, r);
    if (r == CONN_REPLY && rep->op == MSG_REPLY_SUBSCRIBED)
        granted(s, rep);
    s->on_event(s, STREAM_SUBSCRIBED, r, rep, s->ctx);
}

static void on_renewed(struct conn *c, enum conn_result r, const char *buf, size_t len,
                       const struct msg_reply *rep, void *ctx)
{
    struct stream *s = ctx;
    (void)c, (void)buf, (void)len;
    note_cookie(s, r);
    if (r == CONN_REPLY && rep->op == MSG_REPLY_SUBSCRIBED) {
        granted(s, rep);
        s->on_event(s, STREAM_RENEWED, r, rep, s->ctx);
    } else {
        s->on_event(s, STREAM_RENEW_FAILED, r, rep, s->ctx);
    }
}

static void on_renew_timer(uv_timer_t *t)
{
    struct stream *s = t->data;
    if (s->c->pend.active) {
        uv_timer_start(&s->renew, on_renew_timer, STREAM_RETRY_MS, 0);
        return;
    }
    s->renewals++;
    int rc = conn_start(s->c, &s->sub, on_renewed, s);
    if (rc != 0) {
        static const struct msg_reply none;
        s->c->last_error = rc;
        s->on_event(s, STREAM_RENEW_FAILED, CONN_FAILED, &none, s->ctx);
    }
}

static void on_unsubscribed(struct conn *c, enum conn_result r, const char *buf, size_t len,
                            const struct msg_reply *rep, void *ctx)
{
    struct stream *s = ctx;
    (void)c, (void)buf, (void)len;
    s->on_event(s, STREAM_UNSUBSCRIBED, r, rep, s->ctx);
}

static void on_datagram(struct conn *c, const char *buf, size_t len, const struct msg_reply *rep,
                        void *ctx)
{
    struct stream *s = ctx;
    (void)c;
    if (rep->op == MSG_REPLY_STATE || rep->op == MSG_REPLY_TAP)
        s->on_frame(s, buf, len, rep, s->ctx);
    else if (rep->op == MSG_REPLY_ERROR)
        s->on_event(s, STREAM_ERROR, CONN_REPLY, rep, s->ctx);
}

void stream_init(struct stream *s, struct conn *c, const struct msg_request *sub,
                 stream_frame_cb on_frame, stream_event_cb on_event, void *ctx)
{
    memset(s, 0, sizeof *s);
    s->c = c;
    s->sub = *sub;
    s->on_frame = on_frame;
    s->on_event = on_event;
    s->ctx = ctx;
    s->every = 1;
    uv_timer_init(&c->loop, &s->renew);
    s->renew.data = s;
    s->timer_open = true;
    conn_set_datagram_handler(c, on_datagram, s);
}

int stream_subscribe(struct stream *s)
{
    return conn_start(s->c, &s->sub, on_subscribed, s);
}

int stream_unsubscribe(struct stream *s)
{
    struct msg_request req = {.op = MSG_OP_UNSUBSCRIBE};
    uv_timer_stop(&s->renew);
    return conn_start(s->c, &req, on_unsubscribed, s);
}

void stream_close(struct stream *s)
{
    if (!s->timer_open)
        return;
    s->timer_open = false;
    uv_timer_stop(&s->renew);
    if (s->c->pend.active && s->c->pend.ctx == s)
        conn_cancel(s->c); /* a reply now must not reach a closed stream */
    if (s->c->on_datagram == on_datagram && s->c->datagram_ctx == s)
        conn_set_datagram_handler(s->c, NULL, NULL);
    uv_close((uv_handle_t *)&s->renew, NULL);
}
