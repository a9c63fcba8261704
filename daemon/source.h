/* daemon/source.h: what the daemon remembers per source address (IPv4 or IPv6 address + port).
 * Owns the source table: an index keyed by the exact address (htab.h over netaddr.h's canonical
 * bytes), bounded by max_sources with the least recently seen source forgotten first (O(1), an
 * LRU list), and per source a token bucket for --rate-limit, the time of the last rate_limited
 * error, the sender-clock offset estimate for interp (clock.h), and the 64-bit key that
 * store_seq_accept uses.
 *
 * Time is the daemon clock in seconds, passed in. Single-threaded, no I/O. Entries are
 * allocated until max_sources is reached and then recycled: no allocation on the per-datagram
 * path once the table has reached its peak. Errors follow state.h: 0 or a negative libuv code.
 *
 * The seq key is that same keyed hash of the address, so it is stable for an address even if
 * its entry is evicted and re-created (its seq records in objects stay meaningful); two
 * addresses share a key with probability 2^-64. */
#ifndef ORIENTD_SOURCE_H
#define ORIENTD_SOURCE_H

#include <stdbool.h>
#include <stdint.h>

#include "clock.h"
#include "cookie.h"
#include "htab.h"
#include "netaddr.h"
#include "queue.h"

/* The work a source may ask of the daemon beyond a datagram's fixed cost, in glob steps (one
 * name byte through one compiled glob, about 2.6 ns): a list examines up to 1024 names through
 * up to 16 globs, a million steps at worst. 4e6 a second, a burst of one second's worth, is a
 * few worst lists a second (about 1% of a core) per source, and thousands of ordinary pages. */
#define SOURCE_WORK_STEPS_PER_S 4000000.0

/* Smallest hash index; it grows past a load of 3/4 (htab.h). */
#define SOURCE_INDEX_MIN 64

/* One source. The caller may READ key; the rest is private. Valid until the next
 * source_lookup_or_add (which may recycle the least recent entry) or source_table_close. */
struct source {
    struct netaddr_key addr;
    uint64_t key;              /* non-zero: for store_seq_accept (the index's hash of addr) */
    struct htab_node node;     /* in the index */
    struct queue lru;          /* least recently seen first */
    double tokens;             /* token bucket, at most the table's burst */
    double work;               /* glob steps it may still spend (SOURCE_WORK_STEPS_PER_S) */
    double work_refilled;      /* daemon time the work was last refilled */
    double refilled;           /* daemon time the bucket was last refilled */
    double rate_error_sent;    /* daemon time of the last rate_limited error; -inf never */
    struct clock_offset clock; /* its sender clock's offset, for interp (clock.h) */
    struct cookie_memo cookie; /* the cookie it last proved itself with (cookie.h) */
};

/* The table. Embed it anywhere; it must not move after init (its list is circular through it).
 * Fields are private. */
struct source_table {
    struct htab index;
    struct queue lru; /* every source, least recently seen first */
    uint32_t max_sources;
    double rate;  /* tokens per second; <= 0: no limit */
    double burst; /* bucket size: one second's worth (rate), at least 1 */
};

/* Initializes an empty table for at most max_sources (>= 1) sources, each limited to rate
 * updates per second with a burst of one second's worth (rate <= 0: unlimited). 0; UV_EINVAL
 * for max_sources 0 or a non-finite rate; UV_ENOMEM or UV_EIO if malloc or libsodium fails
 * (nothing to close then). */
int source_table_init(struct source_table *t, uint32_t max_sources, double rate);

/* Changes the table's rate (SIGHUP): every bucket refills at the new rate from now on, up to the
 * new burst. A non-finite rate changes nothing. */
void source_table_set_rate(struct source_table *t, double rate);

/* Frees every source. Accepts NULL and a table already closed. */
void source_table_close(struct source_table *t);

/* The source at address a, created if new (full bucket, no clock estimate), and marked as the
 * most recently seen. When the table is full the least recently seen source is forgotten and
 * its entry reused. NULL if malloc fails. O(1) amortized. */
struct source *source_lookup_or_add(struct source_table *t, const struct netaddr *a, double now);

/* Number of sources remembered. */
uint32_t source_count(const struct source_table *t);

/* Takes one token at now (refilled at the table's rate since the last call, up to the burst).
 * True if the datagram may be processed; false if the source is over its rate (drop, count). */
bool source_take_token(const struct source_table *t, struct source *src, double now);

/* Takes `steps` of work at now (refilled at SOURCE_WORK_STEPS_PER_S since the last call, up to
 * one second's worth): true if the source may have it; false if it is over its budget (the
 * request is refused before any of the work). A budget that is short of a whole second's worth
 * refuses steps above what is left; a request larger than the burst is always refused. */
bool source_take_work(struct source *src, double steps, double now);

/* True at most once per second per source: the caller then sends one rate_limited error and
 * this records now. False otherwise (send nothing). */
bool source_may_send_rate_error(struct source *src, double now);

#endif /* ORIENTD_SOURCE_H */
