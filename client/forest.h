/* client/forest.h: the transform tree as orientctl tree prints it: the objects of one frame with
 * their parents and local poses, put in print order (roots first, each object right after its
 * parent's subtree so far, siblings sorted by name) with their depths.
 *
 * The objects come from the network, so nothing here trusts them. An object whose parent is not
 * in the forest (a GLOB did not match the parent) is a root with `orphan` set; a name given
 * twice keeps one node; a cycle of parents (which orientd never sends) is broken at its first
 * name in sort order, which becomes an orphan root. Walks use an explicit stack, so a chain of
 * any length cannot overflow the C stack. The forest owns its nodes. */
#ifndef ORIENT_CLIENT_FOREST_H
#define ORIENT_CLIENT_FOREST_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "msg.h"

struct forest_node {
    char name[MSG_NAME_MAX + 1];   /* NUL-terminated, a valid name */
    char parent[MSG_NAME_MAX + 1]; /* its parent's name; "" for a root */
    quat q;                        /* local orientation */
    vec3 p;                        /* local position; (0, 0, 0) when the frame carried none */
    uint32_t depth;                /* forest_sort: ancestors printed above it */
    bool orphan;                   /* forest_sort: it has a parent but is printed as a root */
};

struct forest {
    struct forest_node *nodes;
    size_t n, cap;
};

/* An empty forest (no allocation yet). */
void forest_init(struct forest *f);

/* Adds the object of one frame entry: its name, parent ("parent" as a name; none otherwise), q
 * and p. 0, or -1 when out of memory (f unchanged). */
int forest_add(struct forest *f, const struct msg_frame_entry *e);

/* Forgets every node and keeps the memory, for a frame that is started over. */
void forest_clear(struct forest *f);

/* Puts the nodes in print order, drops duplicate names and sets depth and orphan. 0, or -1 when
 * out of memory (the nodes are then sorted by name, depths unset). O(n log n). */
int forest_sort(struct forest *f);

/* Frees the nodes; f is empty again. */
void forest_close(struct forest *f);

#endif /* ORIENT_CLIENT_FOREST_H */
