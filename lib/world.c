/* lib/world.c: the subscriber's world state (see world.h). */
#include "world.h"

#include <string.h>

void world_init(struct world *w)
{
    memset(w, 0, sizeof *w);
    objtab_init(&w->tab, sizeof(struct world_obj));
}

static const orient_pose *hand_out(struct world_obj *o)
{
    o->pose.parent = o->parent[0] ? o->parent : NULL;
    return &o->pose;
}

/* The pose an entry gives, with the parent it names: an entry without "parent" keeps the one
 * known, except in frames that name every parent there is (full ones, local ones). */
static void take_entry(struct world *w, struct world_obj *o, bool full,
                       const struct msg_frame_entry *e)
{
    orient_pose *p = &o->pose;
    p->q[0] = e->q.w, p->q[1] = e->q.x, p->q[2] = e->q.y, p->q[3] = e->q.z;
    p->p[0] = e->has_p ? e->p.x : 0, p->p[1] = e->has_p ? e->p.y : 0;
    p->p[2] = e->has_p ? e->p.z : 0;
    p->omega[0] = e->has_velocity ? e->omega.x : 0, p->omega[1] = e->has_velocity ? e->omega.y : 0;
    p->omega[2] = e->has_velocity ? e->omega.z : 0;
    p->vel[0] = e->has_velocity ? e->vel.x : 0, p->vel[1] = e->has_velocity ? e->vel.y : 0;
    p->vel[2] = e->has_velocity ? e->vel.z : 0;
    if (e->parent == MSG_PARENT_NAME) {
        memcpy(o->parent, e->parent_name, e->parent_len); /* a valid name: the parser checked */
        o->parent[e->parent_len] = '\0';
    } else if (e->parent == MSG_PARENT_NONE || full || w->local) {
        o->parent[0] = '\0';
    }
    p->flags = (e->has_p ? ORIENT_POSE_P : 0u) | ORIENT_POSE_PARENT |
               (e->has_velocity ? ORIENT_POSE_VELOCITY : 0u);
}

static bool same(const double *a, const double *b, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        if (a[i] != b[i])
            return false;
    }
    return true;
}

static bool same_pose(const struct world_obj *o, const orient_pose *before, const char *parent)
{
    const orient_pose *p = &o->pose;
    return same(p->q, before->q, 4) && same(p->p, before->p, 3) &&
           same(p->omega, before->omega, 3) && same(p->vel, before->vel, 3) &&
           p->flags == before->flags && strcmp(o->parent, parent) == 0;
}

int world_apply(struct world *w, int64_t tick, bool full, const struct msg_frame_entry *e)
{
    bool created;
    struct world_obj *o = objtab_get(&w->tab, e->name, e->name_len, &created);
    if (!o)
        return e->name_len == 0 || e->name_len > MSG_NAME_MAX ? 0 : ORIENT_ENOMEM;
    if (!created && o->tick >= tick)
        return 0;
    bool was_live = !created && !o->gone;
    orient_pose before = o->pose;
    char parent[MSG_NAME_MAX + 1];
    memcpy(parent, o->parent, sizeof parent);
    take_entry(w, o, full, e);
    o->tick = tick;
    o->gone = false;
    if (!was_live)
        w->live++;
    if ((!was_live || !same_pose(o, &before, parent)) && w->on_change)
        w->on_change(w->ctx, o->key.name, hand_out(o));
    return 1;
}

static void bury(struct world *w, struct world_obj *o, int64_t tick)
{
    bool was_live = !o->gone;
    o->gone = true;
    o->tick = tick;
    if (was_live) {
        w->live--;
        if (w->on_change)
            w->on_change(w->ctx, o->key.name, NULL);
    }
}

int world_remove(struct world *w, int64_t tick, const char *name, size_t len)
{
    bool created;
    struct world_obj *o = objtab_get(&w->tab, name, len, &created);
    if (!o)
        return len == 0 || len > MSG_NAME_MAX ? 0 : ORIENT_ENOMEM;
    if (created) { /* a tombstone only: nothing was there */
        o->gone = true;
        o->tick = tick;
        return 0;
    }
    if (o->tick >= tick)
        return 0;
    bool was_live = !o->gone;
    bury(w, o, tick);
    return was_live;
}

/* Forgets the tombstones older than tick (all of them for INT64_MAX). A deletion re-places the
 * rest of its cluster, possibly into slot i: look at slot i again before going on. */
static void forget_tombstones(struct world *w, int64_t tick)
{
    for (size_t i = 0; i < w->tab.cap; i++) {
        struct world_obj *o;
        while ((o = objtab_slot(&w->tab, i)) != NULL && o->gone && o->tick < tick)
            objtab_del(&w->tab, o);
    }
}

size_t world_keyframe(struct world *w, int64_t tick)
{
    size_t removed = 0;
    for (size_t i = 0; i < w->tab.cap; i++) {
        struct world_obj *o = objtab_slot(&w->tab, i);
        if (o && !o->gone && o->tick < tick) {
            bury(w, o, tick);
            removed++;
        }
    }
    forget_tombstones(w, tick);
    return removed;
}

void world_new_epoch(struct world *w)
{
    forget_tombstones(w, INT64_MAX);
    for (size_t i = 0; i < w->tab.cap; i++) {
        struct world_obj *o = objtab_slot(&w->tab, i);
        if (o)
            o->tick = -1;
    }
}

void world_clear(struct world *w)
{
    objtab_close(&w->tab);
    w->live = 0;
}

const orient_pose *world_find(struct world *w, const char *name, size_t len)
{
    struct world_obj *o = objtab_find(&w->tab, name, len);
    return o && !o->gone ? hand_out(o) : NULL;
}

int world_foreach(struct world *w, orient_visit_cb cb, void *data)
{
    for (size_t i = 0; i < w->tab.cap; i++) {
        struct world_obj *o = objtab_slot(&w->tab, i);
        if (!o || o->gone)
            continue;
        int rc = cb(o->key.name, hand_out(o), data);
        if (rc != 0)
            return rc;
    }
    return 0;
}

void world_close(struct world *w)
{
    objtab_close(&w->tab);
}
