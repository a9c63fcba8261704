/* lib/world.h: a subscriber's world state: the objects by name (objtab.h), each with the pose
 * the frames last gave it and the tick that pose came from, so that an older datagram never
 * overwrites a newer state, and removals kept as tombstones (with their tick) until a complete
 * keyframe passes them, so that a late frame cannot bring a removed object back.
 *
 * The world applies single frame entries and removals; which frames, in which order, is the
 * assembly's business (assembly.h). A change callback is told of every pose that changed and
 * every object removed. Not thread-safe; internal to liborient (not installed). */
#ifndef ORIENT_LIB_WORLD_H
#define ORIENT_LIB_WORLD_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "msg.h"
#include "objtab.h"
#include "orient/orient.h"

/* An object, or a tombstone (gone). pose.parent is refreshed to point at parent (or NULL)
 * whenever the pose is handed out: the table moves entries when it grows. */
struct world_obj {
    struct objtab_key key;
    orient_pose pose;
    char parent[MSG_NAME_MAX + 1]; /* "" for a root */
    int64_t tick;                  /* the tick of the state (or of the removal); -1 unknown */
    bool gone;
};

/* name and pose borrowed for the call; pose NULL: removed. */
typedef void (*world_change_cb)(void *ctx, const char *name, const orient_pose *pose);

struct world {
    struct objtab tab;
    size_t live; /* entries that are not tombstones */
    bool local;  /* the subscription's space: a local frame names every parent there is */
    world_change_cb on_change;
    void *ctx;
};

/* An empty world (no allocation yet). */
void world_init(struct world *w);

/* Applies one frame entry of tick (full: a keyframe, which names every parent there is): the
 * object takes the entry's pose unless its state (or its removal) is from tick or later.
 * 1 applied, 0 skipped, ORIENT_ENOMEM. */
int world_apply(struct world *w, int64_t tick, bool full, const struct msg_frame_entry *e);

/* Removes an object at tick, unless its state is from tick or later (an entry of the same frame
 * made it again). A name the world does not hold gets a tombstone. 1 removed, 0 skipped,
 * ORIENT_ENOMEM. */
int world_remove(struct world *w, int64_t tick, const char *name, size_t len);

/* A complete keyframe of tick was applied: objects whose state is older were not in it and are
 * removed (told to the callback); tombstones older than it are forgotten. Returns the count of
 * objects removed. */
size_t world_keyframe(struct world *w, int64_t tick);

/* The daemon restarted (its ticks start over): every state's tick becomes unknown and the
 * tombstones are forgotten; the poses stay until the new daemon's first complete keyframe. */
void world_new_epoch(struct world *w);

/* Forgets every object (no callbacks): a new subscription. */
void world_clear(struct world *w);

/* The live object of that name, or NULL. */
const orient_pose *world_find(struct world *w, const char *name, size_t len);

/* Calls cb for each live object; stops at and returns the first non-zero return. */
int world_foreach(struct world *w, orient_visit_cb cb, void *data);

/* Frees everything. */
void world_close(struct world *w);

#endif /* ORIENT_LIB_WORLD_H */
