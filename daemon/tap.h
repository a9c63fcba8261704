/* daemon/tap.h: raw taps, as redis-cli MONITOR is for Redis: subscribers that receive every
 * applied update the moment it is applied (the pose it made, its parent and mode, the sender's
 * seq and t, the sample time, the arrival time and the source) instead of tick frames, for
 * watching and for `orientctl record`. Owns the tap table: at most TAP_MAX taps, each with its
 * address, expiry, compiled filter and read permission, and its rate budget; and the buffer an
 * entry is encoded in. Entries leave through the sink the transport gives (tap_set_sink).
 *
 * Costs: with no tap, tap_active is one comparison per update. With taps, an update is matched
 * against each tap's compiled globs (TAP_MAX at most), encoded once and sent once per tap that
 * wants it; nothing is allocated per update (a tap's globs are allocated when it subscribes).
 * A tap over its budget (--tap-rate entries a second, a burst of one second's worth, at least one)
 * loses the entry, counted in stats and told to the tap in the "dropped" field of its next entry.
 */
#ifndef ORIENTD_TAP_H
#define ORIENTD_TAP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "glob.h"
#include "msg.h"
#include "netaddr.h"

/* Taps at once: a tap is a diagnostic and recording tool for an operator, not a fan-out path. */
#define TAP_MAX 8
/* The largest entry: names, 7 exact numbers, times, the source and the key, with room to spare. */
#define TAP_ENTRY_MAX 1024

/* Where entries go: the transport's send (never blocking; what cannot go is dropped and counted
 * by it), or a test's capture. */
struct tap_sink {
    void (*send)(void *ctx, const struct netaddr *to, const char *buf, size_t len);
    void *ctx;
};

struct tap {
    struct netaddr addr;
    double expires;          /* daemon clock, seconds */
    struct glob_set filter;  /* the names it asked for (none: every name) */
    struct glob_set allow;   /* its read permission (none: no restriction) */
    struct glob_prog *progs; /* the storage of both sets, filter's first; NULL for none */
    double tokens, last;     /* the rate budget, entries, as of daemon time last */
    uint64_t dropped;        /* entries lost since the last one sent */
};

struct tap_table {
    struct tap taps[TAP_MAX];
    uint32_t n;
    double rate; /* entries a second per tap; 0: no limit */
    struct tap_sink sink;
    char buf[TAP_ENTRY_MAX];
    uint64_t sent, dropped; /* entries sent, and lost to the rate, over all taps */
};

/* An empty table whose taps get at most rate entries a second (0: unlimited). Nothing to free
 * until a tap subscribes. */
void tap_table_init(struct tap_table *t, double rate);
/* Frees every tap's globs. Accepts a closed table. */
void tap_table_close(struct tap_table *t);
/* The transport's sink (copied). Entries published before it is set are not sent. */
void tap_set_sink(struct tap_table *t, const struct tap_sink *sink);
/* The rate from now on (SIGHUP): each tap's budget is capped at the new burst. */
void tap_set_rate(struct tap_table *t, double rate);

/* True when at least one tap is live: only then does the request path build entries. */
static inline bool tap_active(const struct tap_table *t)
{
    return t->n > 0;
}

/* Taps address a, or renews its tap (its filter and permission replaced): expires = now +
 * timeout_s. globs (n, 0 = every name) and allow (n_allow, 0 = no restriction; the read
 * permission) are validated by the codec. *created says which. 0; UV_ENOSPC when TAP_MAX taps
 * are live and a is not one of them; UV_ENOMEM (nothing changes). */
int tap_subscribe(struct tap_table *t, const struct netaddr *a, const struct msg_glob *globs,
                  size_t n, const struct msg_glob *allow, size_t n_allow, double now,
                  double timeout_s, bool *created);
/* Ends a's tap; false if it had none. */
bool tap_unsubscribe(struct tap_table *t, const struct netaddr *a);
/* Ends every tap whose expiry is at or before now; returns how many. */
uint32_t tap_expire(struct tap_table *t, double now);

/* Sends entry e (e->dropped is filled in per tap) at daemon time now to every tap whose filter
 * and permission admit e->name, within each tap's budget. */
void tap_publish(struct tap_table *t, struct msg_tap_info *e, double now);

#endif /* ORIENTD_TAP_H */
