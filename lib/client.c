/* lib/client.c: the client's life: opening (options, key), the subscription (subscribe, renew,
 * recover from silence and restarts), orient_poll and the world's accessors. Publishing is in
 * publish.c, the BLOCKING questions in query.c, the error values in errors.c. */
#include "client.h"

#include <math.h>
#include <poll.h>
#include <sodium.h>
#include <stdlib.h>
#include <string.h>

#include "keyfile.h"

ORIENT_EXTERN const char *orient_version(void)
{
    return ORIENT_VERSION;
}

ORIENT_EXTERN void orient_options_init(struct orient_options *o)
{
    memset(o, 0, sizeof *o);
    o->timeout_ms = ORIENT_TIMEOUT_MS_DEFAULT;
    o->batch_bytes = ORIENT_BATCH_BYTES_DEFAULT;
}

/* ---- Opening --------------------------------------------------------------------------- */

static int parse_port(const char *port, uint16_t *out)
{
    char *end;
    if (!port)
        port = ORIENT_DEFAULT_PORT;
    long v = strtol(port, &end, 10);
    if (*port == '\0' || *end != '\0' || v < 1 || v > 65535)
        return ORIENT_EINVAL;
    *out = (uint16_t)v;
    return 0;
}

/* The key of a key file: the one named, or the only one. */
static int load_key(orient_client *c, const struct orient_options *o)
{
    struct keyfile_entry *e;
    size_t n;
    char err[KEYFILE_ERR_MAX];
    if (keyfile_load(o->key_file, &e, &n, err, sizeof err) != 0)
        return ORIENT_EINVAL;
    int rc = ORIENT_EINVAL;
    for (size_t i = 0; i < n && rc != 0; i++) {
        if (o->key_name ? strcmp(e[i].name, o->key_name) == 0 : n == 1) {
            conn_set_key(&c->conn, e[i].name, e[i].secret);
            rc = 0;
        }
    }
    keyfile_free(e, n);
    return rc;
}

static int set_key(orient_client *c, const struct orient_options *o)
{
    if (o->key_file)
        return load_key(c, o);
    if (!o->key_name && !o->key_secret)
        return 0;
    if (!o->key_name || !o->key_secret || !auth_name_valid(o->key_name, strlen(o->key_name)))
        return ORIENT_EINVAL;
    conn_set_key(&c->conn, o->key_name, o->key_secret);
    return 0;
}

static void on_frame(struct stream *st, const char *buf, size_t len, const struct msg_reply *hdr,
                     void *ctx);
static void on_event(struct stream *st, enum stream_event ev, enum conn_result r,
                     const struct msg_reply *rep, void *ctx);
static void on_assembled(void *ctx, const orient_frame *f);
static void on_changed(void *ctx, const char *name, const orient_pose *pose);

static int open_client(orient_client *c, const char *host, const char *port,
                       const struct orient_options *o)
{
    uint16_t portnum;
    struct msg_request none = {.op = MSG_OP_SUBSCRIBE};
    if (parse_port(port, &portnum) != 0 || o->timeout_ms == 0 ||
        (o->batch_bytes && o->batch_bytes < CLIENT_BATCH_OVERHEAD + 64))
        return ORIENT_EINVAL;
    c->batch_bytes = o->batch_bytes ? o->batch_bytes : ORIENT_BATCH_BYTES_DEFAULT;
    if (c->batch_bytes > MSG_DATAGRAM_MAX)
        c->batch_bytes = MSG_DATAGRAM_MAX;
    int rc = conn_open(&c->conn, host ? host : "127.0.0.1", portnum, o->timeout_ms);
    if (rc != 0)
        return rc;
    rc = set_key(c, o);
    if (rc != 0)
        return rc;
    world_init(&c->world);
    c->world.on_change = on_changed;
    c->world.ctx = c;
    assembly_init(&c->assembly, &c->world, on_assembled, c);
    stream_init(&c->stream, &c->conn, &none, on_frame, on_event, c);
    c->silence_s = CLIENT_SILENCE_MIN_S;
    /* libuv adds the socket to its epoll set in its first turn: after that orient_fd reports. */
    uv_run(&c->conn.loop, UV_RUN_NOWAIT);
    return 0;
}

ORIENT_EXTERN orient_client *orient_open(const char *host, const char *port,
                                         const struct orient_options *opt, int *err)
{
    struct orient_options defaults;
    int dummy;
    if (!err)
        err = &dummy;
    if (!opt) {
        orient_options_init(&defaults);
        opt = &defaults;
    }
    orient_client *c = calloc(1, sizeof *c);
    if (!c) {
        *err = ORIENT_ENOMEM;
        return NULL;
    }
    *err = open_client(c, host, port, opt);
    if (*err != 0) {
        conn_close(&c->conn);
        free(c);
        return NULL;
    }
    return c;
}

ORIENT_EXTERN void orient_close(orient_client *c)
{
    if (!c)
        return;
    if (c->subscribed) {
        struct msg_request req = {.op = MSG_OP_UNSUBSCRIBE};
        (void)conn_send_only(&c->conn, &req); /* best effort: it would expire anyway */
    }
    stream_close(&c->stream);
    conn_close(&c->conn); /* closes every handle of the client's loop, and the loop */
    assembly_close(&c->assembly);
    world_close(&c->world);
    free(c->batch.items);
    sodium_memzero(c, sizeof *c); /* the key's secret is in there */
    free(c);
}

/* ---- Errors from replies --------------------------------------------------------------- */

int client_reply_err(orient_client *c, const struct msg_reply *rep)
{
    if (rep->op != MSG_REPLY_ERROR)
        return ORIENT_EPROTO;
    memcpy(c->detail, rep->detail, sizeof c->detail);
    return client_err(rep->code);
}

int client_result(orient_client *c, enum conn_result r, const struct msg_reply *rep,
                  enum msg_reply_op want)
{
    if (r == CONN_TIMEOUT)
        return ORIENT_ETIMEDOUT;
    if (r == CONN_FAILED)
        return c->conn.last_error ? c->conn.last_error : ORIENT_ECONNREFUSED;
    return rep->op == want ? 0 : client_reply_err(c, rep);
}

ORIENT_EXTERN const char *orient_last_detail(orient_client *c)
{
    return c->detail;
}

/* ---- The subscription ------------------------------------------------------------------ */

/* An own smoothing setting of a tap entry: KEEP there (none of its own) is DAEMON here. */
static enum orient_setting tap_setting(enum msg_setting s)
{
    return s == MSG_SETTING_VALUE  ? ORIENT_SETTING_VALUE
           : s == MSG_SETTING_AUTO ? ORIENT_SETTING_AUTO
                                   : ORIENT_SETTING_DAEMON;
}

/* A tap entry as orient_tap_entry tells it (strings borrowed from the parsed reply). */
static void deliver_tap(orient_client *c, const struct msg_reply *r)
{
    static const enum orient_tap_kind kinds[] = {[MSG_OP_SET] = ORIENT_TAP_SET,
                                                 [MSG_OP_ROTATE] = ORIENT_TAP_ROTATE,
                                                 [MSG_OP_DELETE] = ORIENT_TAP_DELETE};
    static const enum orient_mode modes[] = {[MSG_MODE_SNAP] = ORIENT_MODE_SNAP,
                                             [MSG_MODE_FOLLOW] = ORIENT_MODE_FOLLOW,
                                             [MSG_MODE_INTERP] = ORIENT_MODE_INTERP};
    orient_tap_entry e = {
        .kind = kinds[r->entry.kind],
        .name = r->name,
        .q = {r->q.w, r->q.x, r->q.y, r->q.z},
        .p = {r->p.x, r->p.y, r->p.z},
        .parent = r->has_parent ? r->parent : NULL,
        .mode = r->entry.kind == MSG_OP_DELETE ? ORIENT_MODE_DEFAULT : modes[r->mode],
        .flags = (r->entry.has_p ? ORIENT_TAP_P : 0u) | (r->has_seq ? ORIENT_TAP_SEQ : 0u) |
                 (r->entry.has_t ? ORIENT_TAP_T : 0u) |
                 (r->entry.teleport ? ORIENT_TAP_TELEPORT : 0u) |
                 (r->entry.has_key ? ORIENT_TAP_KEY : 0u),
        .seq = r->seq,
        .t = r->entry.t,
        .at = r->entry.at,
        .arrival = r->entry.arrival,
        .source = r->entry.source,
        .key = r->entry.has_key ? r->entry.key : NULL,
        .dropped = r->entry.dropped,
        .tau = tap_setting(r->smoothing.tau),
        .delay = tap_setting(r->smoothing.delay),
        .tau_ms = r->smoothing.tau == MSG_SETTING_VALUE ? r->smoothing.tau_ms : 0,
        .delay_ms = r->smoothing.delay == MSG_SETTING_VALUE ? r->smoothing.delay_ms : 0,
    };
    c->tap_entries++;
    if (c->on_tap)
        c->on_tap(c, &e, c->tap_data);
}

static void on_frame(struct stream *st, const char *buf, size_t len, const struct msg_reply *hdr,
                     void *ctx)
{
    orient_client *c = ctx;
    (void)st;
    if (!c->subscribed)
        return;
    if (c->tapping && hdr->op == MSG_REPLY_TAP)
        deliver_tap(c, hdr);
    else if (!c->tapping && hdr->op == MSG_REPLY_STATE)
        assembly_part(&c->assembly, buf, len, hdr, uv_hrtime());
}

static void on_assembled(void *ctx, const orient_frame *f)
{
    orient_client *c = ctx;
    if (c->on_frame)
        c->on_frame(c, f, c->frame_data);
}

static void on_changed(void *ctx, const char *name, const orient_pose *pose)
{
    orient_client *c = ctx;
    if (c->on_change)
        c->on_change(c, name, pose, c->change_data);
}

/* What the daemon granted: the rate sets how long silence may last and parts may wait. */
static void granted(orient_client *c)
{
    double hz = c->stream.hz;
    c->silence_s = hz > 0 && 3.0 / hz > CLIENT_SILENCE_MIN_S ? 3.0 / hz : CLIENT_SILENCE_MIN_S;
    if (c->tapping) /* a quiet tap is a quiet daemon: its renewals keep it, not silence */
        c->silence_s = STREAM_RENEW_MAX_S;
    assembly_set_rate(&c->assembly, hz, c->stream.every);
    if (c->stream.new_cookie) /* a new cookie: perhaps a new daemon */
        c->assembly.suspect = true;
}

static void on_event(struct stream *st, enum stream_event ev, enum conn_result r,
                     const struct msg_reply *rep, void *ctx)
{
    orient_client *c = ctx;
    (void)st;
    if (ev == STREAM_ERROR) {
        c->errors++;
        (void)client_reply_err(c, rep);
        return;
    }
    if (ev != STREAM_RENEWED && ev != STREAM_RENEW_FAILED)
        return; /* the first subscribe and the unsubscribe are waited for where they are sent */
    if (!c->subscribed)
        return;
    if (ev == STREAM_RENEWED) {
        granted(c);
        return;
    }
    if (r == CONN_REPLY && rep->op == MSG_REPLY_ERROR)
        c->renew_error = client_reply_err(c, rep);
    /* No answer: the request already waited its timeout, so ask again at once; a refusal or
     * an unreachable port (answered at once) waits. */
    stream_renew_after(&c->stream, r == CONN_TIMEOUT ? 0 : CLIENT_RENEW_RETRY_S);
}

static int build_subscribe(struct msg_request *req, const char *const *globs, size_t n, double hz,
                           unsigned flags)
{
    memset(req, 0, sizeof *req);
    req->op = MSG_OP_SUBSCRIBE;
    if (n > ORIENT_GLOBS_MAX || (n && !globs) ||
        (hz != 0 && !(hz >= MSG_HZ_MIN && hz <= MSG_HZ_MAX)) ||
        (flags & ~(unsigned)(ORIENT_SUB_LOCAL | ORIENT_SUB_VELOCITY | ORIENT_SUB_TAP)) ||
        ((flags & ORIENT_SUB_TAP) && (flags != ORIENT_SUB_TAP || hz != 0)))
        return ORIENT_EINVAL;
    for (size_t i = 0; i < n; i++) {
        size_t len = globs[i] ? strlen(globs[i]) : 0;
        if (!globs[i] || !msg_glob_valid(globs[i], len, NULL))
            return ORIENT_EINVAL;
        memcpy(req->filters[i].text, globs[i], len + 1);
        req->filters[i].len = (uint8_t)len;
    }
    req->n_filters = n;
    req->has_hz = hz != 0;
    req->hz = hz;
    req->sub_space = flags & ORIENT_SUB_LOCAL ? MSG_SPACE_LOCAL : MSG_SPACE_WORLD;
    req->velocity = (flags & ORIENT_SUB_VELOCITY) != 0;
    req->tap = (flags & ORIENT_SUB_TAP) != 0;
    return 0;
}

ORIENT_EXTERN int orient_subscribe_ex(orient_client *c, const char *const *globs, size_t n,
                                      double hz, unsigned flags)
{
    struct msg_request req;
    struct msg_reply rep;
    int rc = build_subscribe(&req, globs, n, hz, flags);
    if (rc != 0)
        return rc;
    client_wait_idle(c);
    c->subscribed = false;
    stream_stop_renewing(&c->stream);
    world_clear(&c->world);
    assembly_reset(&c->assembly);
    c->world.local = req.sub_space == MSG_SPACE_LOCAL;
    c->tapping = req.tap;
    c->stream.sub = req;
    rc = client_result(c, conn_call(&c->conn, &req, NULL, 0, NULL, &rep), &rep,
                       MSG_REPLY_SUBSCRIBED);
    if (rc != 0)
        return rc;
    if (req.tap && !rep.tap) { /* a daemon without taps took it for a frame subscription */
        struct msg_request unsub = {.op = MSG_OP_UNSUBSCRIBE};
        (void)conn_send_only(&c->conn, &unsub);
        return ORIENT_EPROTO;
    }
    c->stream.expires = rep.expires > 0 ? rep.expires : 1.0;
    c->stream.hz = rep.hz;
    c->stream.every = rep.every ? rep.every : 1;
    c->stream.new_cookie = false;
    stream_renew_after(&c->stream, c->stream.expires * (1.0 - STREAM_RENEW_FRACTION));
    granted(c);
    c->subscribed = true;
    c->last_rx_ns = c->last_renew_ns = uv_hrtime();
    return 0;
}

ORIENT_EXTERN int orient_subscribe(orient_client *c, const char *const *globs, size_t n, double hz)
{
    return orient_subscribe_ex(c, globs, n, hz, 0);
}

ORIENT_EXTERN int orient_unsubscribe(orient_client *c)
{
    struct msg_request req = {.op = MSG_OP_UNSUBSCRIBE};
    if (!c->subscribed)
        return ORIENT_ENOTCONN;
    c->subscribed = false;
    stream_stop_renewing(&c->stream);
    return conn_send_only(&c->conn, &req);
}

/* ---- Upkeep and orient_poll ------------------------------------------------------------ */

/* Nothing from the daemon for a while: the subscription (or the daemon) is gone; renew now. */
static void check_silence(orient_client *c, uint64_t now)
{
    if (c->conn.rx_datagrams != c->rx_seen) {
        c->rx_seen = c->conn.rx_datagrams;
        c->last_rx_ns = now;
    }
    if (!c->subscribed || c->conn.pend.active) /* a renewal (or another request) in flight */
        return;
    uint64_t since = c->last_rx_ns > c->last_renew_ns ? c->last_rx_ns : c->last_renew_ns;
    if ((double)(now - since) / 1e9 < c->silence_s)
        return;
    c->assembly.suspect = true;
    c->last_renew_ns = now;
    stream_renew_after(&c->stream, 0);
}

void client_turn(orient_client *c)
{
    /* libuv reads at most 32 datagrams per turn: turn again while more keep coming. */
    for (int i = 0; i < 64; i++) {
        uint64_t before = c->conn.rx_datagrams;
        uint64_t renewals = c->stream.renewals;
        uv_run(&c->conn.loop, UV_RUN_NOWAIT);
        if (c->stream.renewals != renewals)
            c->last_renew_ns = uv_hrtime();
        if (c->conn.rx_datagrams == before)
            break;
    }
    uint64_t now = uv_hrtime();
    check_silence(c, now);
    if (c->subscribed)
        assembly_expire(&c->assembly, now);
}

void client_wait_idle(orient_client *c)
{
    while (c->conn.pend.active)
        uv_run(&c->conn.loop, UV_RUN_ONCE); /* the pending request's timer bounds this */
}

ORIENT_EXTERN int orient_fd(orient_client *c)
{
    return uv_backend_fd(&c->conn.loop);
}

static int ms_until(uint64_t due, uint64_t now)
{
    if (due <= now)
        return 0;
    uint64_t ms = (due - now + 999999) / 1000000;
    return ms > INT32_MAX ? INT32_MAX : (int)ms;
}

ORIENT_EXTERN int orient_timeout(orient_client *c)
{
    int t = uv_backend_timeout(&c->conn.loop);
    uint64_t now = uv_hrtime();
    if (c->subscribed) {
        uint64_t due = assembly_deadline(&c->assembly);
        uint64_t since = c->last_rx_ns > c->last_renew_ns ? c->last_rx_ns : c->last_renew_ns;
        uint64_t quiet = since + (uint64_t)(c->silence_s * 1e9);
        int q = ms_until(quiet, now);
        if (t < 0 || q < t)
            t = q;
        if (due && (t < 0 || ms_until(due, now) < t))
            t = ms_until(due, now);
    }
    return t;
}

ORIENT_EXTERN int orient_poll(orient_client *c, int timeout_ms)
{
    uint64_t frames = c->assembly.frames + c->tap_entries;
    uint64_t end = uv_hrtime() + (uint64_t)(timeout_ms > 0 ? timeout_ms : 0) * 1000000u;
    for (;;) {
        client_turn(c);
        if (c->renew_error) {
            int rc = c->renew_error;
            c->renew_error = 0;
            return rc;
        }
        if (c->assembly.frames + c->tap_entries != frames || timeout_ms == 0)
            break;
        int wait = orient_timeout(c);
        if (timeout_ms > 0) {
            uint64_t now = uv_hrtime();
            if (now >= end)
                break;
            if (wait < 0 || ms_until(end, now) < wait)
                wait = ms_until(end, now);
        }
        struct pollfd p = {.fd = orient_fd(c), .events = POLLIN};
        (void)poll(&p, 1, wait);
    }
    uint64_t n = c->assembly.frames + c->tap_entries - frames;
    return n > INT32_MAX ? INT32_MAX : (int)n;
}

ORIENT_EXTERN void orient_on_frame(orient_client *c, orient_frame_cb cb, void *data)
{
    c->on_frame = cb;
    c->frame_data = data;
}

ORIENT_EXTERN void orient_on_change(orient_client *c, orient_change_cb cb, void *data)
{
    c->on_change = cb;
    c->change_data = data;
}

ORIENT_EXTERN void orient_on_tap(orient_client *c, orient_tap_cb cb, void *data)
{
    c->on_tap = cb;
    c->tap_data = data;
}

/* ---- The world ------------------------------------------------------------------------- */

ORIENT_EXTERN const orient_pose *orient_find(orient_client *c, const char *name)
{
    return name ? world_find(&c->world, name, strlen(name)) : NULL;
}

ORIENT_EXTERN int orient_foreach(orient_client *c, orient_visit_cb cb, void *data)
{
    return cb ? world_foreach(&c->world, cb, data) : ORIENT_EINVAL;
}

ORIENT_EXTERN size_t orient_count(orient_client *c)
{
    return c->world.live;
}

ORIENT_EXTERN int orient_predict(orient_client *c, const char *name, double dt, orient_pose *out)
{
    const orient_pose *p = orient_find(c, name);
    if (!p)
        return ORIENT_ENOENT;
    if (!isfinite(dt) || !out)
        return ORIENT_EINVAL;
    *out = *p;
    if (!(p->flags & ORIENT_POSE_VELOCITY))
        return 0;
    quat q = {p->q[0], p->q[1], p->q[2], p->q[3]};
    vec3 w = {p->omega[0], p->omega[1], p->omega[2]};
    q = quat_integrate(q, w, dt);
    out->q[0] = q.w, out->q[1] = q.x, out->q[2] = q.y, out->q[3] = q.z;
    for (int i = 0; i < 3; i++)
        out->p[i] = p->p[i] + p->vel[i] * dt;
    return 0;
}

ORIENT_EXTERN void orient_counters_get(orient_client *c, orient_counters *out)
{
    const struct assembly *a = &c->assembly;
    memset(out, 0, sizeof *out);
    out->frames = a->frames;
    out->parts_lost = a->parts_lost;
    out->frames_lost = a->frames_lost;
    out->late = a->late;
    out->stale = a->stale;
    out->renewals = c->stream.renewals;
    out->restarts = a->restarts;
    out->errors = c->errors;
}
