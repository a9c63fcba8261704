/* lib/assembly.c: frames assembled by tick (see assembly.h). */
#include "assembly.h"

#include <stdlib.h>
#include <string.h>

void assembly_init(struct assembly *a, struct world *w, assembly_frame_cb on_frame, void *ctx)
{
    memset(a, 0, sizeof *a);
    a->w = w;
    a->on_frame = on_frame;
    a->ctx = ctx;
    a->every = 1;
    a->give_up_ns = (uint64_t)(ASSEMBLY_GIVE_UP_MIN_S * 1e9);
    a->newest = a->floor = a->last_done = -1;
}

void assembly_set_rate(struct assembly *a, double hz, uint32_t every)
{
    double s = ASSEMBLY_GIVE_UP_MIN_S;
    if (hz > 0 && 2.0 / hz > s) /* NaN fails both tests */
        s = 2.0 / hz;
    if (s > 10.0) /* MSG_HZ_MIN: a frame every 10 s */
        s = 10.0;
    a->give_up_ns = (uint64_t)(s * 1e9);
    a->every = every ? every : 1;
}

/* ---- Applying -------------------------------------------------------------------------- */

struct apply {
    struct assembly *a;
    int64_t tick;
    bool full;
    size_t objects, removed;
};

static void on_object(void *ctx, const struct msg_frame_entry *e)
{
    struct apply *p = ctx;
    int rc = world_apply(p->a->w, p->tick, p->full, e);
    p->a->oom |= rc < 0;
    p->objects += rc > 0;
}

static void on_removed(void *ctx, const char *name, size_t len)
{
    struct apply *p = ctx;
    int rc = world_remove(p->a->w, p->tick, name, len);
    p->a->oom |= rc < 0;
    p->removed += rc > 0;
}

/* Applies one datagram of the frame (tick, full); its entries add to *p's counts. */
static void apply_part(struct apply *p, const char *buf, size_t len)
{
    struct msg_reply rep;
    struct msg_reply_handlers h = {.ctx = p, .object = on_object, .removed = on_removed};
    (void)msg_parse_reply(buf, len, &rep, &h, NULL); /* conn parsed it once: it is well formed */
}

/* The end of a frame: count it, reset the world to a complete keyframe, tell the owner. */
static void finish(struct assembly *a, struct apply *p, double t, uint32_t parts, uint32_t got)
{
    orient_frame f = {.tick = (uint64_t)p->tick, .t = t, .full = p->full, .parts = parts};
    f.complete = got == parts;
    f.missing = parts - got;
    a->parts_lost += f.missing;
    if (f.complete && p->full) {
        p->removed += world_keyframe(a->w, p->tick);
        a->floor = p->tick;
    }
    if (a->last_done >= 0 && p->tick > a->last_done) {
        uint64_t gap = (uint64_t)(p->tick - a->last_done) / a->every;
        a->frames_lost += gap > 1 ? gap - 1 : 0;
    }
    a->last_done = p->tick;
    a->frames++;
    f.objects = p->objects;
    f.removed = p->removed;
    if (a->on_frame)
        a->on_frame(a->ctx, &f);
}

static void finish_pending(struct assembly *a, struct assembly_pending *q)
{
    struct apply p = {.a = a, .tick = q->tick, .full = q->full};
    size_t start = 0;
    for (uint32_t i = 0; i < q->got; i++) {
        apply_part(&p, q->data + start, q->ends[i] - start);
        start = q->ends[i];
    }
    q->used = false;
    finish(a, &p, q->t, q->parts, q->got);
}

/* Applies every pending frame up to tick, oldest first; the incomplete ones are given up. */
static void finish_through(struct assembly *a, int64_t tick)
{
    for (;;) {
        struct assembly_pending *oldest = NULL;
        for (size_t i = 0; i < ASSEMBLY_PENDING_MAX; i++) {
            struct assembly_pending *q = &a->pend[i];
            if (q->used && q->tick <= tick && (!oldest || q->tick < oldest->tick))
                oldest = q;
        }
        if (!oldest)
            return;
        finish_pending(a, oldest);
    }
}

/* ---- Keeping parts --------------------------------------------------------------------- */

static bool reserve(void **buf, size_t *cap, size_t need, size_t elem)
{
    if (need <= *cap)
        return true;
    size_t n = *cap ? *cap : 16;
    while (n < need)
        n *= 2;
    void *p = realloc(*buf, n * elem);
    if (!p)
        return false;
    *buf = p;
    *cap = n;
    return true;
}

/* The pending frame of hdr's tick, started if new (giving up the oldest when all are in use). */
static struct assembly_pending *pending_for(struct assembly *a, const struct msg_reply *hdr,
                                            uint64_t now_ns)
{
    struct assembly_pending *free_q = NULL, *oldest = NULL;
    for (size_t i = 0; i < ASSEMBLY_PENDING_MAX; i++) {
        struct assembly_pending *q = &a->pend[i];
        if (q->used && q->tick == (int64_t)hdr->tick)
            return q->parts == hdr->parts ? q : NULL; /* a different count: malformed */
        if (!q->used && !free_q)
            free_q = q;
        if (q->used && (!oldest || q->tick < oldest->tick))
            oldest = q;
    }
    if (!free_q) {
        finish_through(a, oldest->tick);
        free_q = oldest;
    }
    if (!reserve((void **)&free_q->seen, &free_q->seen_cap, hdr->parts, 1))
        return NULL;
    memset(free_q->seen, 0, hdr->parts);
    free_q->used = true;
    free_q->tick = (int64_t)hdr->tick;
    free_q->t = hdr->t;
    free_q->full = hdr->full;
    free_q->parts = hdr->parts;
    free_q->got = 0;
    free_q->len = 0;
    free_q->first_ns = now_ns;
    return free_q;
}

static void keep_part(struct assembly *a, const char *buf, size_t len, const struct msg_reply *hdr,
                      uint64_t now_ns)
{
    struct assembly_pending *q = pending_for(a, hdr, now_ns);
    if (!q || q->seen[hdr->part]) /* a duplicated datagram, or no memory */
        return;
    if (!reserve((void **)&q->data, &q->cap, q->len + len, 1) ||
        !reserve((void **)&q->ends, &q->ends_cap, (size_t)q->got + 1, sizeof *q->ends)) {
        a->oom = true;
        return;
    }
    memcpy(q->data + q->len, buf, len);
    q->len += len;
    q->ends[q->got++] = q->len;
    q->seen[hdr->part] = 1;
    if (q->got == q->parts)
        finish_through(a, q->tick);
}

/* ---- Datagrams ------------------------------------------------------------------------- */

static void new_epoch(struct assembly *a)
{
    world_new_epoch(a->w);
    for (size_t i = 0; i < ASSEMBLY_PENDING_MAX; i++)
        a->pend[i].used = false;
    a->newest = a->floor = a->last_done = -1;
    a->restarts++;
}

void assembly_part(struct assembly *a, const char *buf, size_t len, const struct msg_reply *hdr,
                   uint64_t now_ns)
{
    int64_t tick = (int64_t)hdr->tick;
    if (hdr->parts == 0 || hdr->part >= hdr->parts || hdr->tick > (UINT64_C(1) << 53))
        return; /* not a part of anything: the daemon never sends it */
    if (a->suspect && hdr->full && tick < a->newest)
        new_epoch(a);
    if (tick > a->newest) {
        a->newest = tick;
        a->suspect = false;
    }
    if (tick < a->floor) {
        a->stale++;
        return;
    }
    if (tick <= a->last_done) {
        struct apply p = {.a = a, .tick = tick, .full = hdr->full};
        a->late++;
        apply_part(&p, buf, len);
        return;
    }
    if (hdr->parts == 1) {
        struct apply p = {.a = a, .tick = tick, .full = hdr->full};
        finish_through(a, tick - 1);
        apply_part(&p, buf, len);
        finish(a, &p, hdr->t, 1, 1);
        return;
    }
    keep_part(a, buf, len, hdr, now_ns);
}

void assembly_expire(struct assembly *a, uint64_t now_ns)
{
    for (;;) {
        uint64_t due = assembly_deadline(a);
        if (due == 0 || due > now_ns)
            return;
        int64_t tick = INT64_MAX;
        for (size_t i = 0; i < ASSEMBLY_PENDING_MAX; i++) {
            const struct assembly_pending *q = &a->pend[i];
            if (q->used && q->first_ns + a->give_up_ns == due && q->tick < tick)
                tick = q->tick;
        }
        finish_through(a, tick);
    }
}

uint64_t assembly_deadline(const struct assembly *a)
{
    uint64_t due = 0;
    for (size_t i = 0; i < ASSEMBLY_PENDING_MAX; i++) {
        const struct assembly_pending *q = &a->pend[i];
        uint64_t d = q->first_ns + a->give_up_ns;
        if (q->used && (due == 0 || d < due))
            due = d ? d : 1;
    }
    return due;
}

void assembly_reset(struct assembly *a)
{
    for (size_t i = 0; i < ASSEMBLY_PENDING_MAX; i++)
        a->pend[i].used = false;
    a->newest = a->floor = a->last_done = -1;
    a->suspect = false;
}

void assembly_close(struct assembly *a)
{
    for (size_t i = 0; i < ASSEMBLY_PENDING_MAX; i++) {
        free(a->pend[i].seen);
        free(a->pend[i].data);
        free(a->pend[i].ends);
    }
    memset(a->pend, 0, sizeof a->pend);
}
