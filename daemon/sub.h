/* daemon/sub.h: subscribers and their groups. Owns every struct subscriber and struct
 * sub_group, the hash index of subscribers by exact source address, the hash index of groups by
 * (filter set, frame interval), and the expiry order.
 *
 * A group gathers the subscribers that want the same frames: the same set of globs (order and
 * duplicates do not matter) and the same interval `every` (a frame every `every` ticks). The
 * tick encodes one frame per group and sends that buffer to each member, so encoding cost grows
 * with groups, not subscribers. Groups are created and freed with their first and last member.
 * A member that joins an existing group is marked need_full: the tick sends it its own full frame
 * once, while the others keep getting deltas.
 *
 * Expiry: every subscription lasts the same timeout, so the order of (re)subscription is the
 * order of expiry; a renewal moves the subscriber to the newest end and sub_expire takes from
 * the oldest end in O(1) per expired subscriber. No per-tick scan.
 *
 * Costs: find, subscribe, renew, unsubscribe are O(1) amortized (both indexes are htab.h's);
 * memory is recycled through free lists and freed by sub_table_close. No I/O. Errors follow
 * state.h: 0 or a negative libuv code. */
#ifndef ORIENTD_SUB_H
#define ORIENTD_SUB_H

#include <stdbool.h>
#include <stdint.h>

#include "glob.h"
#include "htab.h"
#include "msg.h"
#include "netaddr.h"
#include "queue.h"

struct sub_group {
    uint32_t every;                          /* ticks between frames, >= 1 */
    size_t n_filters;                        /* 0: everything */
    struct msg_glob filters[MSG_FILTER_MAX]; /* sorted, no duplicates */
    bool match_all;                          /* no filters, or one of them is "*": skip matching */
    struct htab_node node;                   /* in the group index; recycled: the free list */
    struct queue members;                    /* its subscribers, through their group_link */
    uint32_t n_members;
    /* Frame schedule, kept here for the tick (sub_ never reads these beyond setting them up).
     * A new group frames at the next tick, full. */
    uint64_t next_frame_tick; /* send a frame when tick >= this; 0 = next tick */
    uint64_t last_frame_tick; /* tick of the previous frame; 0 = none yet */
    double next_keyframe_t;   /* daemon clock of the next full frame */
    uint32_t n_new;           /* members with need_full set */
    struct queue link;        /* on the table's list of live groups */
};

struct subscriber {
    struct netaddr addr;
    double expires; /* daemon clock, seconds */
    bool need_full; /* joined its group since the group's last frame: its next frame is full */
    struct sub_group *group;
    struct queue group_link; /* among its group's members */
    struct htab_node node;   /* in the subscriber index; recycled: the free list */
    struct queue expiry;     /* the table's expiry order, oldest first */
};

/* The table. Embed it anywhere; it must not move after init (its lists are circular through
 * it). Fields are private. */
struct sub_table {
    struct htab subs;   /* subscribers by address */
    struct htab groups; /* groups by (filter set, every) */
    uint32_t max_subscribers;
    struct queue group_list; /* every live group */
    struct queue expiry;     /* every subscriber, soonest expiry first */
    struct subscriber *free_subs;
    struct sub_group *free_groups;
};

/* ---- Lifecycle ------------------------------------------------------------------------ */

/* An empty table for at most max_subscribers (>= 1). 0; UV_EINVAL for 0; UV_ENOMEM or UV_EIO
 * if malloc or libsodium fails (nothing to close then). */
int sub_table_init(struct sub_table *t, uint32_t max_subscribers);
/* Frees every subscriber and group, live or recycled. Accepts NULL and a closed table. */
void sub_table_close(struct sub_table *t);

/* ---- Per request ---------------------------------------------------------------------- */

/* The subscriber at exactly this address, or NULL. */
struct subscriber *sub_find(const struct sub_table *t, const struct netaddr *a);

/* Subscribes a, or renews it: expires = now + timeout_s. The globs (n of them, 0 = all) and the
 * interval `every` select its group; a subscriber whose globs or interval changed moves to the
 * matching group. *out and *created are set on 0. UV_ENOSPC when a new subscriber would be one
 * too many; UV_ENOMEM if memory runs out (nothing changes then). */
int sub_subscribe(struct sub_table *t, const struct netaddr *a, const struct msg_glob *globs,
                  size_t n, uint32_t every, double now, double timeout_s, struct subscriber **out,
                  bool *created);

/* Removes s (the pointer dies); its group goes with its last member. */
void sub_unsubscribe(struct sub_table *t, struct subscriber *s);

/* Removes every subscriber whose expiry is at or before now; returns how many. */
uint32_t sub_expire(struct sub_table *t, double now);

/* ---- Used by the tick ----------------------------------------------------------------- */

/* True if a name of len bytes matches any of g's globs (proto/glob.h). */
bool sub_group_matches(const struct sub_group *g, const char *name, size_t len);

/* The live groups, in no particular order, and a group's members; NULL ends each walk. A walk
 * must not subscribe or unsubscribe on the way. */
struct sub_group *sub_group_first(const struct sub_table *t);
struct sub_group *sub_group_next(const struct sub_table *t, const struct sub_group *g);
struct subscriber *sub_member_first(const struct sub_group *g);
struct subscriber *sub_member_next(const struct sub_group *g, const struct subscriber *m);

/* Live subscribers and groups. */
uint32_t sub_count(const struct sub_table *t);
uint32_t sub_group_count(const struct sub_table *t);

/* The frame interval for a wanted rate: ceil(tick_hz / hz), at least 1; hz <= 0 (absent) or
 * above tick_hz gives 1. */
uint32_t sub_every(double tick_hz, double hz);

#endif /* ORIENTD_SUB_H */
