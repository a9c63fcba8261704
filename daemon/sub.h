/* daemon/sub.h: subscribers and their groups. Owns every struct subscriber and struct
 * sub_group, the hash index of subscribers by exact source address, the hash index of groups by
 * what their frames hold, and the expiry order.
 *
 * A group gathers the subscribers that want the same frames: the same set of globs (order and
 * duplicates do not matter), the same read permission, the same interval `every` (a frame every
 * `every` ticks), the same space (world or local poses) and the same choice of velocities. The
 * tick encodes one frame per group and sends that buffer to each member, so encoding cost grows
 * with groups, not subscribers. Groups are created and freed with their first and last member.
 * A member that joins an existing group is marked need_full: the tick sends it its own full frame
 * once, while the others keep getting deltas.
 *
 * Membership: a group with a filter compiles its globs once (glob.h) and keeps one bit per object
 * slot (store.h) saying whether the object matches, so a keyframe walks the set bits and a delta
 * tests a bit: neither matches a glob per object. The bits are computed when they are needed
 * and never in one long stall: a new object is queued (sub_object_added) and a new group starts
 * unclassified, and sub_classify, called by each tick, works through both within a budget of
 * glob steps (one name byte through one compiled glob). A group frames only once it has
 * classified every object that existed when it was created. A queued object is classified in the
 * tick after its creation, before the frames, unless a flood of new names used up the budget: it
 * is then classified a few ticks later and marked changed, so its groups still get it in a
 * delta.
 *
 * Expiry: every subscription lasts the same timeout, so the order of (re)subscription is the
 * order of expiry; a renewal moves the subscriber to the newest end and sub_expire takes from
 * the oldest end in O(1) per expired subscriber. No per-tick scan. A subscription with an
 * infinite timeout (a WebSocket's: it lives as long as its connection) is on a list of its own
 * and never expires; its transport unsubscribes it when the connection closes.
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
#include "store.h"

/* Glob steps a second of ticks may spend on classification (sub_classify). Measured at about
 * 2.6 ns a step on the 2-core bench machine (bench/run measure 7), so this is about a tenth of a
 * core, and no tick runs long because of it (a tick's budget is this divided by the tick rate).
 * A new group with the worst filter (16 globs) over 65,536 objects of 64-byte names is ready in
 * 65,536 x 16 x 64 / 4e7 = 1.7 s. */
#define SUB_CLASSIFY_STEPS_PER_S 40000000.0

struct sub_group {
    uint32_t every;                          /* ticks between frames, >= 1 */
    enum msg_space space;                    /* world poses, or local poses with parents */
    bool velocity;                           /* entries carry omega and vel while moving */
    size_t n_filters;                        /* 0: everything */
    struct msg_glob filters[MSG_FILTER_MAX]; /* sorted, no duplicates */
    size_t n_allow;                          /* 0: no restriction */
    struct msg_glob allow[MSG_FILTER_MAX];   /* the members' read permission (keyring.h) */
    bool match_all;          /* neither filter nor permission restricts it: no bits */
    struct glob_prog *progs; /* n_filters, then n_allow compiled globs (NULL when match_all) */
    uint64_t *bits;          /* a bit per object slot: the object matches (filtered groups) */
    uint32_t bit_words;      /* words allocated in bits */
    uint32_t n_objects;      /* bits set: the objects it has (filtered groups) */
    uint32_t classify_next;  /* the next slot to classify; every one below is classified */
    uint32_t classify_end;   /* the slots that existed at creation: ready once next reaches it */
    struct htab_node node;   /* in the group index; recycled: the free list */
    struct queue members;    /* its subscribers, through their group_link */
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
    uint32_t filtered; /* groups with bits (not match_all) */
    uint32_t *pending; /* slots of objects created since the last classification */
    uint32_t npending, pending_cap;
    struct queue group_list; /* every live group */
    struct queue expiry;     /* every subscriber that expires, soonest expiry first */
    struct queue held;       /* the subscribers with an infinite timeout */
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

/* Subscribes a, or renews it: expires = now + timeout_s (INFINITY: never, until unsubscribed). The
 * globs (n of them, 0 = all; validated by the codec), the interval `every`, the space and velocity
 * select its group; a subscriber that asks for other frames moves to the matching group. allow
 * (n_allow globs, 0: none) restricts what the subscriber may see, its read permission (keyring.h):
 * it is part of the group's key, and a name is in the group only if it matches the filter and the
 * permission. A new filtered group compiles its globs and has the objects of store to classify.
 * *out and *created are set on 0. UV_ENOSPC when a new subscriber would be one too many; UV_ENOMEM
 * if memory runs out (nothing changes then). */
int sub_subscribe(struct sub_table *t, const struct store *store, const struct netaddr *a,
                  const struct msg_glob *globs, size_t n, const struct msg_glob *allow,
                  size_t n_allow, uint32_t every, enum msg_space space, bool velocity, double now,
                  double timeout_s, struct subscriber **out, bool *created);

/* Removes s (the pointer dies); its group goes with its last member. */
void sub_unsubscribe(struct sub_table *t, struct subscriber *s);

/* Removes every subscriber whose expiry is at or before now; returns how many. */
uint32_t sub_expire(struct sub_table *t, double now);

/* ---- Used by the tick ----------------------------------------------------------------- */

/* True if a name of len bytes matches any of g's filter globs and (when it has them) any of its
 * permission globs, through the compiled programs (for names without an object: removed ones). */
bool sub_group_matches(const struct sub_group *g, const char *name, size_t len);

/* True if object o is in g: always for a match_all group, else o's bit (valid once g is ready
 * and o has been classified, which sub_classify does before the tick frames). O(1). */
bool sub_group_has(const struct sub_group *g, const struct store_object *o);

/* True once g has classified every object (a match_all group always is): it may frame. */
bool sub_group_ready(const struct sub_group *g);

/* ---- Membership upkeep ----------------------------------------------------------------- */

/* A new object o: queued for classification into the filtered groups (no work now). When the
 * queue cannot grow, o is classified at once instead, so it is never missed. */
void sub_object_added(struct sub_table *t, const struct store_object *o);

/* Object o goes away: its bit is cleared in every filtered group (O(groups)). Call before
 * store_remove recycles its slot. */
void sub_object_removed(struct sub_table *t, const struct store_object *o);

/* Classifies the queued objects into every filtered group (marking changed, for `tick`, one that
 * joined a group after its first frame went out), then advances the groups that are not ready
 * yet over the objects of s, spending at most `steps` glob steps (an object is always classified
 * whole, so it may overrun by one object's worth). Returns the steps spent. */
uint64_t sub_classify(struct sub_table *t, struct store *s, uint64_t tick, uint64_t steps);

/* The live groups, in no particular order, and a group's members; NULL ends each walk. A walk
 * must not subscribe or unsubscribe on the way. */
struct sub_group *sub_group_first(const struct sub_table *t);
struct sub_group *sub_group_next(const struct sub_table *t, const struct sub_group *g);
struct subscriber *sub_member_first(const struct sub_group *g);
struct subscriber *sub_member_next(const struct sub_group *g, const struct subscriber *m);

/* Live subscribers and groups, and objects waiting to be classified. */
uint32_t sub_count(const struct sub_table *t);
uint32_t sub_group_count(const struct sub_table *t);
uint32_t sub_pending_count(const struct sub_table *t);

/* The frame interval for a wanted rate: ceil(tick_hz / hz), at least 1; hz <= 0 (absent) or
 * above tick_hz gives 1. */
uint32_t sub_every(double tick_hz, double hz);

#endif /* ORIENTD_SUB_H */
