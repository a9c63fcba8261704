/* daemon/removed.h: the names removed (deleted or expired) recently, for the "removed" array of
 * delta frames. Owns a growable ring of (tick, name) in tick order.
 *
 * A removal is recorded with the tick whose frames announce it; a group's frame takes the
 * entries newer than its previous frame; the tick trims entries that every group has already
 * announced. Growth doubles the ring (amortized O(1)); once at its peak size nothing allocates. */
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
};

/* An empty log (allocates on first use). */
void removed_init(struct removed_log *r);
/* Frees the ring. Accepts NULL. */
void removed_close(struct removed_log *r);

/* Records name (len 1..MSG_NAME_MAX) removed for the frames of tick. Ticks must not decrease.
 * False if memory runs out (the removal then goes out only in the next full frame). */
bool removed_add(struct removed_log *r, uint64_t tick, const char *name, size_t len);

/* Drops every entry with tick <= upto (announced to every group). */
void removed_trim(struct removed_log *r, uint64_t upto);

/* Entries, oldest first: i in 0..removed_count - 1. */
size_t removed_count(const struct removed_log *r);
const struct removed_entry *removed_at(const struct removed_log *r, size_t i);

#endif /* ORIENTD_REMOVED_H */
