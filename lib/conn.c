/* lib/conn.c: UDP request/reply with timeout and the cookie handshake (see conn.h). */
#include "conn.h"

#include <sodium.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

/* ---- Replies and the pending request --------------------------------------------------- */

static void finish(struct conn *c, enum conn_result result, const char *buf, size_t len,
                   const struct msg_reply *rep)
{
    static const struct msg_reply none;
    struct conn_pending *p = &c->pend;
    uv_timer_stop(&c->timer);
    p->active = false;
    /* The callback may start the next request, so take what it needs first. */
    conn_reply_cb cb = p->cb;
    void *ctx = p->ctx;
    cb(c, result, buf, len, rep ? rep : &none, ctx);
}

static void on_timeout(uv_timer_t *t)
{
    struct conn *c = t->data;
    if (c->pend.active)
        finish(c, CONN_TIMEOUT, NULL, 0, NULL);
}

static void trace(const struct conn *c, enum conn_trace what, enum msg_err err, const char *buf,
                  size_t len)
{
    if (c->trace)
        c->trace(c->trace_ctx, what, err, buf, len);
}

void conn_set_trace(struct conn *c, conn_trace_cb cb, void *ctx)
{
    c->trace = cb;
    c->trace_ctx = ctx;
}

static int send_bytes(struct conn *c, const char *buf, size_t len)
{
    uv_buf_t b = uv_buf_init((char *)buf, (unsigned)len);
    trace(c, CONN_TRACE_SEND, MSG_OK, buf, len);
    int rc = uv_udp_try_send(&c->udp, &b, 1, NULL);
    return rc < 0 ? rc : 0;
}

uint64_t conn_next_ctr(struct conn *c)
{
    struct timespec now;
    uint64_t us = 0;
    if (clock_gettime(CLOCK_REALTIME, &now) == 0 && now.tv_sec > 0)
        us = (uint64_t)now.tv_sec * 1000000u + (uint64_t)now.tv_nsec / 1000u;
    c->last_ctr = us > c->last_ctr ? us : c->last_ctr + 1;
    return c->last_ctr;
}

/* The cookie the connection holds is old: ask for a fresh one, at most once a second, with a
 * padded subscribe (always challenged; its challenge arrives at on_datagram, which keeps it). */
static void renew_cookie(struct conn *c)
{
    uint64_t now = uv_hrtime();
    if (!c->keyed || c->cookie_len == 0 ||
        (double)(now - c->cookie_ns) / 1e9 < CONN_COOKIE_RENEW_S ||
        (double)(now - c->renew_asked_ns) / 1e9 < 1.0)
        return;
    c->renew_asked_ns = now;
    char buf[128] = "{\"op\":\"subscribe\",\"id\":\"cookie\"}";
    (void)send_bytes(c, buf, msg_pad(buf, strlen(buf), sizeof buf, MSG_PAD_MIN));
}

/* Encodes req with the connection's cookie (if any), signs it when the connection has a key,
 * and sends it. */
static int send_request(struct conn *c, struct msg_request *req)
{
    renew_cookie(c);
    bool with_cookie = c->keyed || msg_op_may_be_challenged(req->op);
    size_t cookie_len = with_cookie ? c->cookie_len : 0;
    memcpy(req->cookie, c->cookie, cookie_len);
    req->cookie[cookie_len] = '\0';
    req->cookie_len = cookie_len;
    size_t n = msg_encode_request(c->send_buf, sizeof c->send_buf, req);
    if (n == 0)
        return UV_ENOBUFS;
    if (c->keyed)
        n = auth_sign(c->send_buf, n, sizeof c->send_buf, c->key_name, c->secret, conn_next_ctr(c));
    else if (c->cookie_len == 0 && msg_op_may_be_challenged(req->op))
        n = msg_pad(c->send_buf, n, sizeof c->send_buf, MSG_PAD_MIN);
    if (n == 0)
        return UV_ENOBUFS;
    return send_bytes(c, c->send_buf, n);
}

/* Keeps the cookie a challenge carries. */
static void take_cookie(struct conn *c, const struct msg_reply *rep)
{
    memcpy(c->cookie, rep->cookie, rep->cookie_len);
    c->cookie[rep->cookie_len] = '\0';
    c->cookie_len = rep->cookie_len;
    c->cookie_ns = uv_hrtime();
}

static int arm(struct conn *c)
{
    c->pend.sent_ns = uv_hrtime();
    /* The loop's clock is cached at its last turn: a client that did not poll for longer than
     * the timeout would otherwise start a timer that is already due (its request "timed out"
     * before the reply could come). */
    uv_update_time(&c->loop);
    return uv_timer_start(&c->timer, on_timeout, c->timeout_ms, 0);
}

/* Resends the pending request (after a challenge or a bad cookie); a failure ends it. */
static void resend(struct conn *c)
{
    int rc = send_request(c, &c->pend.req);
    if (rc == 0)
        rc = arm(c);
    if (rc != 0) {
        c->last_error = rc;
        finish(c, CONN_FAILED, NULL, 0, NULL);
    }
}

static bool is_reply_to_pending(const struct conn *c, const struct msg_reply *rep)
{
    if (rep->id.len == 0) /* e.g. an error for a datagram whose id could not be read */
        return true;
    return strcmp(rep->id.text, c->pend.id_text) == 0;
}

/* A reply to the pending typed request: answer a challenge, retry once after bad_cookie. */
static void on_typed_reply(struct conn *c, const char *buf, size_t len, const struct msg_reply *rep)
{
    struct conn_pending *p = &c->pend;
    if (rep->op == MSG_REPLY_CHALLENGE && p->challenges < CONN_MAX_CHALLENGES &&
        rep->cookie_len > 0) {
        p->challenges++;
        take_cookie(c, rep);
        trace(c, CONN_TRACE_CHALLENGE, MSG_OK, rep->cookie, rep->cookie_len);
        resend(c);
        return;
    }
    if (rep->op == MSG_REPLY_ERROR && rep->code == MSG_ERR_BAD_COOKIE && c->cookie_len > 0 &&
        !p->cookie_retry) {
        p->cookie_retry = true; /* an expired cookie: ask for a fresh challenge */
        c->cookie[0] = '\0';
        c->cookie_len = 0;
        resend(c);
        return;
    }
    finish(c, CONN_REPLY, buf, len, rep);
}

static void on_datagram(struct conn *c, const char *buf, size_t len)
{
    struct msg_reply rep;
    const char *detail = NULL;
    trace(c, CONN_TRACE_RECV, MSG_OK, buf, len);
    enum msg_err err = msg_parse_reply(buf, len, &rep, NULL, &detail);
    if (err != MSG_OK) {
        memset(&rep, 0, sizeof rep);
        if (c->pend.active && c->pend.raw) { /* send shows whatever comes back */
            finish(c, CONN_REPLY, buf, len, &rep);
        } else {
            detail = detail ? detail : "";
            trace(c, CONN_TRACE_MALFORMED, err, detail, strlen(detail));
        }
        return;
    }
    /* Frames and tap entries carry no id and answer nothing: never take one for a reply. */
    if (rep.op != MSG_REPLY_STATE && rep.op != MSG_REPLY_TAP && c->pend.active) {
        if (c->pend.raw) {
            finish(c, CONN_REPLY, buf, len, &rep);
            return;
        }
        if (is_reply_to_pending(c, &rep)) {
            on_typed_reply(c, buf, len, &rep);
            return;
        }
    }
    if (rep.op == MSG_REPLY_CHALLENGE && rep.cookie_len > 0) {
        take_cookie(c, &rep); /* a renewal's (renew_cookie), or a late one: the freshest */
        return;
    }
    if (rep.op == MSG_REPLY_ERROR && rep.code == MSG_ERR_BAD_COOKIE && !c->pend.active) {
        c->cookie_len = 0; /* a fire-and-forget update bounced: the next one gets a fresh one */
        c->cookie[0] = '\0';
    }
    if (c->on_datagram)
        c->on_datagram(c, buf, len, &rep, c->datagram_ctx);
}

/* ---- libuv callbacks ------------------------------------------------------------------- */

static void on_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf)
{
    struct conn *c = h->data;
    (void)suggested;
    *buf = uv_buf_init(c->recv_buf, sizeof c->recv_buf);
}

static void on_recv(uv_udp_t *u, ssize_t nread, const uv_buf_t *buf, const struct sockaddr *addr,
                    unsigned flags)
{
    struct conn *c = u->data;
    (void)addr;
    if (nread < 0) {
        /* On a connected socket, an ICMP port unreachable comes back as ECONNREFUSED. */
        c->last_error = (int)nread;
        if (c->pend.active)
            finish(c, CONN_FAILED, NULL, 0, NULL);
        return;
    }
    if (nread == 0 || (flags & UV_UDP_PARTIAL))
        return;
    c->rx_datagrams++;
    on_datagram(c, buf->base, (size_t)nread);
}

/* ---- Opening and closing --------------------------------------------------------------- */

/* Copies host without the brackets of "[::1]". */
static int copy_host(char *dst, size_t cap, const char *host)
{
    size_t n = strlen(host);
    if (n >= 2 && host[0] == '[' && host[n - 1] == ']') {
        host++;
        n -= 2;
    }
    if (n == 0 || n >= cap)
        return UV_EINVAL;
    memcpy(dst, host, n);
    dst[n] = '\0';
    return 0;
}

/* The first IPv4 address of the answer, else the first IPv6 one: a name such as localhost
 * that has both reaches orientd's default bind address, 127.0.0.1. */
static const struct addrinfo *pick_address(const struct addrinfo *ai)
{
    const struct addrinfo *v6 = NULL;
    for (; ai; ai = ai->ai_next) {
        if (ai->ai_family == AF_INET)
            return ai;
        if (ai->ai_family == AF_INET6 && !v6)
            v6 = ai;
    }
    return v6;
}

static int resolve(struct conn *c)
{
    char port[8];
    struct addrinfo hints = {.ai_family = AF_UNSPEC, .ai_socktype = SOCK_DGRAM};
    uv_getaddrinfo_t req;
    snprintf(port, sizeof port, "%u", (unsigned)c->port);
    /* A NULL callback makes uv_getaddrinfo synchronous: nothing else runs yet. */
    int rc = uv_getaddrinfo(&c->loop, &req, NULL, c->host, port, &hints);
    if (rc != 0)
        return rc;
    const struct addrinfo *ai = pick_address(req.addrinfo);
    if (!ai) {
        uv_freeaddrinfo(req.addrinfo);
        return UV_EAI_ADDRFAMILY;
    }
    memcpy(&c->peer, ai->ai_addr, ai->ai_addrlen);
    uv_freeaddrinfo(req.addrinfo);
    if (c->peer.ss_family == AF_INET)
        uv_ip4_name((const struct sockaddr_in *)&c->peer, c->peer_text, sizeof c->peer_text);
    else
        uv_ip6_name((const struct sockaddr_in6 *)&c->peer, c->peer_text, sizeof c->peer_text);
    return 0;
}

static int open_socket(struct conn *c)
{
    int rc = uv_udp_init_ex(&c->loop, &c->udp, c->peer.ss_family);
    if (rc != 0)
        return rc;
    c->udp.data = c;
    c->open = true;
    rc = uv_udp_connect(&c->udp, (const struct sockaddr *)&c->peer);
    if (rc != 0)
        return rc;
    int size = CONN_RCVBUF_BYTES;
    (void)uv_recv_buffer_size((uv_handle_t *)&c->udp, &size); /* best effort: a hint */
    return uv_udp_recv_start(&c->udp, on_alloc, on_recv);
}

int conn_open(struct conn *c, const char *host, uint16_t port, unsigned timeout_ms)
{
    memset(c, 0, sizeof *c);
    c->port = port;
    c->timeout_ms = timeout_ms;
    c->next_id = 1;
    c->open_err = "loop";
    int rc = uv_loop_init(&c->loop);
    if (rc != 0)
        return rc;
    c->loop_ok = true;
    uv_timer_init(&c->loop, &c->timer);
    c->timer.data = c;
    c->open_err = "resolve";
    rc = copy_host(c->host, sizeof c->host, host);
    if (rc == 0)
        rc = resolve(c);
    if (rc != 0)
        return rc;
    c->open_err = "socket";
    rc = open_socket(c);
    if (rc == 0)
        c->open_err = NULL;
    return rc;
}

static void close_one(uv_handle_t *h, void *arg)
{
    (void)arg;
    if (!uv_is_closing(h))
        uv_close(h, NULL);
}

void conn_close(struct conn *c)
{
    if (!c->loop_ok)
        return;
    /* Every handle on this loop, including ones a command forgot: the loop must close. */
    uv_walk(&c->loop, close_one, NULL);
    uv_run(&c->loop, UV_RUN_DEFAULT);
    int rc = uv_loop_close(&c->loop);
    (void)rc; /* every handle was closed just above: UV_EBUSY cannot happen */
    c->loop_ok = false;
    sodium_memzero(c->secret, sizeof c->secret);
}

void conn_set_key(struct conn *c, const char *name, const uint8_t secret[AUTH_SECRET_BYTES])
{
    c->keyed = true;
    snprintf(c->key_name, sizeof c->key_name, "%s", name);
    memcpy(c->secret, secret, sizeof c->secret);
}

enum conn_result conn_fetch_cookie(struct conn *c)
{
    char buf[128] = "{\"op\":\"subscribe\"}";
    size_t n = msg_pad(buf, strlen(buf), sizeof buf, MSG_PAD_MIN);
    char reply[512];
    size_t len;
    struct msg_reply rep;
    enum conn_result r = conn_call_raw(c, buf, n, reply, sizeof reply, &len, &rep);
    if (r == CONN_REPLY && (rep.op != MSG_REPLY_CHALLENGE || rep.cookie_len == 0))
        r = CONN_FAILED; /* every unproven subscribe is challenged: something else answered */
    if (r == CONN_REPLY)
        take_cookie(c, &rep);
    return r;
}

void conn_set_datagram_handler(struct conn *c, conn_datagram_cb cb, void *ctx)
{
    c->on_datagram = cb;
    c->datagram_ctx = ctx;
}

/* ---- Requests -------------------------------------------------------------------------- */

static int begin(struct conn *c, bool raw, conn_reply_cb cb, void *ctx)
{
    if (c->pend.active)
        return UV_EBUSY;
    memset(&c->pend, 0, sizeof c->pend);
    c->pend.raw = raw;
    c->pend.cb = cb;
    c->pend.ctx = ctx;
    return 0;
}

int conn_start(struct conn *c, const struct msg_request *req, conn_reply_cb cb, void *ctx)
{
    int rc = begin(c, false, cb, ctx);
    if (rc != 0)
        return rc;
    struct conn_pending *p = &c->pend;
    p->req = *req;
    int n = snprintf(p->id_text, sizeof p->id_text, "%u", (unsigned)c->next_id++);
    memcpy(p->req.id.text, p->id_text, (size_t)n + 1);
    p->req.id.len = (uint8_t)n;
    rc = send_request(c, &p->req);
    if (rc == 0)
        rc = arm(c);
    p->active = rc == 0;
    return rc;
}

int conn_start_raw(struct conn *c, const char *buf, size_t len, conn_reply_cb cb, void *ctx)
{
    int rc = begin(c, true, cb, ctx);
    if (rc != 0)
        return rc;
    rc = send_bytes(c, buf, len);
    if (rc == 0)
        rc = arm(c);
    c->pend.active = rc == 0;
    return rc;
}

int conn_send_only(struct conn *c, const struct msg_request *req)
{
    struct msg_request r = *req;
    return send_request(c, &r);
}

/* What a blocking call waits for. */
struct call {
    bool done;
    enum conn_result result;
    char *reply;
    size_t cap, *len;
    struct msg_reply *rep;
};

static void on_call_reply(struct conn *c, enum conn_result result, const char *buf, size_t len,
                          const struct msg_reply *rep, void *ctx)
{
    struct call *k = ctx;
    k->done = true;
    /* The loop must return now: when the timer fires before the loop polls (a short timeout
     * that expired while the request was being set up), uv_run(UV_RUN_ONCE) would otherwise go
     * on to poll with no timer armed and wait for ever. */
    uv_stop(&c->loop);
    k->result = result;
    if (k->rep)
        *k->rep = *rep;
    if (k->reply) {
        size_t n = len < k->cap ? len : k->cap;
        if (n)
            memcpy(k->reply, buf, n);
        *k->len = n;
    }
}

static enum conn_result wait_call(struct conn *c, struct call *k, int rc)
{
    if (rc != 0) {
        c->last_error = rc;
        return CONN_FAILED;
    }
    while (!k->done)
        uv_run(&c->loop, UV_RUN_ONCE); /* blocks in poll until a datagram or the timer */
    return k->result;
}

enum conn_result conn_call(struct conn *c, const struct msg_request *req, char *reply, size_t cap,
                           size_t *len, struct msg_reply *rep)
{
    struct call k = {.reply = reply, .cap = cap, .len = len, .rep = rep};
    return wait_call(c, &k, conn_start(c, req, on_call_reply, &k));
}

enum conn_result conn_call_raw(struct conn *c, const char *buf, size_t len, char *reply, size_t cap,
                               size_t *reply_len, struct msg_reply *rep)
{
    struct call k = {.reply = reply, .cap = cap, .len = reply_len, .rep = rep};
    return wait_call(c, &k, conn_start_raw(c, buf, len, on_call_reply, &k));
}

void conn_cancel(struct conn *c)
{
    uv_timer_stop(&c->timer);
    c->pend.active = false;
}

double conn_elapsed(const struct conn *c)
{
    return (double)(uv_hrtime() - c->pend.sent_ns) / 1e9;
}
