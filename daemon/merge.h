/* daemon/merge.h: the federation's conflict rule, between the store and the records other
 * daemons send (fedrec.h). No I/O: the NATS link (fed.h) hands records in and takes the ones to
 * publish through a callback, so a unit test drives two states against each other directly.
 *
 * Every object carries a stamp (store_object.stamp_us, .stamp_origin): the federation time of
 * the update that made its target and the id of the daemon that accepted it. A record applies
 * only if its stamp is newer (fedrec_newer: later time, then higher origin id); so whatever
 * order records arrive in, every daemon ends with the target of the newest one, and a snapshot
 * and the live stream can be merged in any order.
 *
 * A local update is stamped with the federation time of its arrival, or one microsecond past
 * the object's stamp if that is not later (a hybrid logical clock), so it always applies where
 * it was accepted and is newer than everything its daemon had seen of the object.
 *
 * Deletes are tombstones: a removed name keeps its stamp for MERGE_TOMB_S seconds (at most
 * MERGE_TOMBS names, oldest forgotten first), so that an older record arriving after the delete
 * does not bring the object back.
 *
 * Federation time is microseconds since the Unix epoch: the daemon clock plus base_us, the
 * epoch time of daemon clock 0 (CLOCK_REALTIME read once at start), so that daemons on
 * machines with synchronized clocks share it. */
#ifndef ORIENTD_MERGE_H
#define ORIENTD_MERGE_H

#include <stdbool.h>
#include <stdint.h>

#include "fedrec.h"
#include "htab.h"

struct state;
struct store_object;

/* How long, and how many, removed names keep their stamps. */
#define MERGE_TOMB_S 60
#define MERGE_TOMBS  65536

/* Takes each record the state makes for the federation (borrowed for the call). */
typedef void (*merge_publish_fn)(void *ctx, const struct fedrec *r);

struct merge_tomb {
    struct htab_node node;
    uint64_t stamp_us, origin;
    double at;     /* daemon clock of the removal, for MERGE_TOMB_S */
    bool reassert; /* due again (merge_flush) */
    uint8_t name_len;
    char name[MSG_NAME_MAX + 1];
};

struct merge {
    bool on; /* federated: local updates are stamped and published */
    uint64_t origin;
    int64_t base_us;
    uint64_t oseq; /* records published so far */
    merge_publish_fn publish;
    void *publish_ctx;
    struct merge_tomb *tombs; /* a ring of MERGE_TOMBS, oldest at head */
    uint32_t tomb_head, tomb_count;
    struct htab tomb_index;
    struct store_object **orphans; /* merge_remove's scratch: the children of what goes */
    uint32_t orphans_cap;
    /* Records to publish again at merge_flush: object slots and tombstone ring positions, each
     * listed once (its reassert flag). */
    uint32_t *due_objects, *due_tombs;
    uint32_t n_due_objects, n_due_tombs, due_objects_cap, due_tombs_cap;
};

/* Off: nothing is stamped or published, and merge_close has nothing to free. */
void merge_init_off(struct merge *m);

/* On, as daemon `origin` (1..2^48-1) whose clock 0 is base_us, publishing through fn. 0,
 * UV_EINVAL for an origin out of range, UV_ENOMEM or UV_EIO (htab_init). */
int merge_init(struct merge *m, uint64_t origin, int64_t base_us, merge_publish_fn fn, void *ctx);

void merge_close(struct merge *m);

/* Federation time (us) of daemon clock t (s), and back. */
uint64_t merge_time_us(const struct merge *m, double t);
double merge_clock(const struct merge *m, uint64_t us);

/* A local set or rotate applied to o: stamps o and publishes its new target (its local pose,
 * parent, mode and own smoothing), with sample_t its sample's time and now the arrival (daemon
 * clock). Nothing when off. */
void merge_local_update(struct state *st, struct store_object *o, double sample_t, bool teleport,
                        double now);

/* Why an object goes (merge_remove). */
enum merge_removal { MERGE_DELETED, MERGE_EXPIRED, MERGE_REMOTE };

/* Removes o as state_remove_object does (announced in the frames of tick), and tells the
 * federation: a local delete publishes a tombstone and keeps it; an expiry (--object-ttl) is
 * published only by the daemon whose update o last had, since every daemon expires it at about
 * the same time; a remote delete publishes nothing of o. In every case o's children, which
 * become roots that keep their world poses, are published with those poses, so that every
 * daemon ends with the same bits whatever order it learnt things in. o's pointer dies here.
 * When off, this is state_remove_object. */
void merge_remove(struct state *st, struct store_object *o, enum merge_removal why, uint64_t tick,
                  double now);

/* Publishes o's target again under its own stamp, if this daemon made it (after publishes were
 * dropped, fed.h; after an older record came in): whether it did. Counted as republished. */
bool merge_republish(struct state *st, const struct store_object *o);

/* What merge_remote did: applied; not, because what the state has is newer (if that is this
 * daemon's, it is due again at merge_flush: the bucket may hold the older record now) or is the
 * same record; refused by the state (a cycle, --max-objects). */
enum merge_result { MERGE_APPLIED, MERGE_OLDER, MERGE_SAME, MERGE_REFUSED };

/* Applies record r from another daemon at now (daemon clock) if it is newer than what the state
 * has of its object (its stamp, or its tombstone): a set as the state's own set would (creating
 * the object, and its parent at the identity if the parent is not there yet), a tombstone as a
 * delete. Never publishes. Counted in st->stats.fed (applied, older, refused). */
enum merge_result merge_remote(struct state *st, const struct fedrec *r, double now);

/* Publishes again, once each, the records of this daemon that older ones arrived after since
 * the last call: the bucket keeps the last record to arrive, so the newest goes last. Called
 * after each batch of remote records, so that a backlog of older records costs one record per
 * object, not one each. */
void merge_flush(struct state *st);

#endif /* ORIENTD_MERGE_H */
