/* daemon/tree.c: the transform tree (see tree.h for the model and the contract).
 *
 * A pose here is (q, p) acting as x -> rotate(q, x) + p; composing A then B (B in A's frame) is
 * A * B = (qA qB, pA + rotate(qA, pB)), and the inverse of A is (qA*, -rotate(qA*, pA)). Keeping
 * an object's world pose across a change of parent from P to P' re-expresses its local pose L as
 * inv(P') * P * L: one rigid transform applied to its broadcast and target poses and to its
 * interp samples. Walks down the tree recurse: an object has at most MSG_DEPTH_MAX ancestors,
 * so the recursion is at most that deep. */
#include "tree.h"

#include <stdlib.h>
#include <uv.h>

#include "interp.h"

struct pose {
    quat q;
    vec3 p;
};

static const struct pose identity_pose = {{1, 0, 0, 0}, {0, 0, 0}};

static struct pose compose(struct pose a, struct pose b)
{
    return (struct pose){quat_mul(a.q, b.q), vec3_add(a.p, quat_rotate(a.q, b.p))};
}

static struct pose inverse(struct pose a)
{
    quat c = quat_conj(a.q);
    return (struct pose){c, vec3_scale(quat_rotate(c, a.p), -1.0)};
}

/* q renormalized, so that long products do not drift off unit. */
static quat unit(quat q)
{
    quat out;
    return quat_normalize(q, &out) ? out : q;
}

static struct pose shown_pose(const struct store_object *o)
{
    return (struct pose){o->shown, o->shown_p};
}

void tree_node_reset(struct tree_node *n)
{
    n->world_q = identity_pose.q;
    n->world_p = identity_pose.p;
    n->world_omega = n->world_vel = (vec3){0, 0, 0};
    queue_init(&n->children);
    queue_init(&n->sibling);
    n->n_children = 0;
    n->parent_tick = 0;
}

void tree_work_close(struct tree_work *w)
{
    free(w->roots);
    w->roots = NULL;
    w->n = w->cap = 0;
}

/* o's tree_node, allocated on first use (and counted in s->tree_nodes) with o's local pose as its
 * world pose (o is a root then); NULL if malloc fails. */
static struct tree_node *node_of(struct store *s, struct store_object *o)
{
    if (o->tree == NULL) {
        o->tree = malloc(sizeof *o->tree);
        if (o->tree == NULL)
            return NULL;
        s->tree_nodes++;
        o->tree->owner = o;
        tree_node_reset(o->tree);
    }
    if (o->parent == NULL && o->tree->n_children == 0) { /* not in a tree yet: world = local */
        o->tree->world_q = o->shown;
        o->tree->world_p = o->shown_p;
        o->tree->world_omega = o->omega;
        o->tree->world_vel = o->vel;
    }
    return o->tree;
}

/* ---- Walks ---------------------------------------------------------------------------- */

uint32_t tree_depth(const struct store_object *o)
{
    uint32_t d = 0;
    for (const struct store_object *a = o->parent; a != NULL; a = a->parent)
        d++;
    return d;
}

uint32_t tree_children(const struct store_object *o)
{
    return o->tree != NULL ? o->tree->n_children : 0;
}

/* The child whose sibling link is q in parent's list, or NULL at the list's end. */
static struct store_object *child_at(const struct store_object *parent, const struct queue *q)
{
    if (q == &parent->tree->children)
        return NULL;
    return queue_data(q, struct tree_node, sibling)->owner;
}

struct store_object *tree_first_child(const struct store_object *o)
{
    return o->tree != NULL ? child_at(o, queue_head(&o->tree->children)) : NULL;
}

struct store_object *tree_next_sibling(const struct store_object *child)
{
    return child_at(child->parent, queue_next(&child->tree->sibling));
}

void tree_world_pose(const struct store_object *o, quat *q, vec3 *p)
{
    struct pose w = shown_pose(o);
    for (const struct store_object *a = o->parent; a != NULL; a = a->parent)
        w = compose(shown_pose(a), w);
    *q = unit(w.q);
    *p = w.p;
}

/* The arithmetic of a tick's composition, written out here rather than called from quat.c: it
 * runs per object of every changed subtree per tick, where passing quaternions by value through
 * calls costs more than the arithmetic (as in smooth.c). */
static inline quat mul(quat a, quat b)
{
    return (quat){a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
                  a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                  a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                  a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

static inline vec3 cross(vec3 a, vec3 b)
{
    return (vec3){a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

static inline vec3 add(vec3 a, vec3 b)
{
    return (vec3){a.x + b.x, a.y + b.y, a.z + b.z};
}

/* rotate(q, v) for unit q: v + 2w (u x v) + 2 u x (u x v), u the vector part. */
static inline vec3 rotate(quat q, vec3 v)
{
    vec3 u = {q.x, q.y, q.z}, t = cross(u, v);
    t = (vec3){2 * t.x, 2 * t.y, 2 * t.z};
    return add(add(v, (vec3){q.w * t.x, q.w * t.y, q.w * t.z}), cross(u, t));
}

/* World pose and velocity of child, from its parent's (pq, pp, pomega, pvel). The product of
 * unit quaternions is not renormalized: it drifts by rounding only (an ulp or two per level,
 * at most 32 levels), and a tick composes from the local poses afresh, so nothing accumulates. */
static void child_motion(const struct store_object *c, quat pq, vec3 pp, vec3 pomega, vec3 pvel,
                         struct pose *w, vec3 *omega, vec3 *vel)
{
    vec3 r = rotate(pq, c->shown_p);
    *omega = add(pomega, rotate(pq, c->omega));
    *vel = add(add(pvel, cross(pomega, r)), rotate(pq, c->vel));
    *w = (struct pose){mul(pq, c->shown), add(pp, r)};
}

void tree_world_velocity(const struct store_object *o, vec3 *omega, vec3 *vel)
{
    const struct store_object *chain[MSG_DEPTH_MAX + 1] = {o};
    uint32_t n = 1;
    for (const struct store_object *a = o->parent; a != NULL && n <= MSG_DEPTH_MAX; a = a->parent)
        chain[n++] = a;
    struct pose w = shown_pose(chain[n - 1]);
    *omega = chain[n - 1]->omega;
    *vel = chain[n - 1]->vel;
    for (uint32_t i = n - 1; i-- > 0;)
        child_motion(chain[i], w.q, w.p, *omega, *vel, &w, omega, vel);
}

/* Objects in o's subtree (o included), counting at most limit + 1. */
static uint64_t count_subtree(const struct store_object *o, uint64_t limit)
{
    uint64_t n = 1;
    for (const struct store_object *c = tree_first_child(o); c != NULL && n <= limit;
         c = tree_next_sibling(c))
        n += count_subtree(c, limit - n);
    return n;
}

uint64_t tree_subtree_size(const struct store_object *o, uint64_t limit)
{
    return count_subtree(o, limit);
}

/* The longest chain of descendants below o (0 without children); *visited += objects seen. */
static uint32_t height(const struct store_object *o, uint64_t *visited)
{
    uint32_t h = 0;
    (*visited)++;
    for (const struct store_object *c = tree_first_child(o); c != NULL; c = tree_next_sibling(c)) {
        uint32_t hc = height(c, visited) + 1;
        if (hc > h)
            h = hc;
    }
    return h;
}

/* ---- Changing the tree ---------------------------------------------------------------- */

/* Applies the rigid transform r to o's local poses, velocity and interp samples. */
static void re_express(struct store_object *o, struct pose r)
{
    struct pose shown = compose(r, shown_pose(o));
    struct pose target = compose(r, (struct pose){o->target, o->target_p});
    o->shown = unit(shown.q);
    o->shown_p = shown.p;
    o->target = unit(target.q);
    o->target_p = target.p;
    o->omega = quat_rotate(r.q, o->omega);
    o->vel = quat_rotate(r.q, o->vel);
    if (o->history != NULL)
        interp_transform(o->history, r.q, r.p);
}

static struct pose world_of(const struct store_object *o)
{
    struct pose w = identity_pose;
    if (o != NULL)
        tree_world_pose(o, &w.q, &w.p);
    return w;
}

static void unlink_from_parent(struct store_object *o)
{
    if (o->parent != NULL) {
        queue_remove(&o->tree->sibling);
        o->parent->tree->n_children--;
        o->parent = NULL;
    }
}

int tree_set_parent(struct store *s, struct store_object *o, struct store_object *parent,
                    bool keep_world, uint64_t tick, uint64_t *visited)
{
    uint64_t seen = 0;
    if (parent == o->parent)
        return 0;
    if (parent != NULL) {
        uint32_t depth = 1; /* o's depth under parent */
        for (const struct store_object *a = parent; a != NULL; a = a->parent, depth++) {
            seen++;
            if (a == o) {
                if (visited)
                    *visited += seen;
                return UV_ELOOP;
            }
        }
        depth--;
        uint32_t below = tree_children(o) > 0 ? height(o, &seen) : 0;
        if (visited)
            *visited += seen;
        if (depth + below > MSG_DEPTH_MAX)
            return UV_EMLINK;
        if (node_of(s, parent) == NULL)
            return UV_ENOMEM;
    }
    if (node_of(s, o) == NULL)
        return UV_ENOMEM;
    if (keep_world)
        re_express(o, compose(inverse(world_of(parent)), world_of(o->parent)));
    unlink_from_parent(o);
    if (parent != NULL) {
        queue_insert_tail(&parent->tree->children, &o->tree->sibling);
        parent->tree->n_children++;
        o->parent = parent;
    }
    o->has_p = true; /* its local position is its offset from the parent, or the world's */
    o->tree->parent_tick = tick;
    store_mark_changed(s, o, tick);
    return 0;
}

void tree_remove(struct store *s, struct store_object *o, uint64_t tick)
{
    if (o->tree == NULL)
        return;
    struct pose w = world_of(o);
    struct store_object *c, *next;
    for (c = tree_first_child(o); c != NULL; c = next) {
        next = tree_next_sibling(c);
        re_express(c, w); /* a root now: its local pose is its world pose */
        queue_remove(&c->tree->sibling);
        c->parent = NULL;
        c->tree->parent_tick = tick;
        store_mark_changed(s, c, tick);
    }
    o->tree->n_children = 0;
    unlink_from_parent(o);
}

/* ---- Composing a tick ----------------------------------------------------------------- */

/* Caches o's world pose and velocity from its parent's cache (or its local pose for a root),
 * then its children's, marking them changed for tick. Returns the objects composed. */
static uint32_t compose_subtree(struct store *s, struct store_object *o, uint64_t tick)
{
    struct tree_node *n = o->tree;
    const struct store_object *p = o->parent;
    if (p == NULL) {
        n->world_q = o->shown;
        n->world_p = o->shown_p;
        n->world_omega = o->omega;
        n->world_vel = o->vel;
    } else {
        const struct tree_node *pn = p->tree;
        struct pose w;
        child_motion(o, pn->world_q, pn->world_p, pn->world_omega, pn->world_vel, &w,
                     &n->world_omega, &n->world_vel);
        n->world_q = w.q;
        n->world_p = w.p;
    }
    uint32_t count = 1;
    for (struct store_object *c = tree_first_child(o); c != NULL; c = tree_next_sibling(c)) {
        if (c->shown_tick != tick)
            store_mark_world_changed(s, c, tick);
        count += compose_subtree(s, c, tick);
    }
    return count;
}

/* True if an ancestor of o changed in tick: its subtree's walk reaches o. */
static bool ancestor_changed(const struct store_object *o, uint64_t tick)
{
    for (const struct store_object *a = o->parent; a != NULL; a = a->parent) {
        if (a->shown_tick == tick)
            return true;
    }
    return false;
}

static bool push_root(struct tree_work *w, struct store_object *o)
{
    if (w->n == w->cap) {
        uint32_t cap = w->cap ? w->cap * 2 : 64;
        struct store_object **v = realloc(w->roots, cap * sizeof *v);
        if (v == NULL)
            return false;
        w->roots = v;
        w->cap = cap;
    }
    w->roots[w->n++] = o;
    return true;
}

/* Without scratch: every tree from its root, marking the subtrees of objects that changed. */
static uint32_t compose_all(struct store *s, uint64_t tick)
{
    uint32_t count = 0;
    for (uint32_t i = 0; i < store_count(s); i++) {
        struct store_object *o = store_at(s, i);
        if (o->tree != NULL && o->parent == NULL) {
            /* compose_subtree marks every descendant; only those under a change need it, but
             * a spurious delta entry is harmless where a missing one would not be */
            count += compose_subtree(s, o, tick);
        }
    }
    return count;
}

uint32_t tree_compose(struct store *s, struct tree_work *w, uint64_t tick)
{
    w->n = 0;
    if (s->tree_nodes == 0)
        return 0; /* a flat world: every frame pose is the local one, no walk of CHANGED */
    /* Collect first: compose_subtree moves descendants to the newest end of the CHANGED list,
     * which this walk is reading. */
    for (struct store_object *o = store_changed_newest(s); o != NULL && o->shown_tick == tick;
         o = store_changed_older(s, o)) {
        if (o->tree != NULL && !ancestor_changed(o, tick) && !push_root(w, o))
            return compose_all(s, tick);
    }
    uint32_t count = 0;
    for (uint32_t i = 0; i < w->n; i++)
        count += compose_subtree(s, w->roots[i], tick);
    return count;
}
