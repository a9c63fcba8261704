/* daemon/tick.c: the tick schedule, per-tick upkeep and frame fan-out (see tick.h).
 *
 * The timer is one-shot and re-armed every tick for the time left until the next deadline, so
 * the rate follows uv_hrtime rather than libuv's millisecond timer rounding (a repeating 16 ms
 * timer would tick at 62.5 Hz instead of 60). */
#include "tick.h"

#include <stdlib.h>

#include "out.h"
#include "server.h"

/* libuv timers count whole milliseconds of a cached loop time: a tick may fire up to this much
 * after its deadline without being late. */
#define TICK_TIMER_SLACK_NS 1000000u

static void on_timer(uv_timer_t *t)
{
    tick_run(t->data);
}

/* Arms the timer for the next deadline (ms, rounded up so a tick is never early by design). */
static void arm(struct server *s, uint64_t now_ns)
{
    uint64_t wait_ns = s->deadline_ns > now_ns ? s->deadline_ns - now_ns : 0;
    uv_update_time(&s->loop);
    uv_timer_start(&s->timer, on_timer, (wait_ns + 999999) / 1000000, 0);
}

int tick_start(struct server *s)
{
    uint64_t now = uv_hrtime();
    s->last_tick_ns = now;
    s->deadline_ns = now + s->period_ns;
    uv_update_time(&s->loop);
    return uv_timer_start(&s->timer, on_timer, (s->period_ns + 999999) / 1000000, 0);
}

/* ---- Upkeep --------------------------------------------------------------------------- */

static void expire_objects(struct server *s, double now)
{
    if (!(s->cfg.object_ttl_s > 0)) {
        return;
    }
    bool announce = sub_group_count(&s->subs) > 0;
    struct store_object *o;
    while ((o = store_oldest(&s->store)) != NULL && now - o->updated > s->cfg.object_ttl_s) {
        if (announce) {
            removed_add(&s->removed, s->tick, o->name, o->name_len);
        }
        log_write(&s->log, LOG_DEBUG, "expired %s after %.3f s without update", o->name,
                  now - o->updated);
        store_remove(&s->store, o);
        s->stats.expired++;
    }
}

/* ---- Frames --------------------------------------------------------------------------- */

/* Doubles the frame arena (up to MSG_PARTS_MAX parts); false if it cannot grow. */
static bool grow_arena(struct server *s)
{
    if (s->parts_cap >= MSG_PARTS_MAX) {
        return false;
    }
    size_t cap = s->parts_cap * 2 > MSG_PARTS_MAX ? MSG_PARTS_MAX : s->parts_cap * 2;
    char *arena = realloc(s->arena, cap * s->cfg.payload_size);
    if (arena == NULL) {
        return false;
    }
    s->arena = arena;
    size_t *pl = realloc(s->part_len, cap * sizeof *pl);
    if (pl == NULL) {
        return false;
    }
    s->part_len = pl;
    s->parts_cap = cap;
    return true;
}

/* Writes g's objects and removed names into w; false if the arena filled up. */
static bool fill_frame(struct server *s, const struct sub_group *g, struct msg_frame_writer *w,
                       bool full)
{
    if (full) {
        uint32_t n = store_count(&s->store);
        for (uint32_t i = 0; i < n; i++) {
            const struct store_object *o = store_at(&s->store, i);
            if (sub_group_matches(g, o->name, o->name_len) &&
                !msg_frame_add_object(w, o->name, o->name_len, o->shown)) {
                return false;
            }
        }
    } else {
        for (const struct store_object *o = store_changed_newest(&s->store);
             o != NULL && o->shown_tick > g->last_frame_tick; o = store_changed_older(o)) {
            if (sub_group_matches(g, o->name, o->name_len) &&
                !msg_frame_add_object(w, o->name, o->name_len, o->shown)) {
                return false;
            }
        }
    }
    /* Removed since the previous frame, newest last; a name re-created since is live again. */
    size_t nr = removed_count(&s->removed);
    for (size_t i = nr; i-- > 0;) {
        const struct removed_entry *e = removed_at(&s->removed, i);
        if (e->tick <= g->last_frame_tick) {
            break;
        }
        if (sub_group_matches(g, e->name, e->len) &&
            store_find(&s->store, e->name, e->len) == NULL &&
            !msg_frame_add_removed(w, e->name, e->len)) {
            return false;
        }
    }
    return true;
}

/* Encodes g's frame for this tick into the arena; returns the number of parts. */
static size_t encode_frame(struct server *s, const struct sub_group *g, bool full, double now)
{
    for (;;) {
        struct msg_frame_writer w;
        msg_frame_begin(&w, s->arena, s->cfg.payload_size, s->parts_cap, s->part_len, s->tick, now,
                        full);
        bool ok = fill_frame(s, g, &w, full);
        size_t n = msg_frame_end(&w);
        if (ok) {
            return n;
        }
        if (!grow_arena(s)) {
            if (!s->frame_cap_warned) {
                log_write(&s->log, LOG_WARN, "frame truncated at %zu parts of %lu bytes", n,
                          (unsigned long)s->cfg.payload_size);
                s->frame_cap_warned = true;
            }
            return n;
        }
    }
}

static void send_frame(struct server *s, const struct sub_group *g, size_t nparts)
{
    for (const struct subscriber *m = g->members; m != NULL; m = m->group_next) {
        for (size_t i = 0; i < nparts; i++) {
            out_batch_add(s->batch, &m->addr.u.sa, m->addr.len, s->arena + i * s->cfg.payload_size,
                          s->part_len[i]);
        }
    }
    s->stats.frame_datagrams += (uint64_t)nparts * g->n_members;
}

static void broadcast(struct server *s, double now)
{
    uint64_t oldest = s->tick; /* the oldest previous frame of any group after this tick */
    for (struct sub_group *g = s->subs.groups; g != NULL; g = g->next) {
        if (s->tick >= g->next_frame_tick) {
            bool full = g->need_full || g->last_frame_tick == 0 || now >= g->next_keyframe_t;
            size_t nparts = encode_frame(s, g, full, now);
            send_frame(s, g, nparts);
            s->stats.frames++;
            g->last_frame_tick = s->tick;
            g->next_frame_tick = s->tick + g->every;
            if (full) {
                g->next_keyframe_t = now + s->cfg.keyframe_ms / 1000.0;
                g->need_full = false;
            }
        }
        if (g->last_frame_tick < oldest) {
            oldest = g->last_frame_tick;
        }
    }
    out_batch_flush(s->batch);
    removed_trim(&s->removed, oldest);
}

/* ---- The tick ------------------------------------------------------------------------- */

void tick_run(struct server *s)
{
    if (s->stopping) {
        return;
    }
    uint64_t t0 = uv_hrtime();
    /* Late: a whole tick slot missed, beyond the timer's 1 ms granularity. */
    bool late = t0 > s->deadline_ns + s->period_ns + TICK_TIMER_SLACK_NS;
    double dt = (double)(t0 - s->last_tick_ns) / 1e9;
    s->last_tick_ns = t0;
    s->tick++;
    s->stats.ticks++;
    double now = server_clock_at(s, t0);

    smooth_tick(&s->smooth, &s->store, now, dt, s->tick);
    expire_objects(s, now);
    uint32_t gone = sub_expire(&s->subs, now);
    if (gone > 0) {
        s->stats.sub_expired += gone;
        log_write(&s->log, LOG_INFO, "%u subscription(s) expired; %u subscriber(s)", (unsigned)gone,
                  (unsigned)sub_count(&s->subs));
    }
    broadcast(s, now);

    uint64_t t1 = uv_hrtime();
    stats_hist_record(&s->stats.tick_us, (t1 - t0) / 1000);
    if (late || t1 - t0 > s->period_ns) {
        /* Never catch up with a burst: the schedule restarts from now. */
        s->stats.overruns++;
        s->deadline_ns = t1 + s->period_ns;
    } else {
        s->deadline_ns += s->period_ns;
    }
    arm(s, t1);
}
