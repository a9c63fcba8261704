/* daemon/ticker.h: the fixed-rate clock that runs tick_run. Owns, from creation to free, the
 * tick's timerfd and its uv_poll handle, the schedule (absolute deadlines on uv_hrtime's clock,
 * overruns), the frame arena and the sendmmsg batch the frames leave through (frames for a
 * WebSocket connection go to the transport that ticker_set_conns names).
 *
 * The timer is a timerfd armed at each tick's absolute CLOCK_MONOTONIC deadline, because libuv's
 * timers count whole milliseconds: a repeating 16 ms timer ticks at 62.5 Hz instead of 60, and a
 * 1000 Hz one could not keep its rate. Each tick advances moving objects by the real elapsed
 * time. A tick that starts more than half a period late, or runs longer than a period, counts as
 * an overrun; the schedule then restarts from that tick's start (never a burst of catch-up
 * ticks).
 *
 * Lifecycle: ticker_init (nothing runs yet), ticker_start, ticker_stop (closes the handle; its
 * close callback runs on the next loop iteration), ticker_close (frees the rest, after the loop
 * has run the close callback). */
#ifndef ORIENTD_TICKER_H
#define ORIENTD_TICKER_H

#include <stdbool.h>
#include <stdint.h>
#include <uv.h>

#include "state.h"
#include "tick.h"

struct mmsg_batch;

struct ticker {
    uv_poll_t poll; /* readable when fd (the timerfd) expires */
    int fd;
    bool poll_ready;
    struct state *st;     /* borrowed: the server's */
    uint64_t period_ns;   /* 1e9 / tick_hz */
    uint64_t deadline_ns; /* when the next tick is due */
    uint64_t last_ns;     /* when the previous tick started */
    struct tick_arena arena;
    struct mmsg_batch *batch;
    struct frame_sink sink;     /* the batch, as tick_run sees it */
    struct frame_sink conns;    /* where frames to connection addresses go (flush unused) */
    void (*on_fail)(void *ctx); /* called when the timer breaks: the daemon must stop */
    void *fail_ctx;
    void (*after)(void *ctx, uint64_t now_ns); /* after each tick (ticker_after); may be NULL */
    void *after_ctx;
};

/* Sets up t for st's tick rate on loop, sending frames on the UDP descriptor send_fd. on_fail
 * (with ctx) is called if the timer ever fails, so the owner can stop rather than serve a frozen
 * state. 0, or a negative error (logged); call ticker_close either way. */
int ticker_init(struct ticker *t, uv_loop_t *loop, struct state *st, int send_fd,
                void (*on_fail)(void *ctx), void *ctx);

/* Calls after(ctx, now_ns) at the end of every tick, now_ns its uv_hrtime: the server pings the
 * systemd watchdog from there, so that a loop that stops ticking stops pinging. */
void ticker_after(struct ticker *t, void (*after)(void *ctx, uint64_t now_ns), void *ctx);

/* Frames to connection addresses (netaddr_is_conn) go to conns (copied: its send and lagging;
 * no flush), datagrams to the batch. Without this call they are dropped. */
void ticker_set_conns(struct ticker *t, const struct frame_sink *conns);

/* Arms the first tick one period from now. 0 or a negative libuv error. */
int ticker_start(struct ticker *t);

/* Runs one tick now, as the timer does (tests and benchmarks call it directly). */
void ticker_tick(struct ticker *t);

/* Stops ticking and closes the poll handle. Safe to call more than once. */
void ticker_stop(struct ticker *t);

/* Frees the arena, the batch and the timerfd. Call after ticker_stop once the loop has run. */
void ticker_close(struct ticker *t);

#endif /* ORIENTD_TICKER_H */
