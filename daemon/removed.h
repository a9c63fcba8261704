/* daemon/removed.h: the names removed (deleted or expired) recently, for the "removed" array of
 * delta frames. Owns a growable ring of (tick, name) in tick order.
 *
 * A removal is recorded with the tick whose frames announce it; a group's frame takes the
 * entries newer than its previous frame; the tick trims entries that every group has already
 * announced. Growth doubles the ring (amortized O(1)); once at its peak size nothing allocates.
 * The ring holds at most REMOVED_MAX entries: past that the oldest gives way (a group with a
 * slow rate and a flood of deletes cannot make it grow without bound). A removal that cannot be
 * kept (given way, or no memory) is not silently lost: the log remembers the newest such tick,
 * and a group whose previous frame is older gets a full frame instead of a delta
 * (removed_lost_since), which carries every removal implicitly. */
#ifndef ORIENTD_REMOVED_H
#define ORIENTD_REMOVED_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "msg.h"

/* Entries kept at most: 16384 of 80 bytes, 1.3 MB. A group frames at least every
 * tick_hz / MSG_HZ_MIN ticks, so only a delete rate above 16384 per that interval makes the
 * slowest groups fall back to full frames. */
#define REMOVED_MAX 16384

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
 * A full ring gives up its oldest entry, whose tick is then remembered as lost. False if this
 * one could not be recorded (no memory, or a bad length): its tick is remembered as lost.
 * removed_lost_since tells the groups that need a full frame for a lost one. */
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
