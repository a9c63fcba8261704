/* daemon/store.h: the daemon's named objects. Owns every struct store_object, the hash index by
 * name, the dense array used for full frames and list, and four intrusive orders over them:
 * the MOVING list (shown != target: the only objects a tick steps), the CHANGED list (ordered by
 * the tick of the last change to shown: delta frames walk it from the newest), the LRU list
 * (ordered by last update: TTL expiry takes from its oldest end) and a free list that recycles
 * removed objects so churn does not reach malloc.
 *
 * Pure state, no I/O, single-threaded. Time is the daemon clock in seconds (a double the caller
 * takes from uv_hrtime); every function that needs it takes `now`, so tests control time fully.
 *
 * Errors follow the daemon's convention (state.h): 0 or a negative libuv code.
 *
 * Costs: find, create, remove, touch, seq check, moving/changed relinks are O(1) (create
 * amortized: the dense array doubles when full, the index grows incrementally, htab.h). Nothing
 * on a per-datagram or per-tick path scans all objects or allocates once the store has reached
 * its peak size. The index is the daemon's keyed hash table (htab.h), so crafted names cannot
 * force collisions.
 *
 * Memory: sizeof(struct store_object) (448 bytes on x86-64, name inline, the local pose with
 * its position and velocity, the federation stamp) plus one to two pointers in the dense array
 * and 1.3 to 2.7 pointers of index per object (both double): about 494 bytes of resident memory per
 * object at 100,000 objects, measured (bench/run --only 5). An object in interp mode, or with a
 * tau_ms or delay_ms of its own, also holds one struct interp_history (608 bytes: samples, render
 * clock, its own settings), and an object in a tree one struct tree_node (160 bytes), each
 * allocated on first use and kept while the object's memory lives (recycled with it). */
#ifndef ORIENTD_STORE_H
#define ORIENTD_STORE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "htab.h"
#include "msg.h"
#include "queue.h"
#include "quat.h"

/* Names are the protocol's: 1..MSG_NAME_MAX bytes. Kept inline (NUL-terminated) so an object is
 * one allocation and recycles through the free list whatever its name. */
#define STORE_NAME_MAX MSG_NAME_MAX

/* Sources whose last seq an object remembers. A set from a fifth source evicts the least
 * recently accepted one; if that source comes back, its next seq is accepted whatever it is
 * (it starts a fresh record). Four covers the real cases (one owner, a few tools) in 64 bytes. */
#define STORE_SEQ_SOURCES 4

/* Smallest hash index: 64 buckets; it grows past a load of 3/4 (htab.h). */
#define STORE_INDEX_MIN 64

struct interp_history;
struct tree_node;

/* A seq more than this far behind the last applied one from its source is not a reordered
 * datagram (those come within a few seqs) but a counter that restarted, or a record pushed
 * ahead by a forged datagram; STORE_SEQ_RESYNC such seqs in a row, each newer than the one
 * before, are taken as the sender's new counter (store_seq_resync). So one forged datagram can
 * make at most STORE_SEQ_RESYNC_GAP + STORE_SEQ_RESYNC (11) of a sender's updates stale: a jump
 * of up to that many is waited out, a longer one is resynced after STORE_SEQ_RESYNC - 1. */
#define STORE_SEQ_RESYNC_GAP 8
#define STORE_SEQ_RESYNC     3

/* One remembered (source, last accepted seq) pair, and a resync in progress. source_key 0 marks
 * an empty slot. */
struct store_seq {
    uint64_t source_key;
    uint32_t seq;
    uint32_t resync_seq; /* the last far-behind seq of a run (its length: store_object.seq_runs) */
};

/* A named object. The caller may READ every field; it changes them only through store_ and
 * smooth_ functions. A pointer stays valid until store_remove or store_close of its object. */
struct store_object {
    /* The local pose, in the parent's frame (the world for a root): its target and what is
     * broadcast (smoothed toward it), and the velocity of the broadcast pose over the last tick
     * (omega: angular, rad/s, in the parent's frame; vel: m/s), zero once settled. */
    quat target;   /* target orientation after composition (unit) */
    quat shown;    /* broadcast (smoothed) orientation (unit) */
    vec3 target_p; /* target position (m) */
    vec3 shown_p;  /* broadcast position (m) */
    vec3 omega, vel;
    struct store_object *parent; /* NULL for a root (tree.h) */
    struct tree_node *tree;      /* world pose and children (tree.h); NULL until it is in a tree */
    double updated;      /* daemon clock (s) of the last applied update (creation if none) */
    uint64_t updates;    /* updates applied; 0 until the first smooth_apply */
    uint64_t shown_tick; /* tick whose frame carries the latest change of shown; 0 = never */
    uint64_t local_tick; /* ...of its local pose or velocity (shown_tick also moves with an
                            ancestor's, for its world pose: tree.h) */
    uint64_t stamp_us, stamp_origin; /* federation (merge.h): the stamp of its target; 0 none */
    struct store_seq seqs[STORE_SEQ_SOURCES]; /* most recently accepted first */
    struct queue moving;                      /* on the MOVING list, or unlisted */
    struct queue changed;                     /* on the CHANGED list iff shown_tick != 0 */
    struct queue lru;                         /* LRU by last update; oldest at the head */
    struct htab_node node;                    /* in the index; when recycled, the free list */
    struct interp_history *history;           /* interp samples, render clock and the object's own
                                                 smoothing (interp.h); NULL until first needed */
    uint32_t index;                           /* position in the dense array */
    uint32_t slot;      /* stable id of this memory, 0..store_slot_count-1, kept when recycled */
    enum msg_mode mode; /* SNAP, FOLLOW or INTERP (never DEFAULT) */
    bool has_p;         /* it has a position (one was given, or it is or was in a tree) */
    uint8_t name_len;   /* 1..STORE_NAME_MAX */
    bool reassert;      /* federation: its record is due again (merge_flush) */
    uint8_t seq_runs[STORE_SEQ_SOURCES]; /* per seqs[i]: far-behind seqs in a row, each newer
                                            than the previous (apart, so seqs[] packs in 16s) */
    char name[STORE_NAME_MAX + 1];       /* NUL-terminated */
};

/* The store. Embed it anywhere (the caller owns its memory); it must not move after
 * store_init (its lists are circular through it). Fields are private. */
struct store {
    struct htab index;           /* objects by name */
    struct store_object **dense; /* every live object, 0..count-1, for full frames and list */
    uint32_t count, dense_cap;
    uint32_t max_objects;
    uint32_t moving_count;
    struct queue moving;            /* MOVING list, any order */
    struct queue changed;           /* CHANGED list by shown_tick, newest last */
    struct queue lru;               /* LRU list by last update, newest last */
    struct store_object *free_list; /* recycled objects, linked by node.next */
    uint32_t free_count;
    struct store_object **slots; /* slot -> live object, or NULL while its memory is free */
    uint32_t nslots, slots_cap;
    /* objects, live or recycled, that have a tree_node (tree.c allocates one the first time an
     * object gets a parent or a child; it lives until store_close): 0 is a flat world, which
     * tree_compose need not walk */
    uint32_t tree_nodes;
};

/* ---- Lifecycle ------------------------------------------------------------------------ */

/* Initializes an empty store that holds at most max_objects (>= 1) objects. 0; UV_EINVAL for
 * max_objects 0; UV_ENOMEM or UV_EIO if malloc or libsodium fails (nothing to close then). */
int store_init(struct store *s, uint32_t max_objects);

/* Frees every object (live and recycled), their histories and the index. Accepts NULL and a store
 * already closed; the store must be initialized again before reuse. */
void store_close(struct store *s);

/* ---- Lookup, create, remove (per datagram) ------------------------------------------- */

/* The object named by len bytes at name (no NUL needed), or NULL. A len of 0 or above
 * STORE_NAME_MAX gives NULL. Names are compared as bytes; the store does not check the charset
 * (the codec does). */
struct store_object *store_find(const struct store *s, const char *name, size_t len);

/* Finds the named object or creates it: *out set, *created true for a new one. A new object has
 * target = shown = identity at the origin, no parent, updated = now, updates = 0, mode FOLLOW,
 * no seq records, is on no list but LRU (as the newest); smooth_apply gives it its first target.
 * Returns 0; UV_ENOSPC when it would be object max_objects + 1; UV_EINVAL for len 0 or above
 * STORE_NAME_MAX; UV_ENOMEM if growing fails (the store is unchanged then). */
int store_get_or_create(struct store *s, const char *name, size_t len, double now,
                        struct store_object **out, bool *created);

/* Removes o from every list and the index and recycles it (the pointer dies here: copy the name
 * first if it goes into a frame's "removed"). o must be out of the tree already (tree_remove). The
 * last object of the dense array takes o's index, so a loop over store_at must not assume indexes
 * are stable across a remove. */
void store_remove(struct store *s, struct store_object *o);

/* Records an update at now: updated = now, updates += 1, o becomes the newest of the LRU list.
 * smooth_apply calls it; call it directly only for updates that bypass smooth_apply. */
void store_touch(struct store *s, struct store_object *o, double now);

/* The per-(object, source) stale check of the protocol, without recording anything: true if seq
 * is newer than the last recorded seq from source_key by serial_newer, or if o has no record of
 * that source (or source_key is 0); false (stale) if equal, older, or exactly 2^31 apart. */
bool store_seq_newer(const struct store_object *o, uint64_t source_key, uint32_t seq);

/* Records seq as source_key's last applied seq on o, the source becoming o's most recent; a
 * record evicted after STORE_SEQ_SOURCES other sources is forgotten. Call it once the update is
 * applied (after store_seq_newer and a successful smooth_apply), so that an update that fails
 * does not use up its seq. source_key must be non-zero (source.h's keys are); 0 records nothing. */
void store_seq_record(struct store_object *o, uint64_t source_key, uint32_t seq);

/* For an update that store_seq_newer called stale: counts it toward a resync when it is more
 * than STORE_SEQ_RESYNC_GAP behind source_key's record and newer than the previous such seq
 * (else it starts a new run), and returns true when it is the STORE_SEQ_RESYNC-th of a run: the
 * caller then applies it and records it (store_seq_record), which ends the run. False for a
 * stale update (a duplicate or one reordered within the gap; one of a run too short yet). */
bool store_seq_resync(struct store_object *o, uint64_t source_key, uint32_t seq);

/* True if seq is exactly source_key's last applied seq on o: a repeat of the newest update. */
bool store_seq_is_last(const struct store_object *o, uint64_t source_key, uint32_t seq);

/* store_seq_newer, then store_seq_record if it is newer: for an update that cannot fail. */
bool store_seq_accept(struct store_object *o, uint64_t source_key, uint32_t seq);

/* ---- Orders used by the tick --------------------------------------------------------- */

/* Puts o on (true) or takes it off (false) the MOVING list; no-op if already so. O(1). */
void store_set_moving(struct store *s, struct store_object *o, bool moving);

/* True if o is on the MOVING list. */
bool store_is_moving(const struct store_object *o);

/* Records that o's shown changed and goes out in the frame of tick `tick`: shown_tick = tick and
 * o becomes the newest of the CHANGED list. Ticks passed must never decrease (the list stays
 * ordered by shown_tick). smooth_ calls it; the caller rarely needs to. store_mark_changed is a
 * change of o's own local pose (local_tick too); store_mark_world_changed one of its world pose
 * only, because an ancestor moved (tree.h), which frames in local space leave out. */
void store_mark_changed(struct store *s, struct store_object *o, uint64_t tick);
void store_mark_world_changed(struct store *s, struct store_object *o, uint64_t tick);

/* Moving objects, in no particular order; NULL ends. Fetch next before stepping o if the step may
 * take o off the list (smooth_step does):
 *   for (o = store_moving_first(s); o; o = next) { next = store_moving_next(s, o); ... } */
struct store_object *store_moving_first(const struct store *s);
struct store_object *store_moving_next(const struct store *s, const struct store_object *o);

/* The CHANGED list from the most recent change back: a delta frame for a group whose previous
 * frame was tick L takes objects while o->shown_tick > L and stops at the first that is not. */
struct store_object *store_changed_newest(const struct store *s);
struct store_object *store_changed_older(const struct store *s, const struct store_object *o);

/* The least recently updated object (NULL if empty), for TTL: while the oldest has
 * now - o->updated > ttl, announce and store_remove it. store_lru_newer walks toward the newest. */
struct store_object *store_oldest(const struct store *s);
struct store_object *store_lru_newer(const struct store *s, const struct store_object *o);

/* ---- All objects ---------------------------------------------------------------------- */

/* Live objects and those on the MOVING list. */
uint32_t store_count(const struct store *s);
uint32_t store_moving_count(const struct store *s);

/* The object at dense index i (0 <= i < store_count), or NULL out of range. For full frames and
 * list: for (i = 0; i < store_count(s); i++) o = store_at(s, i). o->index == i. */
struct store_object *store_at(const struct store *s, uint32_t i);

/* Slots: every object's memory has a stable id, so another module can keep per-object state in
 * plain arrays or bitmaps indexed by slot (sub.h's group membership) without a pointer into the
 * object. Slots are 0..store_slot_count-1 (the peak number of objects); a live object keeps its
 * slot for life, and a recycled object's memory brings its slot along. */
uint32_t store_slot_count(const struct store *s);
/* The live object in slot i, or NULL (a free slot, or i out of range). */
struct store_object *store_at_slot(const struct store *s, uint32_t i);

/* o's interp sample history, allocated (and reset to empty) on first use; NULL if malloc fails.
 * It lives as long as o's memory (it is kept when o is recycled, and reset on reuse). */
struct interp_history *store_history(struct store *s, struct store_object *o);

#endif /* ORIENTD_STORE_H */
