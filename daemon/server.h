/* daemon/server.h: the one struct that owns a running orientd, and its lifecycle.
 *
 * struct server owns the libuv loop (its own, uv_loop_init, never the default loop), the UDP
 * socket, the tick timer (a timerfd watched by a uv_poll), the SIGINT/SIGTERM handles, the
 * configuration, the logger, the counters, the object store, the source table, the cookie key, the
 * subscribers, the removed names and every buffer of the hot paths. Callbacks reach it through
 * handle->data; there is no global state. Handlers (handle.h) and the tick (tick.h) take it as
 * their first argument.
 *
 * Lifecycle: server_init (binds; nothing printed), server_run (prints the listening line, runs
 * until a signal or server_stop), server_close (frees everything; also after a failed init). */
#ifndef ORIENTD_SERVER_H
#define ORIENTD_SERVER_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <uv.h>

#include "config.h"
#include "cookie.h"
#include "log.h"
#include "msg.h"
#include "removed.h"
#include "smooth.h"
#include "source.h"
#include "stats.h"
#include "store.h"
#include "sub.h"

struct out_batch;

/* Parts of a frame the arena holds at first; it doubles when a frame needs more (up to
 * MSG_PARTS_MAX), so after warm-up a tick never allocates. */
#define SERVER_PARTS_INITIAL 16

/* Datagrams one receive call may take (libuv's recvmmsg width is at most 20), each in a chunk of
 * 64 KiB so that any UDP datagram arrives whole and too_large is exact. */
#define SERVER_RECV_CHUNKS 20
#define SERVER_RECV_CHUNK  65536

struct server {
    uv_loop_t loop;
    uv_udp_t udp;
    uv_poll_t timer; /* readable when tick_fd (a timerfd) expires */
    int tick_fd;     /* CLOCK_MONOTONIC timerfd armed at each absolute deadline: ns precision */
    uv_signal_t sigint, sigterm;
    unsigned open_handles; /* initialized and not yet closed: the close callbacks count down */
    bool loop_ready, stopping;

    struct config cfg;
    struct log log;
    struct stats stats;
    struct smooth_config smooth;
    struct store store;
    struct source_table sources;
    struct cookie_key cookie;
    struct sub_table subs;
    struct removed_log removed;
    bool store_ready, sources_ready, cookie_ready, subs_ready;

    /* Clock and tick: the daemon clock is seconds since start_ns (uv_hrtime). */
    uint64_t start_ns;
    uint64_t period_ns;   /* 1e9 / tick_hz */
    uint64_t deadline_ns; /* when the next tick is due */
    uint64_t last_tick_ns;
    uint64_t tick; /* ticks run; changes between ticks go out in tick + 1 */

    /* The bound address, for the listening line and logs: "127.0.0.1" or "[::1]". */
    char host[64];
    uint16_t port;
    int fd;
    uint32_t rcvbuf, sndbuf; /* what the kernel gave (bytes) */

    /* Buffers: receive chunks, one reply, the frame arena and its part lengths, the batch. */
    char *rbuf;
    char *reply;
    size_t reply_cap;
    char *arena;
    size_t *part_len;
    size_t parts_cap;
    bool frame_cap_warned;
    struct out_batch *batch;
};

/* Sets up s from cfg (copied): the stores, the loop, the socket bound to cfg->bind:cfg->port
 * with SO_RCVBUF raised (the size obtained is logged), the timer and signal handles. Logs to
 * log_out (borrowed; stderr in the daemon). 0, or -1 after logging why (call server_close). */
int server_init(struct server *s, const struct config *cfg, FILE *log_out);

/* Prints `orientd listening on udp://HOST:PORT` to stdout (flushed), starts receiving and
 * ticking, and runs the loop until SIGINT, SIGTERM or server_stop. 0 on a clean stop, -1 if the
 * loop could not start (logged). */
int server_run(struct server *s);

/* Stops: ends the tick, closes every handle; the loop returns once their callbacks ran (within
 * the current loop iteration, i.e. within one tick). Safe to call more than once. */
void server_stop(struct server *s);

/* Frees everything s owns; closes what is still open. Accepts a server whose init failed. */
void server_close(struct server *s);

/* The daemon clock: seconds since the server started (monotonic). */
double server_now(const struct server *s);

/* The daemon clock at an hrtime stamp (ns). */
double server_clock_at(const struct server *s, uint64_t hrtime_ns);

#endif /* ORIENTD_SERVER_H */
