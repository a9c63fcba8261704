/* daemon/handle.c: the request path and the handle_<op> dispatch table (see handle.h).
 *
 * Every handler receives a parsed, codec-validated request in a struct handle_ctx, checks it
 * against the state, applies it and answers through answer() or reply_error(), which enforce
 * the amplification rule. Replies are encoded into the transport's buffer (struct reply_sink):
 * no allocation on this path beyond the parser's. */
#include "handle.h"

#include <math.h>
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

/* The one detail of every forbidden: it says no more than the code. */
static const char forbidden_detail[] = "not permitted for this key (or without one)";

/* The role may not do this to this name (or at all): forbidden, the same words whatever the
 * missing permission, so the reply says no more than the code. */
static void forbid(struct handle_ctx *c)
{
    reply_error(c, MSG_ERR_FORBIDDEN, forbidden_detail);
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

/* ---- Updates: set, rotate and delete, alone or as the items of a batch ----------------- */

/* An update that is not applied: counted by its code (and against its key), *detail = why. */
static enum msg_err refuse(struct handle_ctx *c, enum msg_err code, const char *why,
                           const char **detail)
{
    count_reject(c, code);
    if (c->key != NULL) {
        c->key->rejects++;
    }
    *detail = why;
    return code;
}

/* What an applied set or rotate made, for the taps: the composed local pose and the sample's
 * time on the daemon clock. */
struct applied {
    quat q;
    vec3 p;
    double at;
};

/* Tells the taps about update u, applied at c->now (o: the object it made, NULL for a delete). */
static void tell_taps(struct handle_ctx *c, const struct msg_update *u,
                      const struct store_object *o, const struct applied *made)
{
    char source[NETADDR_TEXT_MAX];
    struct msg_tap_info e = {
        .kind = u->op,
        .name = u->name,
        .name_len = u->name_len,
        .has_seq = u->has_seq,
        .seq = u->seq,
        .has_t = u->has_t,
        .t = u->t,
        .at = made != NULL ? made->at : c->now,
        .arrival = c->now,
        .source = source,
        .source_len = netaddr_format(c->from, source, sizeof source),
        .key = c->key != NULL ? c->key->name : NULL,
        .key_len = c->key != NULL ? strlen(c->key->name) : 0,
        .teleport = u->teleport,
    };
    if (o != NULL && made != NULL) {
        e.q = made->q;
        e.p = made->p;
        e.has_p = o->has_p;
        e.mode = o->mode;
        smooth_own_settings(o, &e.smoothing);
        e.parent = o->parent != NULL ? o->parent->name : NULL;
        e.parent_len = o->parent != NULL ? o->parent->name_len : 0;
    }
    tap_publish(&c->st->taps, &e, c->now);
}

/* Applies update u to o (found or just created): maps the sender's time, smooths, records the
 * seq (unless it is a late sample's, older than the newest); *made says what it made, for the
 * taps. 0, or a negative error with o unchanged (state.h). */
static int apply_update(struct handle_ctx *c, struct store_object *o, const struct msg_update *u,
                        bool record_seq, struct applied *made)
{
    struct state *st = c->st;
    double sample_t = c->now;
    if (u->has_t) {
        if (!clock_observe(sender_clock(c), u->t, c->now)) {
            st->stats.t_refused++; /* not learnt from; it still maps, clamped to its arrival */
        }
        sample_t = clock_map(sender_clock(c), u->t, c->now);
    }
    struct smooth_update su;
    if (!smooth_update_from_msg(u, sample_t, &su)) {
        return UV_EINVAL; /* not a set or rotate: the callers never pass one */
    }
    made->at = sample_t;
    if (tap_active(&st->taps)) {
        smooth_target(o, &su, &made->q, &made->p);
    }
    int rc = smooth_apply(&st->smooth, &st->store, o, &su, c->now, st->tick + 1);
    if (rc == 0 && u->has_seq && record_seq) { /* only now: a failed update keeps its seq */
        store_seq_record(o, seq_id(c), u->seq);
    }
    return rc;
}

/* Makes parent o's parent (tree.h), after charging the walk of o's subtree to the address: at
 * most HANDLE_MOVE_UNPROVEN_MAX objects for an address that has not proven itself, its work
 * budget for one that has. A new object keeps the local pose its update gives; any other keeps
 * its world pose. */
static enum msg_err move(struct handle_ctx *c, struct store_object *o, struct store_object *parent,
                         bool created, const char **detail)
{
    struct state *st = c->st;
    if (parent != NULL && tree_children(o) > 0) {
        uint64_t limit = c->validated ? UINT64_MAX - 1 : HANDLE_MOVE_UNPROVEN_MAX;
        uint64_t n = tree_subtree_size(o, limit);
        if (n > limit) {
            return refuse(
                c, MSG_ERR_RATE_LIMITED,
                "moving more than " MSG_STR(
                    HANDLE_MOVE_UNPROVEN_MAX) " objects at once needs a proven address (a cookie)",
                detail);
        }
        if (!source_take_work(c->src, (double)n * HANDLE_TREE_STEPS, c->now)) {
            return refuse(c, MSG_ERR_RATE_LIMITED,
                          "over this address's work budget; move subtrees more slowly", detail);
        }
    }
    int rc = tree_set_parent(&st->store, o, parent, !created, st->tick + 1, NULL);
    if (rc == UV_ELOOP) {
        return refuse(c, MSG_ERR_CYCLE, "the parent is the object itself or one of its descendants",
                      detail);
    }
    if (rc == UV_EMLINK) {
        return refuse(c, MSG_ERR_TOO_DEEP,
                      "an object would have more than " MSG_STR(MSG_DEPTH_MAX) " ancestors",
                      detail);
    }
    if (rc != 0) {
        return refuse(c, MSG_ERR_INTERNAL, "out of memory", detail);
    }
    st->stats.reparents++;
    return MSG_OK;
}

/* The parent an update names, checked: readable by the role, and existing. */
static enum msg_err find_parent(struct handle_ctx *c, const struct msg_update *u,
                                struct store_object **parent, const char **detail)
{
    *parent = NULL;
    if (u->parent != MSG_PARENT_NAME) {
        return MSG_OK;
    }
    if (!keyring_may_read(c->role, u->parent_name, u->parent_len)) {
        return refuse(c, MSG_ERR_FORBIDDEN, forbidden_detail, detail);
    }
    *parent = store_find(&c->st->store, u->parent_name, u->parent_len);
    if (*parent == NULL) {
        return refuse(c, MSG_ERR_UNKNOWN_NAME, "parent: no object of that name", detail);
    }
    return MSG_OK;
}

/* interp's late samples (PROTOCOL.md "seq"): a set with t to an interp object whose sample
 * time is still ahead of the render time is inserted among its samples even when its seq is
 * older than the newest; seq then rejects only a repeat of the newest, and samples the render
 * time has passed. Not a rotate (it composes onto the newest target), a teleport, a change of
 * mode or a move in the tree: those are about the newest state. */
static bool late_sample(const struct handle_ctx *c, struct store_object *o,
                        const struct store_object *parent, const struct msg_update *u)
{
    if (u->op != MSG_OP_SET || !u->has_t || u->teleport || o->updates == 0 ||
        o->mode != MSG_MODE_INTERP || (u->mode != MSG_MODE_DEFAULT && u->mode != o->mode) ||
        (u->parent != MSG_PARENT_KEEP && parent != o->parent) ||
        store_seq_is_last(o, seq_id(c), u->seq))
        return false;
    double at = clock_map(sender_clock(c), u->t, c->now);
    return at > smooth_render_time(&c->st->smooth, o, c->now);
}

/* set and rotate: permission, parent, create or find, stale check, move in the tree, apply.
 * Nothing changes unless the whole update applies (a move is undone if smoothing refuses). */
static enum msg_err apply_set_rotate(struct handle_ctx *c, const struct msg_update *u,
                                     const char **detail)
{
    struct state *st = c->st;
    struct store_object *o, *parent;
    bool created;
    if (!keyring_may_write(c->role, u->name, u->name_len)) {
        return refuse(c, MSG_ERR_FORBIDDEN, forbidden_detail, detail);
    }
    enum msg_err e = find_parent(c, u, &parent, detail);
    if (e != MSG_OK) {
        return e;
    }
    int rc = state_get_or_create(st, u->name, u->name_len, c->now, &o, &created);
    if (rc != 0) {
        return rc == UV_ENOSPC
                   ? refuse(c, MSG_ERR_TOO_MANY_OBJECTS, "--max-objects reached", detail)
                   : refuse(c, MSG_ERR_INTERNAL, "out of memory", detail);
    }
    bool late = false;
    if (u->has_seq && !store_seq_newer(o, seq_id(c), u->seq)) {
        if (late_sample(c, o, parent, u)) {
            late = true;
        } else if (store_seq_resync(o, seq_id(c), u->seq)) {
            st->stats.seq_resyncs++; /* the sender's counter restarted (or a forgery pushed ours) */
        } else {
            st->stats.stale++;
            return refuse(c, MSG_ERR_STALE, "seq is not newer than the last applied one", detail);
        }
    }
    struct store_object *old_parent = o->parent;
    if (u->parent != MSG_PARENT_KEEP && parent != o->parent &&
        (e = move(c, o, parent, created, detail)) != MSG_OK) {
        if (created) {
            state_discard_object(st, o);
        }
        return e;
    }
    struct applied made;
    rc = apply_update(c, o, u, !late, &made);
    if (rc != 0) { /* o is unchanged; a new object must not stay behind at identity */
        if (created) {
            state_discard_object(st, o);
        } else if (o->parent != old_parent) {
            (void)tree_set_parent(&st->store, o, old_parent, true, st->tick + 1, NULL);
        }
        if (rc == UV_EALREADY) {
            st->stats.interp_dropped++;
            return refuse(c, MSG_ERR_STALE,
                          "interp: a sample at this t is held, or it is older than the window",
                          detail);
        }
        return refuse(c, MSG_ERR_INTERNAL, rc == UV_ENOMEM ? "out of memory" : NULL, detail);
    }
    st->stats.late_samples += late;
    if (u->op == MSG_OP_SET) {
        st->stats.updates_set++;
    } else {
        st->stats.updates_rotate++;
    }
    if (c->key != NULL) {
        c->key->updates++;
    }
    if (tap_active(&st->taps)) {
        tell_taps(c, u, o, &made);
    }
    if (!late) { /* a late sample is not the newest target: the federation needs only those */
        merge_local_update(st, o, made.at, u->teleport, c->now);
    }
    return MSG_OK;
}

static enum msg_err apply_delete(struct handle_ctx *c, const struct msg_update *u,
                                 const char **detail)
{
    struct state *st = c->st;
    if (!keyring_may_write(c->role, u->name, u->name_len)) {
        return refuse(c, MSG_ERR_FORBIDDEN, forbidden_detail, detail);
    }
    struct store_object *o = store_find(&st->store, u->name, u->name_len);
    if (o == NULL) {
        return refuse(c, MSG_ERR_UNKNOWN_NAME, "no object of that name", detail);
    }
    merge_remove(st, o, MERGE_DELETED, st->tick + 1, c->now);
    st->stats.deletes++;
    if (tap_active(&st->taps)) {
        tell_taps(c, u, NULL, NULL);
    }
    return MSG_OK;
}

/* One update as the request path applies it, alone or as an item of a batch: MSG_OK, or the
 * code it was refused with (counted; *detail says why). The caller answers. */
static enum msg_err apply_item(struct handle_ctx *c, const struct msg_update *u,
                               const char **detail)
{
    *detail = NULL;
    return u->op == MSG_OP_DELETE ? apply_delete(c, u, detail) : apply_set_rotate(c, u, detail);
}

/* set and rotate: an ack if asked; an error, but for stale only if asked. */
static void handle_update(struct handle_ctx *c)
{
    const struct msg_request *r = &c->req;
    const char *detail;
    enum msg_err e = apply_item(c, &r->u, &detail);
    if (e == MSG_OK) {
        if (r->ack) {
            answer(c, msg_encode_ack(c->out->buf, c->out->cap, &r->id, r->u.has_seq, r->u.seq));
        }
    } else if (e != MSG_ERR_STALE || r->ack) {
        send_error(c, e, detail);
    }
}

static void handle_delete(struct handle_ctx *c)
{
    const char *detail;
    enum msg_err e = apply_item(c, &c->req.u, &detail);
    if (e == MSG_OK) {
        answer(c, msg_encode_ack(c->out->buf, c->out->cap, &c->req.id, false, 0));
    } else {
        send_error(c, e, detail);
    }
}

/* batch: each item in order, exactly as if it came alone from this source (one datagram for the
 * rate limit). The ack lists the failures by index and code, trimmed to one payload and the
 * amplification budget; without ack, a batch is answered only when an item failed for a reason
 * other than stale, as a single update would be. */
static void handle_batch(struct handle_ctx *c)
{
    struct state *st = c->st;
    const struct msg_request *r = &c->req;
    struct msg_batch_failure failed[MSG_BATCH_MAX];
    size_t n_failed = 0;
    uint32_t applied = 0;
    bool worth_telling = r->ack;
    for (size_t i = 0; i < r->n_items; i++) {
        const struct msg_update *u = &r->items[i];
        const char *detail;
        enum msg_err e = u->err;
        if (e != MSG_OK) {
            (void)refuse(c, e, u->err_detail, &detail);
        } else {
            e = apply_item(c, u, &detail);
        }
        st->stats.batch_items++;
        if (e == MSG_OK) {
            applied++;
            continue;
        }
        failed[n_failed++] = (struct msg_batch_failure){(uint32_t)i, e};
        worth_telling = worth_telling || e != MSG_ERR_STALE;
    }
    if (!worth_telling) {
        return;
    }
    /* one payload at most, like every reply that lists (list's pages), and the budget */
    size_t cap = c->out->cap < st->cfg.payload_size ? c->out->cap : st->cfg.payload_size;
    if (!c->validated && budget(c) < cap) {
        cap = budget(c);
    }
    answer(c, msg_encode_batch_ack(c->out->buf, cap, &r->id, applied, failed, n_failed));
}

/* ---- Reads: get, lookup -------------------------------------------------------------- */

static void handle_get(struct handle_ctx *c)
{
    const struct msg_update *u = &c->req.u;
    if (!keyring_may_read(c->role, u->name, u->name_len)) {
        forbid(c); /* before the lookup: whether it exists is not for this role to know */
        return;
    }
    const struct store_object *o = store_find(&c->st->store, u->name, u->name_len);
    if (o == NULL) {
        reply_error(c, MSG_ERR_UNKNOWN_NAME, "no object of that name");
        return;
    }
    struct msg_object_info info = {
        .name = o->name,
        .name_len = o->name_len,
        .q = o->shown,
        .p = o->shown_p,
        .target = o->target,
        .target_p = o->target_p,
        .parent = o->parent != NULL ? o->parent->name : NULL,
        .parent_len = o->parent != NULL ? o->parent->name_len : 0,
        .children = tree_children(o),
        .age = c->now - o->updated,
        .updates = o->updates,
        .mode = o->mode,
    };
    struct smooth_info si;
    smooth_info_of(&c->st->smooth, o, &si);
    info.tau_ms = si.tau_s * 1000.0;
    info.delay_ms = si.delay_s * 1000.0;
    info.delay_auto = si.delay_auto;
    info.interval_ms = si.interval_s * 1000.0;
    info.spread_ms = si.spread_s * 1000.0;
    tree_world_pose(o, &info.world_q, &info.world_p);
    tree_world_velocity(o, &info.omega, &info.vel);
    answer(c, msg_encode_object(c->out->buf, c->out->cap, &info, &c->req.id));
}

/* lookup: the pose of `to` in the frame of `from`, inv(from_world) * to_world, from the
 * broadcast poses (tf2's lookupTransform at the latest time). Both names must be readable. */
static void handle_lookup(struct handle_ctx *c)
{
    const struct msg_request *r = &c->req;
    if (!keyring_may_read(c->role, r->from, r->from_len) ||
        !keyring_may_read(c->role, r->to, r->to_len)) {
        forbid(c);
        return;
    }
    const struct store_object *from = store_find(&c->st->store, r->from, r->from_len);
    const struct store_object *to = store_find(&c->st->store, r->to, r->to_len);
    if (from == NULL || to == NULL) {
        reply_error(c, MSG_ERR_UNKNOWN_NAME,
                    from == NULL ? "from: no object of that name" : "to: no object of that name");
        return;
    }
    quat qa, qb;
    vec3 pa, pb;
    tree_world_pose(from, &qa, &pa);
    tree_world_pose(to, &qb, &pb);
    quat inv = quat_conj(qa);
    struct msg_transform_info tf = {
        .from = from->name,
        .from_len = from->name_len,
        .to = to->name,
        .to_len = to->name_len,
        .q = quat_canonical(quat_mul(inv, qb)),
        .p = quat_rotate(inv, vec3_sub(pb, pa)),
        .t = c->now,
    };
    answer(c, msg_encode_transform(c->out->buf, c->out->cap, &tf, &c->req.id));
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
        .taps = st->taps.n,
        .tap_entries = st->taps.sent,
        .tap_dropped = st->taps.dropped,
        .groups = sub_group_count(&st->subs),
        .sources = source_count(&st->sources),
        .uptime_s = c->now,
        .rcvbuf = st->rcvbuf,
        .keys = keys,
        .n_keys = nk,
        .keys_total = st->keys.n,
        .auth = st->keys.enabled,
        .state = st->cfg.state[0] != 0,
        .ws = st->cfg.http_port != 0 || st->cfg.http_auto,
        .fed = st->cfg.nats[0] != 0,
        .version = ORIENT_VERSION,
        .cfg = &st->cfg,
        .interp_delays = st->interp_delays,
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

/* How long a subscription or tap lasts: --sub-timeout, or as long as the connection. */
static double sub_timeout(const struct handle_ctx *c)
{
    return c->out->held ? INFINITY : c->st->cfg.sub_timeout_s;
}

/* The `expires` of the reply: 0 says "until the connection closes". */
static double expires_said(const struct handle_ctx *c)
{
    return c->out->held ? 0 : c->st->cfg.sub_timeout_s;
}

/* subscribe with "tap":true: admin only; the entries carry only what the role may read (an
 * admin that reads nothing is refused, as its frames would be: no read globs means "all"). */
static void handle_tap(struct handle_ctx *c)
{
    struct state *st = c->st;
    const struct msg_request *r = &c->req;
    if (!keyring_is_admin(c->role) || !keyring_reads_anything(c->role)) {
        forbid(c);
        return;
    }
    struct msg_glob allow[MSG_FILTER_MAX];
    size_t n_allow = keyring_read_globs(c->role, allow);
    bool created;
    int rc = tap_subscribe(&st->taps, c->from, r->filters, r->n_filters, allow, n_allow, c->now,
                           sub_timeout(c), &created);
    if (rc != 0) {
        reply_failure(c, rc, MSG_ERR_TOO_MANY_SUBSCRIBERS,
                      "at most " MSG_STR(TAP_MAX) " taps at once");
        return;
    }
    log_peer(c, created ? LOG_INFO : LOG_DEBUG, created ? "tapped" : "renewed its tap",
             ": %zu filter(s); %u tap(s)", r->n_filters, (unsigned)st->taps.n);
    answer(c, msg_encode_tap_subscribed(c->out->buf, c->out->cap, expires_said(c), st->cfg.tap_rate,
                                        &r->id));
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
    if (r->tap) {
        handle_tap(c);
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
    int rc =
        sub_subscribe(&st->subs, &st->store, c->from, r->filters, r->n_filters, allow, n_allow,
                      every, r->sub_space, r->velocity, c->now, sub_timeout(c), &sub, &created);
    if (rc != 0) {
        reply_failure(c, rc, MSG_ERR_TOO_MANY_SUBSCRIBERS, "--max-subscribers reached");
        return;
    }
    log_peer(c, created ? LOG_INFO : LOG_DEBUG, created ? "subscribed" : "renewed",
             ": %zu filter(s), every %u tick(s); %u subscriber(s)", r->n_filters, (unsigned)every,
             (unsigned)sub_count(&st->subs));
    answer(c, msg_encode_subscribed(c->out->buf, c->out->cap, expires_said(c),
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
    if (tap_unsubscribe(&st->taps, c->from)) {
        log_peer(c, LOG_INFO, "ended its tap", "; %u tap(s)", (unsigned)st->taps.n);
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
    [MSG_OP_LOOKUP] = handle_lookup,
    [MSG_OP_BATCH] = handle_batch,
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
    enum msg_err e = msg_parse_request_in(st->parse_arena, buf, len, st->cfg.max_request, &c.req,
                                          st->items, st->items_cap, &detail);
    if (e != MSG_OK) {
        log_reject(&c, buf, e, detail);
        reply_error(&c, e, detail);
        return;
    }
    if (c.req.cookie_len > 0 && !c.validated) {
        c.validated = cookie_check_memo(&st->cookie, &c.src->cookie, from, c.req.cookie,
                                        c.req.cookie_len, now);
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
