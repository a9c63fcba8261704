/* daemon/handle.c: the per-datagram path and the handle_<op> dispatch table (see handle.h).
 *
 * Every handler receives a parsed, codec-validated request in a struct handle_ctx, checks it
 * against the daemon's state, applies it and answers through answer() or reply_error(), which
 * enforce the amplification rule. Replies are encoded into the server's one reply buffer: no
 * allocation on this path. */
#include "handle.h"

#include <string.h>

#include "glob.h"
#include "out.h"
#include "server.h"

struct handle_ctx {
    struct server *s;
    const struct sockaddr *from;
    struct source *src;
    size_t len; /* bytes of the request datagram */
    double now;
    bool validated;  /* carries a cookie that proves the address */
    bool bad_cookie; /* carries a cookie that does not */
    struct msg_request req;
};

typedef void (*handle_fn)(struct handle_ctx *c);

/* ---- Replies ------------------------------------------------------------------------- */

static size_t budget(const struct handle_ctx *c)
{
    return HANDLE_AMPLIFICATION * c->len;
}

/* A reply the socket will not take now is dropped; out_reply has counted it. */
static void send_reply(struct handle_ctx *c, size_t n)
{
    (void)out_reply(&c->s->udp, &c->s->stats, c->from, c->s->reply, n);
}

static void count_reject(struct handle_ctx *c, enum msg_err code)
{
    if (code > MSG_OK && code < MSG_ERR_COUNT) {
        c->s->stats.rejected[code]++;
    }
}

/* Sends an error, trimmed to fit the budget of an unvalidated source: first without the detail,
 * then without the id; nothing (counted as suppressed) if even the bare code is too big. */
static void send_error(struct handle_ctx *c, enum msg_err code, const char *detail)
{
    struct server *s = c->s;
    const struct msg_id *id = &c->req.id;
    size_t n = msg_encode_error(s->reply, s->reply_cap, code, detail, id);
    if (!c->validated && n > budget(c)) {
        n = msg_encode_error(s->reply, s->reply_cap, code, NULL, id);
    }
    if (!c->validated && n > budget(c)) {
        n = msg_encode_error(s->reply, s->reply_cap, code, NULL, NULL);
    }
    if (n == 0 || (!c->validated && n > budget(c))) {
        s->stats.suppressed++;
        return;
    }
    send_reply(c, n);
}

static void reply_error(struct handle_ctx *c, enum msg_err code, const char *detail)
{
    count_reject(c, code);
    send_error(c, code, detail);
}

/* The answer to a source that has not proven its address and asked for more than the budget:
 * a bad cookie is told so, anyone else gets a challenge (if even that fits). */
static void challenge(struct handle_ctx *c)
{
    struct server *s = c->s;
    if (c->bad_cookie) {
        reply_error(c, MSG_ERR_BAD_COOKIE,
                    "cookie expired or not for this address; resend "
                    "without it for a new challenge");
        return;
    }
    char hex[COOKIE_HEX_LEN + 1];
    size_t hn = cookie_make(&s->cookie, c->from, c->now, hex);
    size_t n = hn ? msg_encode_challenge(s->reply, s->reply_cap, hex, hn, &c->req.id) : 0;
    if (n > budget(c)) {
        n = msg_encode_challenge(s->reply, s->reply_cap, hex, hn, NULL);
    }
    if (n == 0 || n > budget(c)) {
        s->stats.suppressed++;
        return;
    }
    s->stats.challenges++;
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
    if (c->validated || n <= budget(c)) {
        send_reply(c, n);
        return;
    }
    challenge(c);
}

/* ---- Handlers ------------------------------------------------------------------------ */

static bool globs_match(const struct msg_glob *g, size_t n, const char *name, size_t len)
{
    if (n == 0) {
        return true;
    }
    for (size_t i = 0; i < n; i++) {
        if (glob_match(g[i].text, name, len)) {
            return true;
        }
    }
    return false;
}

/* An update that is not applied because it is out of date: counted as a stale rejection, and
 * answered only to a sender that asked for replies. */
static void reject_stale(struct handle_ctx *c, const char *detail)
{
    count_reject(c, MSG_ERR_STALE);
    if (c->req.ack) {
        send_error(c, MSG_ERR_STALE, detail);
    }
}

/* set and rotate: create or find, stale check, map the sender's time, apply, record the seq
 * (once applied), ack if asked. */
static void handle_update(struct handle_ctx *c)
{
    struct server *s = c->s;
    const struct msg_request *r = &c->req;
    struct store_object *o;
    bool created;
    enum msg_err e = store_get_or_create(&s->store, r->name, r->name_len, c->now, &o, &created);
    if (e != MSG_OK) {
        reply_error(c, e, e == MSG_ERR_TOO_MANY_OBJECTS ? "--max-objects reached" : NULL);
        return;
    }
    if (r->has_seq && !store_seq_newer(o, c->src->key, r->seq)) {
        s->stats.stale++;
        reject_stale(c, "seq is not newer than the last applied one");
        return;
    }
    double sample_t = c->now;
    if (r->has_t) {
        source_observe_clock(c->src, r->t, c->now);
        sample_t = source_to_daemon_time(c->src, r->t, c->now);
    }
    struct smooth_update u;
    e = smooth_update_from_request(r, sample_t, &u) ? MSG_OK : MSG_ERR_INTERNAL;
    if (e == MSG_OK) {
        e = smooth_apply(&s->smooth, &s->store, o, &u, c->now, s->tick + 1);
    }
    if (e != MSG_OK) { /* o is unchanged; a new object must not stay behind at identity */
        if (created) {
            store_remove(&s->store, o);
        }
        if (e == MSG_ERR_STALE) {
            s->stats.interp_dropped++;
            reject_stale(c, "interp: a sample at this t is held, or it is older than the window");
        } else {
            reply_error(c, e, "out of memory");
        }
        return;
    }
    if (r->has_seq) { /* only now: an update that failed above must not use up its seq */
        store_seq_record(o, c->src->key, r->seq);
    }
    if (r->op == MSG_OP_SET) {
        s->stats.updates_set++;
    } else {
        s->stats.updates_rotate++;
    }
    if (r->ack) {
        answer(c, msg_encode_ack(s->reply, s->reply_cap, &r->id, r->has_seq, r->seq));
    }
}

static void handle_get(struct handle_ctx *c)
{
    struct server *s = c->s;
    const struct store_object *o = store_find(&s->store, c->req.name, c->req.name_len);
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
    answer(c, msg_encode_object(s->reply, s->reply_cap, &info, &c->req.id));
}

/* list: names in the store's dense order, from the one after "after", as many as fit one
 * payload, examining at most HANDLE_LIST_SCAN_MAX entries. When a page is full or the bound is
 * reached, the reply has more = true and next = the last entry examined whose successors are
 * still to come (the last name sent, or the non-matching entry the scan stopped at), so paging
 * with "after" = next visits every entry once. Paging is by position, so a name deleted between
 * pages may shift another past the cursor: list is a snapshot tool, frames are the consistent
 * view. */
static void handle_list(struct handle_ctx *c)
{
    struct server *s = c->s;
    const struct msg_request *r = &c->req;
    uint32_t start = 0;
    if (r->has_after) {
        const struct store_object *a = store_find(&s->store, r->after, r->after_len);
        if (a == NULL) {
            reply_error(c, MSG_ERR_UNKNOWN_NAME, "after: no such object; list again");
            return;
        }
        start = a->index + 1;
    }
    struct msg_names_writer w;
    size_t cap = s->cfg.payload_size < s->reply_cap ? s->cfg.payload_size : s->reply_cap;
    msg_names_begin(&w, s->reply, cap, &r->id); /* it keeps room for any "next" */
    bool more = false;
    const struct store_object *cursor = NULL; /* the last entry this page accounts for */
    uint32_t count = store_count(&s->store);
    uint32_t end = count - start > HANDLE_LIST_SCAN_MAX ? start + HANDLE_LIST_SCAN_MAX : count;
    for (uint32_t i = start; i < end; i++) {
        const struct store_object *o = store_at(&s->store, i);
        if (globs_match(r->filters, r->n_filters, o->name, o->name_len)) {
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
    struct server *s = c->s;
    struct store_object *o = store_find(&s->store, c->req.name, c->req.name_len);
    if (o == NULL) {
        reply_error(c, MSG_ERR_UNKNOWN_NAME, "no object of that name");
        return;
    }
    /* Announce it only if someone listens; a group created later starts with a full frame. */
    if (sub_group_count(&s->subs) > 0) {
        removed_add(&s->removed, s->tick + 1, o->name, o->name_len);
    }
    store_remove(&s->store, o);
    s->stats.deletes++;
    answer(c, msg_encode_ack(s->reply, s->reply_cap, &c->req.id, false, 0));
}

static void handle_stats(struct handle_ctx *c)
{
    struct server *s = c->s;
    struct stats_gauges g = {
        .objects = store_count(&s->store),
        .moving = store_moving_count(&s->store),
        .subscribers = sub_count(&s->subs),
        .groups = sub_group_count(&s->subs),
        .sources = source_count(&s->sources),
        .uptime_s = c->now,
        .rcvbuf = s->rcvbuf,
    };
    answer(c, stats_encode(&s->stats, &g, s->reply, s->reply_cap, &c->req.id));
}

static void handle_ping(struct handle_ctx *c)
{
    answer(c, msg_encode_pong(c->s->reply, c->s->reply_cap, c->now, &c->req.id));
}

static void format_addr(const struct sockaddr *sa, char *buf, size_t cap)
{
    char ip[INET6_ADDRSTRLEN] = "?";
    if (sa->sa_family == AF_INET6) {
        const struct sockaddr_in6 *a = (const struct sockaddr_in6 *)(const void *)sa;
        uv_ip6_name(a, ip, sizeof ip);
        snprintf(buf, cap, "[%s]:%u", ip, (unsigned)ntohs(a->sin6_port));
    } else {
        const struct sockaddr_in *a = (const struct sockaddr_in *)(const void *)sa;
        uv_ip4_name(a, ip, sizeof ip);
        snprintf(buf, cap, "%s:%u", ip, (unsigned)ntohs(a->sin_port));
    }
}

static socklen_t addr_len(const struct sockaddr *sa)
{
    return sa->sa_family == AF_INET6 ? sizeof(struct sockaddr_in6) : sizeof(struct sockaddr_in);
}

/* subscribe: always needs a proven address (a subscription is a stream of frames to it). */
static void handle_subscribe(struct handle_ctx *c)
{
    struct server *s = c->s;
    const struct msg_request *r = &c->req;
    if (!c->validated) {
        challenge(c);
        return;
    }
    struct sub_addr a;
    if (!sub_addr_set(&a, c->from, addr_len(c->from))) {
        reply_error(c, MSG_ERR_INTERNAL, "unsupported address family");
        return;
    }
    uint32_t every = sub_every((double)s->cfg.tick_hz, r->has_hz ? r->hz : 0);
    struct subscriber *sub;
    bool created;
    enum msg_err e = sub_subscribe(&s->subs, &a, r->filters, r->n_filters, every, c->now,
                                   s->cfg.sub_timeout_s, &sub, &created);
    if (e != MSG_OK) {
        reply_error(c, e, e == MSG_ERR_TOO_MANY_SUBSCRIBERS ? "--max-subscribers reached" : NULL);
        return;
    }
    enum log_level lv = created ? LOG_INFO : LOG_DEBUG;
    if (log_enabled(&s->log, lv)) {
        char who[80];
        format_addr(c->from, who, sizeof who);
        log_write(&s->log, lv, "%s %s: %zu filter(s), every %u tick(s); %u subscriber(s)",
                  created ? "subscribed" : "renewed", who, r->n_filters, (unsigned)every,
                  (unsigned)sub_count(&s->subs));
    }
    answer(c, msg_encode_subscribed(s->reply, s->reply_cap, s->cfg.sub_timeout_s,
                                    (double)s->cfg.tick_hz / every, every, &r->id));
}

static void handle_unsubscribe(struct handle_ctx *c)
{
    struct server *s = c->s;
    struct sub_addr a;
    if (sub_addr_set(&a, c->from, addr_len(c->from))) {
        struct subscriber *sub = sub_find(&s->subs, &a);
        if (sub != NULL) {
            sub_unsubscribe(&s->subs, sub);
            if (log_enabled(&s->log, LOG_INFO)) {
                char who[80];
                format_addr(c->from, who, sizeof who);
                log_write(&s->log, LOG_INFO, "unsubscribed %s; %u subscriber(s)", who,
                          (unsigned)sub_count(&s->subs));
            }
        }
    }
    /* Acked whether or not it was subscribed: unsubscribe is idempotent. */
    answer(c, msg_encode_ack(s->reply, s->reply_cap, &c->req.id, false, 0));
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

/* ---- The datagram path --------------------------------------------------------------- */

/* A debug line for a rejected datagram: its source and a sanitized sample of its start (the
 * bytes are the attacker's: printable ASCII only, at most 48). */
static void log_reject(struct handle_ctx *c, const char *buf, enum msg_err e, const char *detail)
{
    if (!log_enabled(&c->s->log, LOG_DEBUG)) {
        return;
    }
    char who[80], sample[49];
    format_addr(c->from, who, sizeof who);
    size_t n = c->len < 48 ? c->len : 48;
    for (size_t i = 0; i < n; i++) {
        unsigned char ch = (unsigned char)buf[i];
        sample[i] = ch >= 0x20 && ch < 0x7f ? (char)ch : '.';
    }
    sample[n] = '\0';
    log_write(&c->s->log, LOG_DEBUG, "rejected %s from %s (%s): %zu bytes \"%s\"", msg_err_name(e),
              who, detail ? detail : "", c->len, sample);
}

void handle_datagram(struct server *s, const struct sockaddr *from, const char *buf, size_t len)
{
    struct handle_ctx c;
    c.s = s;
    c.from = from;
    c.len = len;
    c.now = server_now(s);
    c.validated = c.bad_cookie = false;
    s->stats.datagrams_in++;
    s->stats.bytes_in += len;

    c.src = source_lookup_or_add(&s->sources, from, c.now);
    if (c.src == NULL) {
        return; /* an address family we do not serve, or no memory: nothing to answer to */
    }
    if (!source_take_token(&s->sources, c.src, c.now)) {
        s->stats.rate_limited++;
        count_reject(&c, MSG_ERR_RATE_LIMITED);
        if (source_may_send_rate_error(c.src, c.now)) {
            memset(&c.req.id, 0, sizeof c.req.id); /* not parsed: no id to echo */
            send_error(&c, MSG_ERR_RATE_LIMITED, "over --rate-limit; datagrams dropped");
        }
        return;
    }
    const char *detail = NULL;
    c.req.id.len = 0; /* the parser sets it when it can read one, even on error */
    enum msg_err e = msg_parse_request(buf, len, s->cfg.max_request, &c.req, &detail);
    if (e != MSG_OK) {
        log_reject(&c, buf, e, detail);
        reply_error(&c, e, detail);
        return;
    }
    if (c.req.cookie_len > 0) {
        c.validated = cookie_check(&s->cookie, from, c.req.cookie, c.req.cookie_len, c.now);
        c.bad_cookie = !c.validated;
    }
    if ((unsigned)c.req.op >= MSG_OP_COUNT || handlers[c.req.op] == NULL) {
        reply_error(&c, MSG_ERR_UNKNOWN_OP, "unknown op");
        return;
    }
    s->stats.requests[c.req.op]++;
    handlers[c.req.op](&c);
}
