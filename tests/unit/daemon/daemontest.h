/* tests/unit/daemon/daemontest.h: a daemon without sockets, for the tests of the request path
 * and the tick: a struct state, a reply sink and a frame sink that capture what would be sent,
 * and helpers that send a request from an address at a given time and read the replies back.
 * Header-only, like testutil.h; time is always passed in. */
#ifndef ORIENTD_DAEMONTEST_H
#define ORIENTD_DAEMONTEST_H

#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "auth.h"

#include "handle.h"
#include "msg.h"
#include "state.h"
#include "tick.h"

/* Datagrams a capture keeps, and bytes each (a frame part or a reply never exceeds this in the
 * tests: payloads are at most 2048 here). */
#define DT_CAPTURE_MAX 4096
#define DT_DATAGRAM    4096

struct dt_datagram {
    struct netaddr to;
    size_t len;
    char data[DT_DATAGRAM + 1]; /* NUL-terminated for strstr */
};

struct dt_capture {
    size_t n;
    size_t dropped; /* beyond DT_CAPTURE_MAX: the test asked for too much */
    struct dt_datagram d[DT_CAPTURE_MAX];
};

struct dt {
    struct state st;
    struct tick_arena arena;
    char reply_buf[MSG_DATAGRAM_MAX];
    struct reply_sink sink;
    struct frame_sink frames;
    struct dt_capture replies, sent; /* replies to requests; frame datagrams from the tick */
    size_t flushes;
    uint16_t lagging_port; /* the frame sink says the subscriber at this port lags (0: none) */
};

static inline void dt_keep(struct dt_capture *c, const struct netaddr *to, const char *buf,
                           size_t len)
{
    assert_true(len <= DT_DATAGRAM);
    if (c->n == DT_CAPTURE_MAX) {
        c->dropped++;
        return;
    }
    struct dt_datagram *d = &c->d[c->n++];
    d->to = *to;
    d->len = len;
    memcpy(d->data, buf, len);
    d->data[len] = '\0';
}

static inline void dt_reply(const struct reply_sink *sink, const struct netaddr *to, size_t len)
{
    struct dt *t = sink->ctx;
    dt_keep(&t->replies, to, sink->buf, len);
}

static inline void dt_frame(void *ctx, const struct netaddr *to, const char *buf, size_t len)
{
    struct dt *t = ctx;
    dt_keep(&t->sent, to, buf, len);
}

static inline void dt_flush(void *ctx)
{
    ((struct dt *)ctx)->flushes++;
}

static inline bool dt_lagging(void *ctx, const struct netaddr *to)
{
    const struct dt *t = ctx;
    return t->lagging_port != 0 && netaddr_port(to) == t->lagging_port;
}

/* A daemon with cfg (NULL: the defaults, with the rate limit off so tests may send freely). */
static inline struct dt *dt_new(const struct config *cfg)
{
    struct dt *t = calloc(1, sizeof *t);
    assert_non_null(t);
    struct config c;
    if (cfg == NULL) {
        config_defaults(&c);
        c.rate_limit = 0;
        cfg = &c;
    }
    assert_int_equal(state_init(&t->st, cfg, NULL, 0), 0);
    assert_int_equal(tick_arena_init(&t->arena, cfg->payload_size), 0);
    t->sink = (struct reply_sink){t->reply_buf, sizeof t->reply_buf, false, dt_reply, t, false};
    t->frames = (struct frame_sink){dt_frame, dt_flush, t, dt_lagging};
    return t;
}

static inline void dt_free(struct dt *t)
{
    tick_arena_close(&t->arena);
    state_close(&t->st);
    free(t);
}

/* A loopback address with this port. */
static inline struct netaddr dt_addr(uint16_t port)
{
    struct sockaddr_in a = v4("127.0.0.1", port);
    return netaddr_of(SA(a));
}

/* Sends text (its strlen bytes) from `from` at time now; returns how many replies it caused. */
static inline size_t dt_send(struct dt *t, const struct netaddr *from, const char *text, double now)
{
    size_t before = t->replies.n;
    handle_datagram(&t->st, &t->sink, from, text, strlen(text), now);
    return t->replies.n - before;
}

/* The last reply, parsed; fails the test if there is none or it does not parse. */
static inline struct msg_reply dt_last(const struct dt *t)
{
    assert_true(t->replies.n > 0);
    const struct dt_datagram *d = &t->replies.d[t->replies.n - 1];
    struct msg_reply r;
    const char *detail = NULL;
    assert_int_equal(msg_parse_reply(d->data, d->len, &r, NULL, &detail), MSG_OK);
    return r;
}

/* The last reply's bytes. */
static inline const struct dt_datagram *dt_last_raw(const struct dt *t)
{
    assert_true(t->replies.n > 0);
    return &t->replies.d[t->replies.n - 1];
}

/* A cookie for `from` at now, through the daemon's own challenge to a padded request. */
static inline void dt_cookie(struct dt *t, const struct netaddr *from, double now,
                             char out[MSG_COOKIE_HEX_MAX + 1])
{
    char req[128] = "{\"op\":\"subscribe\"}"; /* always challenged first */
    size_t n = msg_pad(req, strlen(req), sizeof req - 1, MSG_PAD_MIN);
    req[n] = '\0';
    assert_int_equal(dt_send(t, from, req, now), 1);
    struct msg_reply r = dt_last(t);
    assert_int_equal(r.op, MSG_REPLY_CHALLENGE);
    memcpy(out, r.cookie, r.cookie_len + 1);
}

/* get of name from port 1 as a proven address (no cookie needed): the object reply. */
static inline struct msg_reply dt_get(struct dt *t, const char *name, double now)
{
    char req[128];
    snprintf(req, sizeof req, "{\"op\":\"get\",\"name\":\"%s\"}", name);
    struct netaddr a = dt_addr(1);
    t->sink.proven = true;
    assert_int_equal(dt_send(t, &a, req, now), 1);
    t->sink.proven = false;
    struct msg_reply r = dt_last(t);
    assert_int_equal(r.op, MSG_REPLY_OBJECT);
    return r;
}

/* One entry of a frame as a test reads it back: a copy, names included. */
struct dt_entry {
    char name[MSG_NAME_MAX + 1];
    quat q;
    bool has_p;
    vec3 p;
    enum msg_parent parent;
    char parent_name[MSG_NAME_MAX + 1];
    bool has_velocity;
    vec3 omega, vel;
};

/* A frame to one subscriber, its parts put together (at most DT_ENTRIES entries). */
#define DT_ENTRIES 512
struct dt_frame {
    bool found, full;
    uint64_t tick;
    uint32_t parts;
    size_t n, n_removed;
    struct dt_entry e[DT_ENTRIES];
};

static inline void dt_on_entry(void *ctx, const struct msg_frame_entry *fe)
{
    struct dt_frame *f = ctx;
    assert_true(f->n < DT_ENTRIES);
    struct dt_entry *e = &f->e[f->n++];
    memset(e, 0, sizeof *e);
    memcpy(e->name, fe->name, fe->name_len);
    e->q = fe->q;
    e->has_p = fe->has_p;
    e->p = fe->p;
    e->parent = fe->parent;
    if (fe->parent == MSG_PARENT_NAME)
        memcpy(e->parent_name, fe->parent_name, fe->parent_len);
    e->has_velocity = fe->has_velocity;
    e->omega = fe->omega;
    e->vel = fe->vel;
}

static inline void dt_on_removed(void *ctx, const char *name, size_t len)
{
    (void)name, (void)len;
    ((struct dt_frame *)ctx)->n_removed++;
}

/* The last frame sent to `to` among the frame datagrams from index `from` on (f->found false
 * if none): its parts, each within the payload, read back and put together. */
static inline void dt_frame_to(const struct dt *t, size_t from, const struct netaddr *to,
                               struct dt_frame *f)
{
    memset(f, 0, sizeof *f);
    struct msg_reply_handlers h = {.ctx = f, .object = dt_on_entry, .removed = dt_on_removed};
    for (size_t i = from; i < t->sent.n; i++) {
        const struct dt_datagram *d = &t->sent.d[i];
        if (!netaddr_equal(&d->to, to))
            continue;
        assert_true(d->len <= t->st.cfg.payload_size);
        struct msg_reply r;
        if (f->found && msg_parse_reply(d->data, d->len, &r, NULL, NULL) == MSG_OK &&
            r.tick != f->tick) {
            memset(f, 0, sizeof *f); /* a later frame: keep only the last */
        }
        assert_int_equal(msg_parse_reply(d->data, d->len, &r, &h, NULL), MSG_OK);
        assert_int_equal(r.op, MSG_REPLY_STATE);
        f->found = true;
        f->full = r.full;
        f->tick = r.tick;
        f->parts = r.parts;
    }
}

/* The entry named name in f, or NULL. */
static inline const struct dt_entry *dt_entry_of(const struct dt_frame *f, const char *name)
{
    for (size_t i = 0; i < f->n; i++) {
        if (strcmp(f->e[i].name, name) == 0)
            return &f->e[i];
    }
    return NULL;
}

/* Runs one tick at now, dt after the previous one; returns the frame datagrams it sent. */
static inline size_t dt_tick(struct dt *t, double now, double dt)
{
    size_t before = t->sent.n;
    tick_run(&t->st, &t->arena, &t->frames, now, dt);
    return t->sent.n - before;
}

/* ---- Keys ------------------------------------------------------------------------------ */

/* The secret of every key in the tests' key files: 64 hex digits. */
#define DT_SECRET "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f"

/* Defaults with the rate limit off and --keys naming a fresh key file (mode 600) that holds
 * lines ("NAME " DT_SECRET " PERMISSION...\n" each), and --anonymous anonymous. The daemon reads
 * the file in dt_new; unlink(cfg->keys) after it. */
static inline void dt_keyed_config(struct config *cfg, const char *lines, const char *anonymous)
{
    config_defaults(cfg);
    cfg->rate_limit = 0;
    strcpy(cfg->keys, "/tmp/orient-keys-XXXXXX");
    int fd = mkstemp(cfg->keys);
    assert_true(fd >= 0);
    assert_int_equal(write(fd, lines, strlen(lines)), (ssize_t)strlen(lines));
    assert_int_equal(fchmod(fd, 0600), 0);
    close(fd);
    strcpy(cfg->anonymous, anonymous);
}

/* body (a JSON object without key, ctr, tag) with `cookie` added (when not NULL) and signed as
 * key with ctr and DT_SECRET, into out (cap bytes); returns out. */
static inline const char *dt_sign(char *out, size_t cap, const char *body, const char *cookie,
                                  const char *key, uint64_t ctr)
{
    uint8_t secret[AUTH_SECRET_BYTES];
    assert_true(auth_secret_from_hex(DT_SECRET, 64, secret));
    size_t n = strlen(body);
    memcpy(out, body, n);
    if (cookie != NULL)
        n = (size_t)snprintf(out + n - 1, cap - n + 1, ",\"cookie\":\"%s\"}", cookie) + n - 1;
    n = auth_sign(out, n, cap, key, secret, ctr);
    assert_true(n > 0);
    out[n] = '\0';
    return out;
}

#endif /* ORIENTD_DAEMONTEST_H */
