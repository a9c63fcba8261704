/* daemon/merge.c: stamps, tombstones and the application of remote records (see merge.h). */
#include "merge.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <uv.h>

#include "state.h"

/* ---- Time ---------------------------------------------------------------------------- */

uint64_t merge_time_us(const struct merge *m, double t)
{
    double us = (double)m->base_us + t * 1e6;
    return us <= 0 ? 0 : (uint64_t)llround(us);
}

double merge_clock(const struct merge *m, uint64_t us)
{
    return (double)((int64_t)us - m->base_us) / 1e6;
}

/* ---- Tombstones ---------------------------------------------------------------------- */

static struct merge_tomb *tomb_at(const struct merge *m, uint32_t i)
{
    return &m->tombs[(m->tomb_head + i) % MERGE_TOMBS];
}

struct tomb_key {
    const char *name;
    size_t len;
};

static bool tomb_eq(const struct htab_node *n, const void *key)
{
    const struct merge_tomb *t = htab_data(n, struct merge_tomb, node);
    const struct tomb_key *k = key;
    return t->name_len == k->len && memcmp(t->name, k->name, k->len) == 0;
}

/* The live tombstone of a name, or NULL. */
static struct merge_tomb *tomb_find(const struct merge *m, const char *name, size_t len, double now)
{
    if (m->tomb_count == 0)
        return NULL;
    struct tomb_key k = {name, len};
    struct htab_node *n =
        htab_find(&m->tomb_index, htab_hash(&m->tomb_index, name, len), tomb_eq, &k);
    struct merge_tomb *t = n != NULL ? htab_data(n, struct merge_tomb, node) : NULL;
    return t != NULL && t->at >= now - MERGE_TOMB_S ? t : NULL;
}

/* Forgets the oldest tombstones: those past MERGE_TOMB_S, and one more if the ring is full. */
static void tomb_expire(struct merge *m, double now)
{
    while (m->tomb_count > 0 &&
           (m->tomb_count == MERGE_TOMBS || tomb_at(m, 0)->at < now - MERGE_TOMB_S)) {
        htab_remove(&m->tomb_index, &tomb_at(m, 0)->node);
        m->tomb_head = (m->tomb_head + 1) % MERGE_TOMBS;
        m->tomb_count--;
    }
}

static void tomb_add(struct merge *m, const char *name, size_t len, uint64_t stamp_us,
                     uint64_t origin, double now)
{
    struct tomb_key k = {name, len};
    uint64_t h = htab_hash(&m->tomb_index, name, len);
    struct htab_node *n = htab_find(&m->tomb_index, h, tomb_eq, &k);
    if (n != NULL) { /* the name was removed before: keep the newer stamp, from now */
        struct merge_tomb *t = htab_data(n, struct merge_tomb, node);
        if (fedrec_newer(stamp_us, origin, t->stamp_us, t->origin)) {
            t->stamp_us = stamp_us;
            t->origin = origin;
        }
        t->at = now > t->at ? now : t->at;
        return;
    }
    tomb_expire(m, now);
    struct merge_tomb *t = tomb_at(m, m->tomb_count++);
    t->reassert = false;
    t->stamp_us = stamp_us;
    t->origin = origin;
    t->at = now;
    t->name_len = (uint8_t)len;
    memcpy(t->name, name, len);
    t->name[len] = '\0';
    t->node.hash = h;
    htab_insert(&m->tomb_index, &t->node);
}

/* ---- Lifecycle ----------------------------------------------------------------------- */

void merge_init_off(struct merge *m)
{
    memset(m, 0, sizeof *m);
}

int merge_init(struct merge *m, uint64_t origin, int64_t base_us, merge_publish_fn fn, void *ctx)
{
    merge_init_off(m);
    if (origin == 0 || origin >= FEDREC_ORIGIN_LIMIT || fn == NULL)
        return UV_EINVAL;
    m->tombs = malloc(sizeof *m->tombs * MERGE_TOMBS);
    if (m->tombs == NULL)
        return UV_ENOMEM;
    int rc = htab_init(&m->tomb_index, 0);
    if (rc != 0) {
        free(m->tombs);
        m->tombs = NULL;
        return rc;
    }
    m->on = true;
    m->origin = origin;
    m->base_us = base_us;
    m->publish = fn;
    m->publish_ctx = ctx;
    return 0;
}

void merge_close(struct merge *m)
{
    if (m->tombs != NULL)
        htab_close(&m->tomb_index);
    free(m->tombs);
    free(m->orphans);
    free(m->due_objects);
    free(m->due_tombs);
    merge_init_off(m);
}

/* ---- Local updates ------------------------------------------------------------------- */

/* The stamp of a local change to an object now stamped (us, origin): its arrival, or just
 * past the object's stamp. */
static uint64_t next_stamp(const struct merge *m, uint64_t us, double now)
{
    uint64_t t = merge_time_us(m, now);
    return t > us ? t : us + 1;
}

static void publish(struct merge *m, struct fedrec *r)
{
    r->origin = m->origin;
    r->oseq = ++m->oseq;
    m->publish(m->publish_ctx, r);
}

/* The record of o's target as o now is, under o's stamp. */
static void record_of(const struct merge *m, const struct store_object *o, double sample_t,
                      bool teleport, struct fedrec *r)
{
    *r = (struct fedrec){
        .q = o->target, .p = o->target_p, .has_p = o->has_p, .mode = o->mode, .teleport = teleport};
    memcpy(r->name, o->name, o->name_len + 1u);
    r->name_len = o->name_len;
    if (o->parent != NULL) {
        memcpy(r->parent, o->parent->name, o->parent->name_len + 1u);
        r->parent_len = o->parent->name_len;
    }
    smooth_own_settings(o, &r->smoothing);
    r->t_us = merge_time_us(m, sample_t);
    r->stamp_us = o->stamp_us;
}

void merge_local_update(struct state *st, struct store_object *o, double sample_t, bool teleport,
                        double now)
{
    struct merge *m = &st->merge;
    if (!m->on)
        return;
    uint64_t base = o->stamp_us;
    const struct merge_tomb *t = o->stamp_us == 0 ? tomb_find(m, o->name, o->name_len, now) : NULL;
    if (t != NULL && t->stamp_us > base)
        base = t->stamp_us; /* a name deleted lately: the new object must beat the delete */
    o->stamp_us = next_stamp(m, base, now);
    o->stamp_origin = m->origin;
    struct fedrec r;
    record_of(m, o, sample_t, teleport, &r);
    publish(m, &r);
}

bool merge_republish(struct state *st, const struct store_object *o)
{
    struct merge *m = &st->merge;
    if (!m->on || o->stamp_origin != m->origin)
        return false;
    struct fedrec r;
    record_of(m, o, merge_clock(m, o->stamp_us), false, &r);
    publish(m, &r);
    st->stats.fed.republished++;
    return true;
}

static void publish_tombstone(struct merge *m, const char *name, size_t len, uint64_t stamp_us)
{
    struct fedrec r = {.deleted = true, .stamp_us = stamp_us};
    memcpy(r.name, name, len);
    r.name[len] = '\0';
    r.name_len = len;
    publish(m, &r);
}

/* o's children into m->orphans; false if there is no room (they are then not published: the
 * next update of each, or a resync, settles them). */
static bool gather_children(struct merge *m, const struct store_object *o, uint32_t *n)
{
    *n = tree_children(o);
    if (*n > m->orphans_cap) {
        struct store_object **a = realloc(m->orphans, sizeof *a * *n);
        if (a == NULL)
            return false;
        m->orphans = a;
        m->orphans_cap = *n;
    }
    uint32_t i = 0;
    for (struct store_object *c = tree_first_child(o); c != NULL && i < *n;
         c = tree_next_sibling(c))
        m->orphans[i++] = c;
    *n = i;
    return true;
}

void merge_remove(struct state *st, struct store_object *o, enum merge_removal why, uint64_t tick,
                  double now)
{
    struct merge *m = &st->merge;
    uint32_t n = 0;
    if (!m->on || !gather_children(m, o, &n))
        n = 0;
    if (m->on && (why == MERGE_DELETED || (why == MERGE_EXPIRED && o->stamp_origin == m->origin))) {
        uint64_t stamp = next_stamp(m, o->stamp_us, now);
        tomb_add(m, o->name, o->name_len, stamp, m->origin, now);
        publish_tombstone(m, o->name, o->name_len, stamp);
    }
    state_remove_object(st, o, tick);
    for (uint32_t i = 0; i < n; i++) { /* roots now, their targets re-expressed in the world */
        struct store_object *c = m->orphans[i];
        merge_local_update(st, c, now, false, now);
    }
}

/* ---- Remote records ------------------------------------------------------------------ */

static enum merge_result counted(struct stats_fed *n, enum merge_result res)
{
    if (res == MERGE_APPLIED)
        n->applied++;
    else if (res == MERGE_OLDER)
        n->older++;
    else if (res == MERGE_REFUSED)
        n->refused++;
    return res;
}

/* Whether r is newer than what the state has of its object: o (NULL if absent) or the name's
 * tombstone. */
static bool beats(const struct merge *m, const struct fedrec *r, const struct store_object *o,
                  double now)
{
    if (o != NULL)
        return fedrec_newer(r->stamp_us, r->origin, o->stamp_us, o->stamp_origin);
    const struct merge_tomb *t = tomb_find(m, r->name, r->name_len, now);
    return t == NULL || fedrec_newer(r->stamp_us, r->origin, t->stamp_us, t->origin);
}

/* Appends v to a growing list; false if memory runs out (the record is then not sent again:
 * the object's next update settles the bucket). */
static bool push_due(uint32_t **list, uint32_t *n, uint32_t *cap, uint32_t v)
{
    if (*n == *cap) {
        uint32_t want = *cap ? 2 * *cap : 64;
        uint32_t *a = realloc(*list, sizeof *a * want);
        if (a == NULL)
            return false;
        *list = a;
        *cap = want;
    }
    (*list)[(*n)++] = v;
    return true;
}

/* Lists o, or else t, for merge_flush, once. */
static void mark_due(struct merge *m, struct store_object *o, struct merge_tomb *t)
{
    if (o != NULL && !o->reassert)
        o->reassert = push_due(&m->due_objects, &m->n_due_objects, &m->due_objects_cap, o->slot);
    else if (o == NULL && !t->reassert)
        t->reassert =
            push_due(&m->due_tombs, &m->n_due_tombs, &m->due_tombs_cap, (uint32_t)(t - m->tombs));
}

void merge_flush(struct state *st)
{
    struct merge *m = &st->merge;
    for (uint32_t i = 0; i < m->n_due_objects; i++) {
        struct store_object *o = store_at_slot(&st->store, m->due_objects[i]);
        if (o != NULL && o->reassert) { /* else removed, or its memory reused meanwhile */
            o->reassert = false;
            (void)merge_republish(st, o);
        }
    }
    for (uint32_t i = 0; i < m->n_due_tombs; i++) {
        struct merge_tomb *t = &m->tombs[m->due_tombs[i]];
        if (t->reassert) {
            t->reassert = false;
            publish_tombstone(m, t->name, t->name_len, t->stamp_us);
            st->stats.fed.republished++;
        }
    }
    m->n_due_objects = m->n_due_tombs = 0;
}

/* r did not beat what the state has (o, or the name's tombstone). The same record again (ours
 * back from the bucket, or one seen live and again in a resync) is MERGE_SAME. An older one may
 * have reached the bucket after the newer one it lost to, as the bucket keeps the last record to
 * arrive, not the newest: when the newer is this daemon's, it is published again, so the bucket
 * ends with the newest. */
static enum merge_result lost(struct state *st, const struct fedrec *r,
                              const struct store_object *o, double now)
{
    struct merge *m = &st->merge;
    const struct merge_tomb *t = o == NULL ? tomb_find(m, r->name, r->name_len, now) : NULL;
    uint64_t us = o != NULL ? o->stamp_us : t->stamp_us;
    uint64_t origin = o != NULL ? o->stamp_origin : t->origin;
    if (us == r->stamp_us && origin == r->origin)
        return MERGE_SAME;
    if (origin == m->origin)
        mark_due(m, (struct store_object *)o, (struct merge_tomb *)t);
    return MERGE_OLDER;
}

static enum merge_result remote_delete(struct state *st, const struct fedrec *r, double now)
{
    struct merge *m = &st->merge;
    struct store_object *o = store_find(&st->store, r->name, r->name_len);
    if (!beats(m, r, o, now))
        return lost(st, r, o, now);
    tomb_add(m, r->name, r->name_len, r->stamp_us, r->origin, now);
    if (o != NULL) {
        merge_remove(st, o, MERGE_REMOTE, st->tick + 1, now);
        st->stats.deletes++;
    }
    return MERGE_APPLIED;
}

/* The parent a record names: NULL for a root. One that has not arrived yet is created at the
 * identity (its own record follows); one deleted lately is not brought back, and the object is a
 * root until the daemon that removed the parent publishes it as one. *err on failure. */
static struct store_object *remote_parent(struct state *st, const struct fedrec *r, double now,
                                          int *err)
{
    *err = 0;
    if (r->parent_len == 0)
        return NULL;
    struct store_object *parent = store_find(&st->store, r->parent, r->parent_len);
    if (parent != NULL || tomb_find(&st->merge, r->parent, r->parent_len, now) != NULL)
        return parent;
    bool created;
    *err = state_get_or_create(st, r->parent, r->parent_len, now, &parent, &created);
    return *err == 0 ? parent : NULL;
}

static enum merge_result remote_set(struct state *st, const struct fedrec *r, double now)
{
    struct merge *m = &st->merge;
    struct store_object *o = store_find(&st->store, r->name, r->name_len);
    if (!beats(m, r, o, now))
        return lost(st, r, o, now);
    int err;
    struct store_object *parent = remote_parent(st, r, now, &err);
    bool created = false;
    if (err == 0 && o == NULL)
        err = state_get_or_create(st, r->name, r->name_len, now, &o, &created);
    if (err == 0 && parent != o->parent)
        err = tree_set_parent(&st->store, o, parent, !created, st->tick + 1, NULL);
    struct smooth_update su = {
        .op = SMOOTH_SET,
        .has_q = true,
        .q = r->q,
        .has_p = true, /* the record is the whole pose: no position is the origin */
        .p = r->has_p ? r->p : (vec3){0, 0, 0},
        .mode = r->mode,
        .teleport = r->teleport,
        .sample_t = fmin(merge_clock(m, r->t_us), now),
        .smoothing = r->smoothing,
        .exact = true,
    };
    if (err == 0)
        err = smooth_apply(&st->smooth, &st->store, o, &su, now, st->tick + 1);
    if (err != 0) {
        if (created)
            state_discard_object(st, o);
        return MERGE_REFUSED;
    }
    o->has_p = r->has_p;
    o->stamp_us = r->stamp_us;
    o->stamp_origin = r->origin;
    return MERGE_APPLIED;
}

enum merge_result merge_remote(struct state *st, const struct fedrec *r, double now)
{
    return counted(&st->stats.fed, r->deleted ? remote_delete(st, r, now) : remote_set(st, r, now));
}
