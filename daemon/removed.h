/* daemon/removed.h: the names removed (deleted or expired) recently, for the "removed" array of
 * delta frames. Owns a growable ring of (tick, name) in tick order.
 *
 * A removal is recorded with the tick whose frames announce it; a group's frame takes the
 * entries newer than its previous frame; the tick trims entries that every group has already
 * announced. Growth doubles the ring (amortized O(1)); once at its peak size nothing allocates.
 * A removal that cannot be recorded (no memory) is not silently lost: the log remembers the
 * newest such tick, and a group whose previous frame is older gets a full frame instead of a
 * delta (removed_lost_since), which carries every removal implicitly. */
#ifndef ORIENTD_REMOVED_H
#define ORIENTD_REMOVED_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "msg.h"

struct removed_entry {
    uint64_t tick;
    uint8_t len;
    char name[MSG_NAME_MAX + 1];
};

struct removed_log {
    struct removed_entry *ring;
    size_t cap, head, count; /* entries ring[(head + i) % cap], i < count, oldest first */
    uint64_t lost_tick;      /* the newest tick with a removal not recorded; 0 = none */
};

/* An empty log (allocates on first use). */
void removed_init(struct removed_log *r);
/* Frees the ring. Accepts NULL. */
void removed_close(struct removed_log *r);

/* Records name (len 1..MSG_NAME_MAX) removed for the frames of tick. Ticks must not decrease.
 * False if it could not be recorded (no memory, or a bad length): the tick is then remembered
 * as lost, and removed_lost_since tells the groups that need a full frame for it. */
bool removed_add(struct removed_log *r, uint64_t tick, const char *name, size_t len);

/* True if a removal for a tick after `since` (a group's previous frame) could not be recorded:
 * that group's next frame must be full. */
bool removed_lost_since(const struct removed_log *r, uint64_t since);

/* Drops every entry with tick <= upto (announced to every group). */
void removed_trim(struct removed_log *r, uint64_t upto);

/* Entries, oldest first: i in 0..removed_count - 1. */
size_t removed_count(const struct removed_log *r);
const struct removed_entry *removed_at(const struct removed_log *r, size_t i);

#endif /* ORIENTD_REMOVED_H */
