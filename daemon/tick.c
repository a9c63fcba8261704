/* daemon/tick.c: the per-tick upkeep and the frame fan-out (see tick.h). */
#include "tick.h"

#include <stdlib.h>
#include <string.h>
#include <uv.h>

/* ---- The arena ------------------------------------------------------------------------ */

int tick_arena_init(struct tick_arena *a, size_t payload)
{
    memset(a, 0, sizeof *a);
    a->payload = payload;
    a->parts_cap = TICK_ARENA_PARTS_INITIAL;
    a->buf = malloc(a->parts_cap * payload);
    a->part_len = malloc(a->parts_cap * sizeof *a->part_len);
    return a->buf != NULL && a->part_len != NULL ? 0 : UV_ENOMEM;
}

void tick_arena_close(struct tick_arena *a)
{
    free(a->buf);
    free(a->part_len);
    a->buf = NULL;
    a->part_len = NULL;
    a->parts_cap = 0;
}

/* Doubles the arena (up to MSG_PARTS_MAX parts); false if it cannot grow. */
static bool grow_arena(struct tick_arena *a)
{
    if (a->parts_cap >= MSG_PARTS_MAX) {
        return false;
    }
    size_t cap = a->parts_cap * 2 > MSG_PARTS_MAX ? MSG_PARTS_MAX : a->parts_cap * 2;
    char *buf = realloc(a->buf, cap * a->payload);
    if (buf == NULL) {
        return false;
    }
    a->buf = buf;
    size_t *pl = realloc(a->part_len, cap * sizeof *pl);
    if (pl == NULL) {
        return false; /* buf is bigger than parts_cap says: harmless, the next growth reuses it */
    }
    a->part_len = pl;
    a->parts_cap = cap;
    return true;
}

/* ---- Upkeep --------------------------------------------------------------------------- */

static void expire_objects(struct state *st, double now)
{
    if (!(st->cfg.object_ttl_s > 0)) {
        return;
    }
    struct store_object *o;
    while ((o = store_oldest(&st->store)) != NULL && now - o->updated > st->cfg.object_ttl_s) {
        log_write(&st->log, LOG_DEBUG, "expired %s after %.3f s without update", o->name,
                  now - o->updated);
        merge_remove(st, o, MERGE_EXPIRED, st->tick, now);
        st->stats.expired++;
    }
}

static void expire_subscriptions(struct state *st, double now)
{
    uint32_t gone = sub_expire(&st->subs, now);
    if (gone > 0) {
        st->stats.sub_expired += gone;
        log_write(&st->log, LOG_INFO, "%u subscription(s) expired; %u subscriber(s)",
                  (unsigned)gone, (unsigned)sub_count(&st->subs));
    }
    if (tap_active(&st->taps) && (gone = tap_expire(&st->taps, now)) > 0) {
        st->stats.sub_expired += gone;
        log_write(&st->log, LOG_INFO, "%u tap(s) expired; %u tap(s)", (unsigned)gone,
                  (unsigned)st->taps.n);
    }
}

/* ---- Frames --------------------------------------------------------------------------- */

static bool moving(vec3 omega, vec3 vel)
{
    return omega.x != 0 || omega.y != 0 || omega.z != 0 || vel.x != 0 || vel.y != 0 || vel.z != 0;
}

/* o as g's frame carries it: its world pose (tree.h's cache), or its local pose with its parent
 * for a local space; p when it has a position or a parent; its parent in every full frame, and
 * in a delta when it changed since g's last frame ("parent":null for one detached since); the
 * velocities, in the same space, when g asks for them and o moves. */
static void entry_of(const struct sub_group *g, const struct store_object *o, bool full,
                     struct msg_frame_entry *e)
{
    bool local = g->space == MSG_SPACE_LOCAL;
    bool news = o->tree != NULL && o->tree->parent_tick > g->last_frame_tick;
    e->name = o->name;
    e->name_len = o->name_len;
    e->q = local ? o->shown : tree_frame_q(o);
    e->has_p = o->has_p || o->parent != NULL;
    e->p = local ? o->shown_p : tree_frame_p(o);
    e->parent = MSG_PARENT_KEEP;
    if (o->parent != NULL && (local || full || news)) {
        e->parent = MSG_PARENT_NAME;
        e->parent_name = o->parent->name;
        e->parent_len = o->parent->name_len;
    } else if (o->parent == NULL && news && !full) {
        e->parent = MSG_PARENT_NONE;
    }
    e->omega = local ? o->omega : tree_frame_omega(o);
    e->vel = local ? o->vel : tree_frame_vel(o);
    e->has_velocity = g->velocity && moving(e->omega, e->vel);
}

static bool add_entry(const struct sub_group *g, const struct store_object *o, bool full,
                      struct msg_frame_writer *w)
{
    struct msg_frame_entry e;
    entry_of(g, o, full, &e);
    return msg_frame_add(w, &e);
}

/* Writes every object of g into w: the dense array for a group without a filter, the set bits
 * of a filtered group (no glob is matched here: sub.h keeps the membership). False if the arena
 * filled up. */
static bool fill_full(const struct state *st, const struct sub_group *g, struct msg_frame_writer *w)
{
    const struct store *store = &st->store;
    if (g->match_all) {
        uint32_t n = store_count(store);
        for (uint32_t i = 0; i < n; i++) {
            if (!add_entry(g, store_at(store, i), true, w)) {
                return false;
            }
        }
        return true;
    }
    for (uint32_t wi = 0; wi < g->bit_words; wi++) {
        for (uint64_t bits = g->bits[wi]; bits != 0; bits &= bits - 1) {
            uint32_t slot = wi * 64 + (uint32_t)__builtin_ctzll(bits);
            const struct store_object *o = store_at_slot(store, slot);
            if (o != NULL && !add_entry(g, o, true, w)) {
                return false;
            }
        }
    }
    return true;
}

/* Whether o changed for g since g's previous frame. In local space an object whose only change
 * is its ancestors' is the same. */
static bool changed_for(const struct sub_group *g, const struct store_object *o)
{
    return o->shown_tick > g->last_frame_tick &&
           (g->space != MSG_SPACE_LOCAL || o->local_tick > g->last_frame_tick);
}

/* A delta: the objects of g that changed since its previous frame. Either the CHANGED list
 * (newest first, back to g's previous frame) with a membership test each, or, for a filtered
 * group with fewer objects than move each tick, g's own bits: so G groups of N / G objects each
 * cost O(N) a tick in all, not O(G x N). False if the arena filled up. */
static bool fill_delta(const struct state *st, const struct sub_group *g,
                       struct msg_frame_writer *w)
{
    const struct store *store = &st->store;
    if (!g->match_all && g->n_objects + g->bit_words < store_moving_count(store)) {
        for (uint32_t wi = 0; wi < g->bit_words; wi++) {
            for (uint64_t bits = g->bits[wi]; bits != 0; bits &= bits - 1) {
                const struct store_object *o =
                    store_at_slot(store, wi * 64 + (uint32_t)__builtin_ctzll(bits));
                if (o != NULL && changed_for(g, o) && !add_entry(g, o, false, w)) {
                    return false;
                }
            }
        }
        return true;
    }
    for (const struct store_object *o = store_changed_newest(store);
         o != NULL && o->shown_tick > g->last_frame_tick; o = store_changed_older(store, o)) {
        if (changed_for(g, o) && sub_group_has(g, o) && !add_entry(g, o, false, w)) {
            return false;
        }
    }
    return true;
}

/* Writes g's objects and removed names into w; false if the arena filled up. */
static bool fill_frame(const struct state *st, const struct sub_group *g,
                       struct msg_frame_writer *w, bool full)
{
    const struct store *store = &st->store;
    if (!(full ? fill_full(st, g, w) : fill_delta(st, g, w))) {
        return false;
    }
    /* Removed since the previous frame, newest last; a name re-created since is live again. A
     * group's first frame has no previous one: its members have nothing to remove. The object
     * is gone, so its name goes through the group's compiled globs: O(name) each. */
    size_t nr = g->last_frame_tick == 0 ? 0 : removed_count(&st->removed);
    for (size_t i = nr; i-- > 0;) {
        const struct removed_entry *e = removed_at(&st->removed, i);
        if (e->tick <= g->last_frame_tick) {
            break;
        }
        if (sub_group_matches(g, e->name, e->len) && store_find(store, e->name, e->len) == NULL &&
            !msg_frame_add_removed(w, e->name, e->len)) {
            return false;
        }
    }
    return true;
}

/* Encodes g's frame for this tick into the arena; returns the number of parts. */
static size_t encode_frame(struct state *st, struct tick_arena *a, const struct sub_group *g,
                           bool full, double now)
{
    for (;;) {
        struct msg_frame_writer w;
        msg_frame_begin(&w, a->buf, a->payload, a->parts_cap, a->part_len, st->tick, now, full);
        bool ok = fill_frame(st, g, &w, full);
        size_t n = msg_frame_end(&w);
        if (ok) {
            return n;
        }
        if (!grow_arena(a)) {
            if (!a->truncated_warned) {
                log_write(&st->log, LOG_WARN, "frame truncated at %zu parts of %zu bytes", n,
                          a->payload);
                a->truncated_warned = true;
            }
            return n;
        }
    }
}

/* True if the sink says m is behind (a stream peer's queue filling up). */
static bool lagging(const struct frame_sink *out, const struct subscriber *m)
{
    return out->lagging != NULL && out->lagging(out->ctx, &m->addr);
}

/* Which members of a group a frame goes to. */
enum recipients { TO_ALL, TO_OLD, TO_NEW };

/* Sends the frame in the arena to g's members (all, only those without need_full, or only those
 * with it, whose need_full it then clears) and flushes: the arena is rewritten by the next
 * encode, so no datagram may stay queued past this call. A lagging member gets only the group's
 * keyframes (`keyframe`): anything else it misses leaves it marked need_full, for a full frame
 * once it has caught up. Returns the members so marked: the group's n_new. */
static uint32_t send_frame(struct state *st, const struct tick_arena *a, struct sub_group *g,
                           const struct frame_sink *out, size_t nparts, enum recipients who,
                           bool keyframe)
{
    uint64_t members = 0;
    uint32_t deferred = 0;
    for (struct subscriber *m = sub_member_first(g); m != NULL; m = sub_member_next(g, m)) {
        if ((who == TO_OLD && m->need_full) || (who == TO_NEW && !m->need_full)) {
            continue;
        }
        if (!keyframe && lagging(out, m)) {
            m->need_full = true;
            deferred++;
            continue;
        }
        for (size_t i = 0; i < nparts; i++) {
            out->send(out->ctx, &m->addr, a->buf + i * a->payload, a->part_len[i]);
        }
        m->need_full = false;
        members++;
    }
    out->flush(out->ctx);
    st->stats.frames++;
    st->stats.frame_datagrams += (uint64_t)nparts * members;
    return deferred;
}

/* True if a member that waits for its own full frame can take one now: only then is it worth
 * encoding. */
static bool joiner_ready(const struct sub_group *g, const struct frame_sink *out)
{
    for (struct subscriber *m = sub_member_first(g); m != NULL; m = sub_member_next(g, m)) {
        if (m->need_full && !lagging(out, m)) {
            return true;
        }
    }
    return false;
}

/* The group's frame of this tick: one encoding for every member, plus one full frame for the
 * members that joined since the previous frame when this one is a delta. */
static void frame_group(struct state *st, struct tick_arena *a, struct sub_group *g,
                        const struct frame_sink *out, double now)
{
    bool full = g->last_frame_tick == 0 || now >= g->next_keyframe_t ||
                removed_lost_since(&st->removed, g->last_frame_tick);
    size_t nparts = encode_frame(st, a, g, full, now);
    if (full || g->n_new == 0) {
        g->n_new = send_frame(st, a, g, out, nparts, TO_ALL, full);
    } else {
        /* Who lags here stays need_full, and waits again in the second pass. */
        (void)send_frame(st, a, g, out, nparts, TO_OLD, false);
        if (joiner_ready(g, out)) {
            nparts = encode_frame(st, a, g, true, now);
        } /* else every joiner lags: the pass below only counts them, and sends nothing */
        g->n_new = send_frame(st, a, g, out, nparts, TO_NEW, false);
    }
    /* the members that got nothing this time: counted once, whichever pass put them off */
    st->stats.frames_deferred += g->n_new;
    g->last_frame_tick = st->tick;
    g->next_frame_tick = st->tick + g->every;
    if (full) {
        g->next_keyframe_t = now + st->cfg.keyframe_ms / 1000.0;
    }
}

static void broadcast(struct state *st, struct tick_arena *a, const struct frame_sink *out,
                      double now)
{
    /* The oldest previous frame of any group after this tick; a group that has not framed yet
     * starts with a full frame and needs no removal. */
    uint64_t oldest = st->tick;
    for (struct sub_group *g = sub_group_first(&st->subs); g != NULL;
         g = sub_group_next(&st->subs, g)) {
        if (st->tick >= g->next_frame_tick && sub_group_ready(g)) {
            frame_group(st, a, g, out, now);
        }
        if (g->last_frame_tick != 0 && g->last_frame_tick < oldest) {
            oldest = g->last_frame_tick;
        }
    }
    removed_trim(&st->removed, oldest);
}

/* ---- The tick ------------------------------------------------------------------------- */

void tick_run(struct state *st, struct tick_arena *arena, const struct frame_sink *out, double now,
              double dt)
{
    st->tick++;
    st->stats.ticks++;
    smooth_tick(&st->smooth, &st->store, now, dt, st->tick, &st->interp_delays);
    expire_objects(st, now);
    tree_compose(&st->store, &st->tree_work, st->tick); /* after both: they change local poses */
    expire_subscriptions(st, now);
    sub_classify(&st->subs, &st->store, st->tick,
                 (uint64_t)(SUB_CLASSIFY_STEPS_PER_S / st->cfg.tick_hz));
    broadcast(st, arena, out, now);
}
