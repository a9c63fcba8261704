/* daemon/state.h: everything a request or a tick reads or changes, in one struct: the
 * configuration, the log, the counters, the smoothing parameters, the object store, the source
 * table, the cookie key, the subscribers and their groups, the names removed recently, and the
 * tick counter. There is no global state: the request path (handle.h) and the tick (tick.h) take
 * a struct state as their first argument, and the server (server.h) owns the one the daemon
 * runs. No I/O happens here, and time is always passed in, so a unit test can drive a state
 * through any sequence of requests and ticks.
 *
 * The daemon's error convention, for every module below the server:
 * - A function that can fail returns 0 or a negative libuv error code (uv.h: UV_ENOMEM, ...), so
 *   that the daemon's own errors and libuv's read the same and uv_strerror names both.
 * - The codes mean: UV_ENOMEM out of memory; UV_ENOSPC a configured limit is reached (objects,
 *   subscribers); UV_EINVAL an argument out of its documented range; UV_EALREADY an update that
 *   is out of date (an interp sample at a time already held or older than the window);
 *   UV_EAFNOSUPPORT an address family that is not served; UV_EIO libsodium cannot initialize.
 * - Wire error codes (enum msg_err) appear only where a reply is built: the parser's result and
 *   handle.c, which maps the codes above to the protocol's (UV_ENOSPC from the store is
 *   too_many_objects, UV_EALREADY is stale, UV_ENOMEM is internal, ...).
 * - A function whose result says only whether something happened returns bool; a result is
 *   never ignored (a failed announcement of a removal forces full frames, removed.h). */
#ifndef ORIENTD_STATE_H
#define ORIENTD_STATE_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "config.h"
#include "cookie.h"
#include "keyring.h"
#include "log.h"
#include "merge.h"
#include "removed.h"
#include "smooth.h"
#include "source.h"
#include "stats.h"
#include "store.h"
#include "sub.h"
#include "tap.h"
#include "tree.h"

struct state {
    struct config cfg; /* copied at init; read-only after */
    struct log log;
    struct stats stats;
    struct smooth_config smooth;        /* from cfg */
    struct smooth_delays interp_delays; /* the last tick's interp objects by delay (stats) */
    struct store store;
    struct tree_work tree_work; /* tree_compose's scratch */
    struct msg_update *items;   /* room for a batch's items: as many as cfg.max_request holds */
    size_t items_cap;
    struct msg_parse_arena *parse_arena; /* the parser's fast path, sized for --max-request */
    struct source_table sources;
    struct cookie_key cookie;
    struct keyring keys; /* --keys and --anonymous; without them everyone may do everything */
    struct sub_table subs;
    struct tap_table taps; /* raw taps: every applied update, as it is applied */
    struct removed_log removed;
    struct merge merge; /* the federation's stamps and conflict rule (off without --nats) */
    uint64_t start_ns;  /* the daemon clock's zero, on uv_hrtime's clock (ns) */
    uint64_t tick;      /* ticks run; changes between ticks go out in the frames of tick + 1 */
    uint32_t rcvbuf;    /* the socket's receive buffer (bytes) as the transport got it; 0 unknown */
    bool store_ready, sources_ready, cookie_ready, keys_ready, subs_ready;
};

/* Sets up st from cfg (copied), logging to log_out (borrowed; stderr in the daemon) and with the
 * daemon clock starting at start_ns. 0, or a negative error after logging why; st must be
 * closed either way. Must not move after init (its tables hold lists circular through it). */
int state_init(struct state *st, const struct config *cfg, FILE *log_out, uint64_t start_ns);

/* Frees everything st owns. Accepts a state whose init failed, and one already closed. */
void state_close(struct state *st);

/* The daemon clock (seconds since start_ns) at an hrtime stamp in ns. */
double state_clock(const struct state *st, uint64_t hrtime_ns);

/* Rereads the key file (SIGHUP): keyring_reload. Without --keys, logs that there is nothing to
 * reload. 0 or a negative error (the old keys stay). */
int state_reload(struct state *st);

/* SIGHUP with --config: applies fresh (the file read again, the flags over it) to st. What can
 * change at run time takes effect at once: the smoothing settings and the default mode (for the
 * next updates), --object-ttl, --sub-timeout (at the next renewal), --keyframe-ms, --rate-limit,
 * --tap-rate, --log-level, --anonymous and --keys (read again, or from its new path, while --keys
 * is on). Anything else that differs is logged as needing a restart and kept as it was. Every
 * change is logged with its old and new value; st->cfg then holds what is in force. Returns how
 * many settings changed. */
unsigned state_apply_config(struct state *st, const struct config *fresh);

/* store_get_or_create, and a new object is queued for the subscriber groups' classification
 * (sub_object_added). Same returns. */
int state_get_or_create(struct state *st, const char *name, size_t len, double now,
                        struct store_object **out, bool *created);

/* Removes object o (deleted, or expired) and announces its name in the frames of `tick` to the
 * groups that may have it; its children become roots that keep their world poses (tree_remove),
 * in the same frame. o's pointer dies here. */
void state_remove_object(struct state *st, struct store_object *o, uint64_t tick);

/* A peer whose connection closed (a WebSocket): its subscription and its tap end, held as they
 * were by the connection. Nothing happens for a peer that had neither. */
void state_forget_peer(struct state *st, const struct netaddr *peer);

/* Removes an object created for an update that then failed: nobody has seen it, so nothing is
 * announced. o's pointer dies here. */
void state_discard_object(struct state *st, struct store_object *o);

#endif /* ORIENTD_STATE_H */
