/* daemon/tree.h: the transform tree. Owns struct tree_node (an object's place in the tree: its
 * children, its cached world pose and velocity, the tick of its last change of parent) and the
 * operations that keep the tree consistent: attaching and detaching an object with its world
 * pose kept, orphaning the children of an object that goes away, and composing world poses after
 * each tick's smoothing.
 *
 * The model (docs/PROTOCOL.md, "Poses and the transform tree"): an object's local pose (store.h:
 * shown and shown_p, target and target_p) is in its parent's frame, or the world's for a root.
 * Its world pose is its parent's world pose composed with its local pose,
 *   q_world = q_pw * q_local,   p_world = p_pw + rotate(q_pw, p_local),
 * and its world velocity follows from its parent's and its own local velocity (store.h: omega,
 * vel, in the parent's frame):
 *   omega_world = omega_pw + rotate(q_pw, omega_local),
 *   vel_world   = vel_pw + omega_pw x rotate(q_pw, p_local) + rotate(q_pw, vel_local).
 * An object has at most MSG_DEPTH_MAX ancestors, so every walk up the tree is bounded.
 *
 * A tree_node is allocated the first time an object gets a parent or a child, and lives as long
 * as the object's memory (store.c frees it, and resets it when the memory is recycled). Objects
 * that never join a tree cost nothing here: their world pose is their local pose.
 *
 * Errors follow state.h, with two of the tree's own: UV_ELOOP (the new parent is the object or
 * one of its descendants: a cycle) and UV_EMLINK (some object would have more than
 * MSG_DEPTH_MAX ancestors). Time is ticks: a change goes out in the frame of the tick passed. */
#ifndef ORIENTD_TREE_H
#define ORIENTD_TREE_H

#include <stdbool.h>
#include <stdint.h>

#include "queue.h"
#include "quat.h"
#include "store.h"

struct tree_node {
    struct store_object *owner; /* the object whose node this is (for walks over children) */
    quat world_q; /* world pose and velocity as of the last tree_compose that reached it */
    vec3 world_p;
    vec3 world_omega, world_vel;
    struct queue children; /* its children's sibling links, in the order they joined */
    struct queue sibling;  /* its link in its parent's children; unlinked for a root */
    uint32_t n_children;
    uint64_t parent_tick; /* the tick whose frame carries its last change of parent; 0 never */
};

/* Empties n: no children, unlinked, identity world pose, parent_tick 0; the owner stays. */
void tree_node_reset(struct tree_node *n);

/* Scratch for tree_compose: the objects whose subtree a tick composes. Grows to the most objects
 * that ever changed in one tick, then never allocates again. The caller owns it. */
struct tree_work {
    struct store_object **roots;
    uint32_t n, cap;
};
void tree_work_close(struct tree_work *w);

/* o's world pose now, composed up its ancestors from their broadcast local poses (at most
 * MSG_DEPTH_MAX steps), and its world velocity likewise: exact at the moment of the call, for
 * get and lookup. */
void tree_world_pose(const struct store_object *o, quat *q, vec3 *p);
void tree_world_velocity(const struct store_object *o, vec3 *omega, vec3 *vel);

/* The world pose and velocity frames carry: the cache of the last tree_compose for an object in
 * a tree, the local pose for any other. O(1). */
static inline quat tree_frame_q(const struct store_object *o)
{
    return o->tree != NULL ? o->tree->world_q : o->shown;
}
static inline vec3 tree_frame_p(const struct store_object *o)
{
    return o->tree != NULL ? o->tree->world_p : o->shown_p;
}
static inline vec3 tree_frame_omega(const struct store_object *o)
{
    return o->tree != NULL ? o->tree->world_omega : o->omega;
}
static inline vec3 tree_frame_vel(const struct store_object *o)
{
    return o->tree != NULL ? o->tree->world_vel : o->vel;
}

/* Ancestors of o (0 for a root). */
uint32_t tree_depth(const struct store_object *o);

/* Objects whose parent is o. */
uint32_t tree_children(const struct store_object *o);

/* The first child of o and the next sibling of a child, in the order they joined (NULL ends). */
struct store_object *tree_first_child(const struct store_object *o);
struct store_object *tree_next_sibling(const struct store_object *child);

/* Makes parent (NULL: none, o becomes a root) o's parent for the frame of tick. With keep_world,
 * o keeps its world pose: its broadcast and target poses, its local velocity and its interp
 * samples are re-expressed in the new parent's frame, so nothing jumps; without (an object just
 * created, whose local pose the update that creates it gives), its local pose stays as it is.
 * The same parent again changes nothing. *visited (when not NULL) grows by the objects the checks
 * visited: the new parent's ancestors and, if o has children, its subtree (for its height). 0;
 * UV_ELOOP if parent is o or one of its descendants; UV_EMLINK if an object of o's subtree would
 * have more than MSG_DEPTH_MAX ancestors; UV_ENOMEM if a tree_node cannot be allocated. Nothing
 * changes on error. */
int tree_set_parent(struct store *s, struct store_object *o, struct store_object *parent,
                    bool keep_world, uint64_t tick, uint64_t *visited);

/* The objects of o's subtree (o included), counted up to limit + 1 at most: what the height walk
 * of tree_set_parent visits, for a caller that bounds or charges the work before it is done.
 * O(min(subtree, limit)). */
uint64_t tree_subtree_size(const struct store_object *o, uint64_t limit);

/* Takes o out of the tree before it is removed (store_remove): its children become roots that
 * keep their world poses, marked changed for tick (so the frame that carries the removal carries
 * their new state), and o leaves its parent's children. O(children). */
void tree_remove(struct store *s, struct store_object *o, uint64_t tick);

/* After a tick's smoothing: for each object in a tree whose broadcast pose changed in `tick`
 * (store.h's CHANGED list, newest end), recomputes the cached world pose and velocity of its
 * subtree, parents before children, and marks its descendants changed for tick. A settled
 * subtree is never visited. Should the scratch fail to grow, every tree is composed instead
 * (the same result, at the cost of the objects in trees): it never fails. Returns the objects
 * composed. */
uint32_t tree_compose(struct store *s, struct tree_work *w, uint64_t tick);

#endif /* ORIENTD_TREE_H */
