/* daemon/fed.h: the federation's link to NATS (--nats): publishes the records merge.h makes of
 * local updates, receives the other daemons' and hands them to merge_remote, and keeps the state
 * in step with the JetStream key-value bucket that holds every object's newest record.
 *
 * One bucket per federation, named by --federation: its subjects $KV.<federation>.<key> (the key
 * from fedrec_key_of) are both the live stream and the bucket, so a record is published once,
 * with core NATS (no acknowledgement awaited), and JetStream keeps the newest per key.
 *
 * Threads: the live connection runs on the daemon's loop through nats.c's libuv adapter; nothing
 * on the loop ever waits for NATS. nats.c still delivers messages and connection events on its
 * own threads: they only push into a locked inbox (FED_INBOX entries; a full inbox drops and
 * schedules a resync) and wake the loop, which applies at most FED_BATCH records per wake, so
 * a flood never holds up a tick. A resync (at start, after every reconnect, after a drop) reads
 * the bucket on libuv's thread pool over a second, blocking connection, feeding the same inbox
 * and waiting when it is full; the conflict rule makes the bucket's records and the live ones
 * merge in any order.
 *
 * Publishing while NATS is away: nats.c holds up to --nats-buffer bytes and sends them on
 * reconnect; past that a record is dropped and counted, and once a resync has run the daemon
 * publishes again every object whose newest update it accepted (FED_REPUBLISH per second). */
#ifndef ORIENTD_FED_H
#define ORIENTD_FED_H

#include <nats/nats.h>
#include <stdbool.h>
#include <stdint.h>
#include <uv.h>

#include "state.h"

/* The inbox: records waiting for the loop, and how many the loop takes per wake. */
#define FED_INBOX 65536
#define FED_BATCH 4096
/* A peer counts as present for this long after its last record (s). */
#define FED_PEER_S 10
/* Peers tracked for sequence gaps (more are still applied, their gaps not counted). */
#define FED_PEERS 256
/* Own objects published again per second after drops, and how long a blocking NATS call of the
 * resync may wait (ms) before it is retried, a second later. */
#define FED_REPUBLISH 100000
#define FED_WAIT_MS   5000
/* --nats URLs at most. */
#define FED_SERVERS_MAX 16

/* Called on the loop when the first resync has finished: the state holds the bucket. */
typedef void (*fed_ready_fn)(void *ctx);

struct fed_item; /* an inbox entry (fed.c) */

struct fed_peer {
    uint64_t origin, oseq;
    double seen; /* daemon clock */
};

struct fed {
    struct state *st; /* borrowed */
    uv_loop_t *loop;
    char *urls;                     /* --nats, cut at the commas */
    char *servers[FED_SERVERS_MAX]; /* into urls */
    int n_servers;
    natsOptions *opts;  /* the live connection's */
    natsConnection *nc; /* live: publishes and the subscription, on the loop */
    natsSubscription *sub;
    natsConnection *kvnc; /* resyncs: blocking, used only by the worker */
    jsCtx *js;
    kvStore *kv;
    char prefix[8 + CONFIG_NAME_MAX]; /* "$KV.<federation>." */
    size_t prefix_len;

    uv_async_t wake;
    uv_timer_t timer; /* 1 Hz: peers, retries, republishing */
    uv_mutex_t lock;  /* guards the inbox and the flags below it */
    uv_cond_t room;   /* the worker waits here for room in the inbox */
    struct fed_item *inbox;
    uint32_t head, count;
    bool connected, resync_due, stopping;
    uint64_t receive_dropped;
    kvWatcher *watcher; /* the worker's, so that fed_stop can end its wait */

    uv_work_t work;
    natsStatus work_status; /* the worker's result, read in its after-work callback */
    bool working, work_failed, synced_once;
    uint32_t republish_at; /* next store index to republish; UINT32_MAX none */
    uint64_t publish_dropped_seen;
    fed_ready_fn ready;
    void *ready_ctx;

    struct fed_peer peers[FED_PEERS];
    char pub[FEDREC_MAX];
    bool locks_ready, handles_ready; /* lock and room; wake and timer */
};

/* Connects to cfg.nats (st's configuration) on loop (the thread that will run it), subscribes to
 * the federation and makes st->merge publish through it. Nothing is read from the bucket yet:
 * fed_start does. 0, or -1 after logging why (call fed_close). */
int fed_init(struct fed *f, uv_loop_t *loop, struct state *st);

/* Starts the first resync; ready(ctx) runs on the loop once it is done. */
void fed_start(struct fed *f, fed_ready_fn ready, void *ctx);

/* Ends the link: no record is applied after this, a running resync is told to stop, and the
 * handles close in the loop's next iteration. Safe to call more than once and before fed_init
 * succeeded. */
void fed_stop(struct fed *f);

/* Frees what is left once the loop has run after fed_stop. */
void fed_close(struct fed *f);

#endif /* ORIENTD_FED_H */
