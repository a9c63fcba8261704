/* daemon/handle.c: the request path and the handle_<op> dispatch table (see handle.h).
 *
 * Every handler receives a parsed, codec-validated request in a struct handle_ctx, checks it
 * against the state, applies it and answers through answer() or reply_error(), which enforce
 * the amplification rule. Replies are encoded into the transport's buffer (struct reply_sink):
 * no allocation on this path beyond the parser's. */
#include "handle.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <uv.h>

#include "glob.h"

struct handle_ctx {
    struct state *st;
    const struct reply_sink *out;
    const struct netaddr *from;
    struct source *src;
    size_t len; /* bytes of the request */
    double now;
    bool validated;  /* the address is proven: a valid cookie, or the transport's own proof */
    bool bad_cookie; /* carries a cookie that does not prove it */
    struct keyring_key *key;         /* the request's key, checked; NULL anonymous */
    const struct keyring_role *role; /* what it may do */
    struct msg_request req;
};

typedef void (*handle_fn)(struct handle_ctx *c);

/* ---- Replies ------------------------------------------------------------------------- */

static size_t budget(const struct handle_ctx *c)
{
    return MSG_AMPLIFICATION * c->len;
}

static bool fits(const struct handle_ctx *c, size_t n)
{
    return c->validated || n <= budget(c);
}

static void send_reply(struct handle_ctx *c, size_t n)
{
    c->out->send(c->out, c->from, n);
}

static void count_reject(struct handle_ctx *c, enum msg_err code)
{
    if (code > MSG_OK && code < MSG_ERR_COUNT) {
        c->st->stats.rejected[code]++;
    }
}

/* Sends an error, trimmed to fit the budget of an unvalidated source: first without the detail,
 * then without the id; nothing (counted as suppressed) if even the bare code is too big. */
static void send_error(struct handle_ctx *c, enum msg_err code, const char *detail)
{
    char *buf = c->out->buf;
    size_t cap = c->out->cap;
    const struct msg_id *id = &c->req.id;
    size_t n = msg_encode_error(buf, cap, code, detail, id);
    if (!fits(c, n)) {
        n = msg_encode_error(buf, cap, code, NULL, id);
    }
    if (!fits(c, n)) {
        n = msg_encode_error(buf, cap, code, NULL, NULL);
    }
    if (n == 0 || !fits(c, n)) {
        c->st->stats.suppressed++;
        return;
    }
    send_reply(c, n);
}

static void reply_error(struct handle_ctx *c, enum msg_err code, const char *detail)
{
    count_reject(c, code);
    if (c->key != NULL) {
        c->key->rejects++;
    }
    send_error(c, code, detail);
}

/* The role may not do this to this name (or at all): forbidden, the same words whatever the
 * missing permission, so the reply says no more than the code. */
static void forbid(struct handle_ctx *c)
{
    reply_error(c, MSG_ERR_FORBIDDEN, "not permitted for this key (or without one)");
}

/* The answer to a source that has not proven its address and asked for more than the budget:
 * a bad cookie is told so, anyone else gets a challenge (if even that fits). */
static void challenge(struct handle_ctx *c)
{
    struct state *st = c->st;
    if (c->bad_cookie) {
        reply_error(c, MSG_ERR_BAD_COOKIE,
                    "cookie expired or not for this address; resend "
                    "without it for a new challenge");
        return;
    }
    char *buf = c->out->buf;
    size_t cap = c->out->cap;
    char hex[COOKIE_HEX_LEN + 1];
    size_t hn = cookie_make(&st->cookie, c->from, c->now, hex);
    size_t n = hn ? msg_encode_challenge(buf, cap, hex, hn, &c->req.id) : 0;
    if (n > budget(c)) {
        n = msg_encode_challenge(buf, cap, hex, hn, NULL);
    }
    if (n == 0 || n > budget(c)) {
        st->stats.suppressed++;
        return;
    }
    st->stats.challenges++;
    send_reply(c, n);
}

/* Sends the n-byte answer in the reply buffer, or a challenge when the amplification rule
 * forbids it. n == 0 (did not fit the buffer) becomes an internal error. */
static void answer(struct handle_ctx *c, size_t n)
{
    if (n == 0) {
        reply_error(c, MSG_ERR_INTERNAL, "reply too large");
        return;
    }
    if (fits(c, n)) {
        send_reply(c, n);
        return;
    }
    challenge(c);
}

/* Answers a failure of the state's tables (state.h's convention): UV_ENOSPC is the limit the
 * call checks (`limit`, with its flag named in the detail); anything else is internal. */
static void reply_failure(struct handle_ctx *c, int err, enum msg_err limit, const char *flag)
{
    if (err == UV_ENOSPC) {
        reply_error(c, limit, flag);
    } else {
        reply_error(c, MSG_ERR_INTERNAL, err == UV_ENOMEM ? "out of memory" : NULL);
    }
}

/* ---- Handlers ------------------------------------------------------------------------ */

/* An update that is not applied because it is out of date: counted as a stale rejection, and
 * answered only to a sender that asked for replies. */
static void reject_stale(struct handle_ctx *c, const char *detail)
{
    count_reject(c, MSG_ERR_STALE);
    if (c->req.ack) {
        send_error(c, MSG_ERR_STALE, detail);
    }
}

/* The sender's identity for seq records and its clock: its key's when it has one, so that
 * datagrams forged with its address cannot touch them; else its address's. */
static uint64_t seq_id(const struct handle_ctx *c)
{
    return c->key != NULL ? c->key->seq_id : c->src->key;
}

static struct clock_offset *sender_clock(const struct handle_ctx *c)
{
    return c->key != NULL ? &c->key->clock : &c->src->clock;
}

/* Applies the update to o (found or just created): maps the sender's time, smooths, records
 * the seq. 0, or a negative error with o unchanged (state.h). */
static int apply_update(struct handle_ctx *c, struct store_object *o)
{
    struct state *st = c->st;
    const struct msg_request *r = &c->req;
    double sample_t = c->now;
    if (r->has_t) {
        if (!clock_observe(sender_clock(c), r->t, c->now)) {
            st->stats.t_refused++; /* not learnt from; it still maps, clamped to its arrival */
        }
        sample_t = clock_map(sender_clock(c), r->t, c->now);
    }
    struct smooth_update u;
    if (!smooth_update_from_request(r, sample_t, &u)) {
        return UV_EINVAL; /* not a set or rotate: the dispatch table cannot send one here */
    }
    int rc = smooth_apply(&st->smooth, &st->store, o, &u, c->now, st->tick + 1);
    if (rc == 0 && r->has_seq) { /* only now: an update that failed must not use up its seq */
        store_seq_record(o, seq_id(c), r->seq);
    }
    return rc;
}

/* set and rotate: create or find, stale check, apply, ack if asked. */
static void handle_update(struct handle_ctx *c)
{
    struct state *st = c->st;
    const struct msg_request *r = &c->req;
    struct store_object *o;
    bool created;
    if (!keyring_may_write(c->role, r->name, r->name_len)) {
        forbid(c);
        return;
    }
    int rc = state_get_or_create(st, r->name, r->name_len, c->now, &o, &created);
    if (rc != 0) {
        reply_failure(c, rc, MSG_ERR_TOO_MANY_OBJECTS, "--max-objects reached");
        return;
    }
    if (r->has_seq && !store_seq_newer(o, seq_id(c), r->seq)) {
        if (!store_seq_resync(o, seq_id(c), r->seq)) {
            st->stats.stale++;
            reject_stale(c, "seq is not newer than the last applied one");
            return;
        }
        st->stats.seq_resyncs++; /* the sender's counter restarted (or a forgery pushed ours) */
    }
    rc = apply_update(c, o);
    if (rc != 0) { /* o is unchanged; a new object must not stay behind at identity */
        if (created) {
            state_discard_object(st, o);
        }
        if (rc == UV_EALREADY) {
            st->stats.interp_dropped++;
            reject_stale(c, "interp: a sample at this t is held, or it is older than the window");
        } else {
            reply_failure(c, rc, MSG_ERR_INTERNAL, NULL);
        }
        return;
    }
    if (r->op == MSG_OP_SET) {
        st->stats.updates_set++;
    } else {
        st->stats.updates_rotate++;
    }
    if (c->key != NULL) {
        c->key->updates++;
    }
    if (r->ack) {
        answer(c, msg_encode_ack(c->out->buf, c->out->cap, &r->id, r->has_seq, r->seq));
    }
}

static void handle_get(struct handle_ctx *c)
{
    if (!keyring_may_read(c->role, c->req.name, c->req.name_len)) {
        forbid(c); /* before the lookup: whether it exists is not for this role to know */
        return;
    }
    const struct store_object *o = store_find(&c->st->store, c->req.name, c->req.name_len);
    if (o == NULL) {
        reply_error(c, MSG_ERR_UNKNOWN_NAME, "no object of that name");
        return;
    }
    struct msg_object_info info = {
        .name = o->name,
        .name_len = o->name_len,
        .q = o->shown,
        .target = o->target,
        .age = c->now - o->updated,
        .updates = o->updates,
        .mode = o->mode,
    };
    answer(c, msg_encode_object(c->out->buf, c->out->cap, &info, &c->req.id));
}

/* list: names in the store's dense order, from the one after "after", as many as fit one
 * payload, examining at most HANDLE_LIST_SCAN_MAX entries. Its work grows with the store, so an
 * address that has not proven itself is challenged before any of it. When a page is full or the
 * bound is reached, the reply has more = true and next = the last entry examined whose
 * successors are still to come (the last name sent, or the non-matching entry the scan stopped
 * at), so paging with "after" = next visits every entry once. Paging is by position, so a name
 * deleted between pages may shift another past the cursor: list is a snapshot tool, frames are
 * the consistent view. */
static void handle_list(struct handle_ctx *c)
{
    const struct store *store = &c->st->store;
    const struct msg_request *r = &c->req;
    if (!c->validated) {
        challenge(c);
        return;
    }
    if (!keyring_reads_anything(c->role)) {
        forbid(c);
        return;
    }
    uint32_t start = 0;
    if (r->has_after) {
        const struct store_object *a = store_find(store, r->after, r->after_len);
        if (a == NULL) {
            reply_error(c, MSG_ERR_UNKNOWN_NAME, "after: no such object; list again");
            return;
        }
        start = a->index + 1;
    }
    struct glob_prog progs[MSG_FILTER_MAX];
    const char *texts[MSG_FILTER_MAX];
    struct glob_set filter;
    for (size_t i = 0; i < r->n_filters; i++) {
        texts[i] = r->filters[i].text;
    }
    if (glob_set_compile(&filter, progs, texts, r->n_filters) != 0) {
        reply_error(c, MSG_ERR_BAD_VALUE, "a glob has too many elements"); /* the codec stops it */
        return;
    }
    /* The scan's worst cost, taken before any of it: a proven address is bounded too. */
    uint32_t count = store_count(store);
    uint32_t end = count - start > HANDLE_LIST_SCAN_MAX ? start + HANDLE_LIST_SCAN_MAX : count;
    double steps = filter.all ? 0 : (double)(end - start) * (double)r->n_filters * MSG_NAME_MAX;
    if (!source_take_work(c->src, steps, c->now)) {
        reply_error(c, MSG_ERR_RATE_LIMITED,
                    "list: over this address's work budget; list more slowly or more simply");
        return;
    }
    struct msg_names_writer w;
    size_t payload = c->st->cfg.payload_size;
    msg_names_begin(&w, c->out->buf, payload < c->out->cap ? payload : c->out->cap, &r->id);
    bool more = false;
    const struct store_object *cursor = NULL; /* the last entry this page accounts for */
    for (uint32_t i = start; i < end; i++) {
        const struct store_object *o = store_at(store, i);
        if (glob_set_run(&filter, o->name, o->name_len) &&
            keyring_may_read(c->role, o->name, o->name_len)) {
            if (!msg_names_add(&w, o->name, o->name_len)) {
                more = true;
                break;
            }
        }
        cursor = o;
    }
    if (end < count) {
        more = true; /* the bound stopped the scan at cursor, or the page filled before it */
    }
    if (more && cursor != NULL) {
        answer(c, msg_names_end_next(&w, cursor->name, cursor->name_len));
    } else { /* (more without a cursor: not even the first name fit a payload of >= 512) */
        answer(c, msg_names_end(&w, more));
    }
}

static void handle_delete(struct handle_ctx *c)
{
    struct state *st = c->st;
    if (!keyring_may_write(c->role, c->req.name, c->req.name_len)) {
        forbid(c);
        return;
    }
    struct store_object *o = store_find(&st->store, c->req.name, c->req.name_len);
    if (o == NULL) {
        reply_error(c, MSG_ERR_UNKNOWN_NAME, "no object of that name");
        return;
    }
    state_remove_object(st, o, st->tick + 1);
    st->stats.deletes++;
    answer(c, msg_encode_ack(c->out->buf, c->out->cap, &c->req.id, false, 0));
}

static void handle_stats(struct handle_ctx *c)
{
    struct state *st = c->st;
    if (!keyring_is_admin(c->role)) {
        forbid(c);
        return;
    }
    struct stats_key keys[STATS_KEYS_MAX];
    size_t nk = st->keys.n < STATS_KEYS_MAX ? st->keys.n : STATS_KEYS_MAX;
    for (size_t i = 0; i < nk; i++) {
        const struct keyring_key *k = st->keys.keys[i];
        keys[i] = (struct stats_key){k->name, k->updates, k->rejects, k->last_seen};
    }
    struct stats_gauges g = {
        .objects = store_count(&st->store),
        .moving = store_moving_count(&st->store),
        .subscribers = sub_count(&st->subs),
        .groups = sub_group_count(&st->subs),
        .sources = source_count(&st->sources),
        .uptime_s = c->now,
        .rcvbuf = st->rcvbuf,
        .keys = keys,
        .n_keys = nk,
        .keys_total = st->keys.n,
        .auth = st->keys.enabled,
    };
    answer(c, stats_encode(&st->stats, &g, c->out->buf, c->out->cap, &c->req.id));
}

static void handle_ping(struct handle_ctx *c)
{
    answer(c, msg_encode_pong(c->out->buf, c->out->cap, c->now, &c->req.id));
}

/* A log line about the requester at level lv: "<what> ADDR<rest>", rest from fmt. Nothing is
 * formatted when the level is off. */
__attribute__((format(printf, 4, 5))) static void log_peer(struct handle_ctx *c, enum log_level lv,
                                                           const char *what, const char *fmt, ...)
{
    if (!log_enabled(&c->st->log, lv)) {
        return;
    }
    char who[NETADDR_TEXT_MAX], rest[128];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(rest, sizeof rest, fmt, ap);
    va_end(ap);
    netaddr_format(c->from, who, sizeof who);
    log_write(&c->st->log, lv, "%s %s%s", what, who, rest);
}

/* subscribe: always needs a proven address (a subscription is a stream of frames to it). */
static void handle_subscribe(struct handle_ctx *c)
{
    struct state *st = c->st;
    const struct msg_request *r = &c->req;
    if (!c->validated) {
        challenge(c);
        return;
    }
    if (!keyring_reads_anything(c->role)) {
        forbid(c);
        return;
    }
    uint32_t every = sub_every((double)st->cfg.tick_hz, r->has_hz ? r->hz : 0);
    struct subscriber *sub;
    bool created;
    struct msg_glob allow[MSG_FILTER_MAX]; /* the frames carry only what the role may read */
    size_t n_allow = keyring_read_globs(c->role, allow);
    int rc = sub_subscribe(&st->subs, &st->store, c->from, r->filters, r->n_filters, allow, n_allow,
                           every, c->now, st->cfg.sub_timeout_s, &sub, &created);
    if (rc != 0) {
        reply_failure(c, rc, MSG_ERR_TOO_MANY_SUBSCRIBERS, "--max-subscribers reached");
        return;
    }
    log_peer(c, created ? LOG_INFO : LOG_DEBUG, created ? "subscribed" : "renewed",
             ": %zu filter(s), every %u tick(s); %u subscriber(s)", r->n_filters, (unsigned)every,
             (unsigned)sub_count(&st->subs));
    answer(c, msg_encode_subscribed(c->out->buf, c->out->cap, st->cfg.sub_timeout_s,
                                    (double)st->cfg.tick_hz / every, every, &r->id));
}

/* unsubscribe: ends the stream to a proven address only: a forged datagram from a subscriber's
 * address gets a challenge (sent to that address, useless to the forger), never an effect. */
static void handle_unsubscribe(struct handle_ctx *c)
{
    struct state *st = c->st;
    if (!c->validated) {
        challenge(c);
        return;
    }
    struct subscriber *sub = sub_find(&st->subs, c->from);
    if (sub != NULL) {
        sub_unsubscribe(&st->subs, sub);
        log_peer(c, LOG_INFO, "unsubscribed", "; %u subscriber(s)", (unsigned)sub_count(&st->subs));
    }
    /* Acked whether or not it was subscribed: unsubscribe is idempotent. */
    answer(c, msg_encode_ack(c->out->buf, c->out->cap, &c->req.id, false, 0));
}

static const handle_fn handlers[MSG_OP_COUNT] = {
    [MSG_OP_SET] = handle_update,
    [MSG_OP_ROTATE] = handle_update,
    [MSG_OP_GET] = handle_get,
    [MSG_OP_LIST] = handle_list,
    [MSG_OP_DELETE] = handle_delete,
    [MSG_OP_STATS] = handle_stats,
    [MSG_OP_PING] = handle_ping,
    [MSG_OP_SUBSCRIBE] = handle_subscribe,
    [MSG_OP_UNSUBSCRIBE] = handle_unsubscribe,
};

/* ---- The request path ---------------------------------------------------------------- */

/* A debug line for a rejected request: its source and a sanitized sample of its start (the
 * bytes are the attacker's: printable ASCII only, at most 48). */
static void log_reject(struct handle_ctx *c, const char *buf, enum msg_err e, const char *detail)
{
    if (!log_enabled(&c->st->log, LOG_DEBUG)) {
        return;
    }
    char who[NETADDR_TEXT_MAX], sample[49];
    netaddr_format(c->from, who, sizeof who);
    size_t n = c->len < 48 ? c->len : 48;
    for (size_t i = 0; i < n; i++) {
        unsigned char ch = (unsigned char)buf[i];
        sample[i] = (char)(ch >= 0x20 && ch < 0x7f ? ch : '.');
    }
    sample[n] = '\0';
    log_write(&c->st->log, LOG_DEBUG, "rejected %s from %s (%s): %zu bytes \"%s\"", msg_err_name(e),
              who, detail ? detail : "", c->len, sample);
}

/* The token bucket: false (dropped, counted, and at most one error a second) when the source is
 * over its rate. */
static bool within_rate(struct handle_ctx *c)
{
    struct state *st = c->st;
    if (source_take_token(&st->sources, c->src, c->now)) {
        return true;
    }
    st->stats.rate_limited++;
    count_reject(c, MSG_ERR_RATE_LIMITED);
    if (source_may_send_rate_error(c->src, c->now)) {
        send_error(c, MSG_ERR_RATE_LIMITED, "over --rate-limit; datagrams dropped");
    }
    return false;
}

/* With --keys: an authenticated request needs a proven address (its cookie is inside the tagged
 * bytes, so a datagram recorded elsewhere or earlier cannot be replayed), then keyring_check;
 * a request without a key is anonymous. False when the request ends here (answered). */
static bool authenticate(struct handle_ctx *c, const char *buf)
{
    struct state *st = c->st;
    c->key = NULL;
    c->role = keyring_anonymous(&st->keys);
    if (!st->keys.enabled || !c->req.has_auth) {
        return true;
    }
    if (!c->validated) {
        challenge(c); /* or bad_cookie */
        return false;
    }
    struct keyring_key *k = keyring_find(&st->keys, c->req.key, c->req.key_len);
    enum keyring_result r = keyring_check(k, c->req.ctr, buf, c->len, c->now);
    if (r == KEYRING_OK) {
        c->key = k;
        c->role = &k->role;
        return true;
    }
    if (k != NULL) {
        k->rejects++;
    }
    if (r == KEYRING_REPLAYED) {
        reply_error(c, MSG_ERR_REPLAYED, "this ctr was used before or is older than the window");
    } else {
        reply_error(c, MSG_ERR_BAD_AUTH, MSG_AUTH_FAILED);
    }
    return false;
}

void handle_datagram(struct state *st, const struct reply_sink *out, const struct netaddr *from,
                     const char *buf, size_t len, double now)
{
    struct handle_ctx c;
    c.st = st;
    c.out = out;
    c.from = from;
    c.len = len;
    c.now = now;
    c.validated = out->proven;
    c.bad_cookie = false;
    c.key = NULL;
    c.role = keyring_anonymous(&st->keys);
    c.req.id.len = 0; /* not parsed yet: no id to echo; the parser sets it even on error */
    st->stats.datagrams_in++;
    st->stats.bytes_in += len;

    c.src = source_lookup_or_add(&st->sources, from, now);
    if (c.src == NULL) {
        return; /* no memory for a new source: nothing to answer with */
    }
    if (!within_rate(&c)) {
        return;
    }
    const char *detail = NULL;
    enum msg_err e = msg_parse_request(buf, len, st->cfg.max_request, &c.req, &detail);
    if (e != MSG_OK) {
        log_reject(&c, buf, e, detail);
        reply_error(&c, e, detail);
        return;
    }
    if (c.req.cookie_len > 0 && !c.validated) {
        c.validated = cookie_check(&st->cookie, from, c.req.cookie, c.req.cookie_len, now);
        c.bad_cookie = !c.validated;
    }
    if (!authenticate(&c, buf)) {
        return;
    }
    if ((unsigned)c.req.op >= MSG_OP_COUNT || handlers[c.req.op] == NULL) {
        reply_error(&c, MSG_ERR_UNKNOWN_OP, "unknown op");
        return;
    }
    st->stats.requests[c.req.op]++;
    handlers[c.req.op](&c);
}
