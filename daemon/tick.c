/* daemon/tick.c: the tick schedule, per-tick upkeep and frame fan-out (see tick.h).
 *
 * The timer is a timerfd armed at each tick's absolute deadline on CLOCK_MONOTONIC (uv_hrtime's
 * clock), so the rate is exact (a repeating 16 ms libuv timer would tick at 62.5 Hz instead of
 * 60) and a tick starts within microseconds of its deadline, not up to a millisecond late. */
#include "tick.h"

#include <errno.h>
#include <stdint.h>
#include <stdlib.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include "out.h"
#include "server.h"

static void on_timer(uv_poll_t *p, int status, int events)
{
    (void)events;
    struct server *s = p->data;
    if (status < 0) { /* the descriptor broke: polling again would spin */
        log_write(&s->log, LOG_ERROR, "tick timer: %s", uv_strerror(status));
        server_stop(s);
        return;
    }
    /* Empty the timerfd (it stays readable until read); nothing to read is a spurious wakeup. */
    uint64_t expirations;
    if (read(s->tick_fd, &expirations, sizeof expirations) != sizeof expirations) {
        return;
    }
    tick_run(s);
}

/* Arms the timerfd for the absolute deadline s->deadline_ns (fires at once if it has passed). */
static int arm(struct server *s)
{
    struct itimerspec its = {
        .it_interval = {0, 0},
        .it_value = {(time_t)(s->deadline_ns / 1000000000u), (long)(s->deadline_ns % 1000000000u)},
    };
    if (timerfd_settime(s->tick_fd, TFD_TIMER_ABSTIME, &its, NULL) != 0) {
        return uv_translate_sys_error(errno);
    }
    return 0;
}

int tick_start(struct server *s)
{
    uint64_t now = uv_hrtime();
    s->last_tick_ns = now;
    s->deadline_ns = now + s->period_ns;
    int rc = arm(s);
    return rc != 0 ? rc : uv_poll_start(&s->timer, UV_READABLE, on_timer);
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
    /* Removed since the previous frame, newest last; a name re-created since is live again. A
     * group's first frame has no previous one: its members have nothing to remove. */
    size_t nr = g->last_frame_tick == 0 ? 0 : removed_count(&s->removed);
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

/* Which members of a group a frame goes to. */
enum recipients { TO_ALL, TO_OLD, TO_NEW };

/* Sends the frame in the arena to g's members (all, only those without need_full, or only those
 * with it, whose need_full it then clears) and flushes the batch: the arena is rewritten by the
 * next encode, so no datagram may stay queued past this call. */
static void send_frame(struct server *s, struct sub_group *g, size_t nparts, enum recipients who)
{
    uint64_t members = 0;
    for (struct subscriber *m = g->members; m != NULL; m = m->group_next) {
        if ((who == TO_OLD && m->need_full) || (who == TO_NEW && !m->need_full)) {
            continue;
        }
        for (size_t i = 0; i < nparts; i++) {
            out_batch_add(s->batch, &m->addr.u.sa, m->addr.len, s->arena + i * s->cfg.payload_size,
                          s->part_len[i]);
        }
        m->need_full = false;
        members++;
    }
    out_batch_flush(s->batch);
    s->stats.frames++;
    s->stats.frame_datagrams += (uint64_t)nparts * members;
}

/* The group's frame of this tick: one encoding for every member, plus one full frame for the
 * members that joined since the previous frame when this one is a delta. */
static void frame_group(struct server *s, struct sub_group *g, double now)
{
    bool full = g->last_frame_tick == 0 || now >= g->next_keyframe_t;
    size_t nparts = encode_frame(s, g, full, now);
    if (full || g->n_new == 0) {
        send_frame(s, g, nparts, TO_ALL);
    } else {
        send_frame(s, g, nparts, TO_OLD);
        send_frame(s, g, encode_frame(s, g, true, now), TO_NEW);
    }
    g->n_new = 0;
    g->last_frame_tick = s->tick;
    g->next_frame_tick = s->tick + g->every;
    if (full) {
        g->next_keyframe_t = now + s->cfg.keyframe_ms / 1000.0;
    }
}

static void broadcast(struct server *s, double now)
{
    uint64_t oldest = s->tick; /* the oldest previous frame of any group after this tick */
    for (struct sub_group *g = s->subs.groups; g != NULL; g = g->next) {
        if (s->tick >= g->next_frame_tick) {
            frame_group(s, g, now);
        }
        if (g->last_frame_tick < oldest) {
            oldest = g->last_frame_tick;
        }
    }
    removed_trim(&s->removed, oldest);
}

/* ---- The tick ------------------------------------------------------------------------- */

void tick_run(struct server *s)
{
    if (s->stopping) {
        return;
    }
    uint64_t t0 = uv_hrtime();
    /* Late: more than half a period behind its deadline. Keeping the schedule would make the
     * next tick follow this one closely (a catch-up); the schedule restarts from now instead. */
    bool late = t0 > s->deadline_ns + s->period_ns / 2;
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
    stats_record_tick(&s->stats, t1, (t1 - t0) / 1000);
    if (late || t1 - t0 > s->period_ns) {
        /* Never catch up with a burst: the schedule restarts from this tick's start, so the next
         * tick comes one period after it (at once if this one ran longer: the rate then follows
         * the work, one tick at a time, rather than idling a whole period after each). */
        s->stats.overruns++;
        s->deadline_ns = t0 + s->period_ns;
    } else {
        s->deadline_ns += s->period_ns;
    }
    int rc = arm(s);
    if (rc != 0) {
        /* Cannot happen with a valid descriptor and time; without a tick the daemon is useless,
         * so say why and stop rather than serve a frozen state. */
        log_write(&s->log, LOG_ERROR, "tick timer: %s", uv_strerror(rc));
        server_stop(s);
    }
}
