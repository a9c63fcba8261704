/* daemon/ticker.c: the tick's timerfd, schedule and frame buffers (see ticker.h). */
#include "ticker.h"

#include <errno.h>
#include <string.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include "mmsg.h"

/* A datagram for the batch, or a message for the connection transport. */
static void sink_send(void *ctx, const struct netaddr *to, const char *buf, size_t len)
{
    struct ticker *t = ctx;
    if (!netaddr_is_conn(to)) {
        mmsg_batch_add(t->batch, &to->u.sa, to->len, buf, len);
    } else if (t->conns.send != NULL) {
        t->conns.send(t->conns.ctx, to, buf, len);
    }
}

static void sink_flush(void *ctx)
{
    struct ticker *t = ctx;
    mmsg_batch_flush(t->batch);
}

static bool sink_lagging(void *ctx, const struct netaddr *to)
{
    const struct ticker *t = ctx;
    return netaddr_is_conn(to) && t->conns.lagging != NULL && t->conns.lagging(t->conns.ctx, to);
}

void ticker_set_conns(struct ticker *t, const struct frame_sink *conns)
{
    t->conns = *conns;
}

/* Arms the timerfd for the absolute deadline t->deadline_ns (fires at once if it has passed). */
static int arm(struct ticker *t)
{
    struct itimerspec its = {
        .it_interval = {0, 0},
        .it_value = {(time_t)(t->deadline_ns / 1000000000u), (long)(t->deadline_ns % 1000000000u)},
    };
    return timerfd_settime(t->fd, TFD_TIMER_ABSTIME, &its, NULL) == 0
               ? 0
               : uv_translate_sys_error(errno);
}

static void fail(struct ticker *t, int rc)
{
    log_write(&t->st->log, LOG_ERROR, "tick timer: %s", uv_strerror(rc));
    t->on_fail(t->fail_ctx);
}

static void on_timer(uv_poll_t *p, int status, int events)
{
    (void)events;
    struct ticker *t = p->data;
    if (status < 0) { /* the descriptor broke: polling again would spin */
        fail(t, status);
        return;
    }
    /* Empty the timerfd (it stays readable until read); nothing to read is a spurious wakeup. */
    uint64_t expirations;
    if (read(t->fd, &expirations, sizeof expirations) != sizeof expirations) {
        return;
    }
    ticker_tick(t);
}

int ticker_init(struct ticker *t, uv_loop_t *loop, struct state *st, int send_fd,
                void (*on_fail)(void *ctx), void *ctx)
{
    memset(t, 0, sizeof *t);
    t->fd = -1;
    t->st = st;
    t->on_fail = on_fail;
    t->fail_ctx = ctx;
    t->period_ns = 1000000000u / st->cfg.tick_hz;
    t->batch = mmsg_batch_new(send_fd, &st->stats);
    if (t->batch == NULL || tick_arena_init(&t->arena, st->cfg.payload_size) != 0) {
        log_write(&st->log, LOG_ERROR, "frame buffers: out of memory");
        return UV_ENOMEM;
    }
    t->sink = (struct frame_sink){sink_send, sink_flush, t, sink_lagging};
    t->fd = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
    int rc = t->fd < 0 ? uv_translate_sys_error(errno) : uv_poll_init(loop, &t->poll, t->fd);
    if (rc != 0) {
        log_write(&st->log, LOG_ERROR, "tick timer: %s", uv_strerror(rc));
        return rc;
    }
    t->poll.data = t;
    t->poll_ready = true;
    return 0;
}

int ticker_start(struct ticker *t)
{
    uint64_t now = uv_hrtime();
    t->last_ns = now;
    t->deadline_ns = now + t->period_ns;
    int rc = arm(t);
    return rc != 0 ? rc : uv_poll_start(&t->poll, UV_READABLE, on_timer);
}

void ticker_tick(struct ticker *t)
{
    struct state *st = t->st;
    uint64_t t0 = uv_hrtime();
    /* Late: more than half a period behind its deadline. Keeping the schedule would make the
     * next tick follow this one closely (a catch-up); the schedule restarts from now instead. */
    bool late = t0 > t->deadline_ns + t->period_ns / 2;
    double dt = (double)(t0 - t->last_ns) / 1e9;
    t->last_ns = t0;

    tick_run(st, &t->arena, &t->sink, state_clock(st, t0), dt);

    uint64_t t1 = uv_hrtime();
    stats_record_tick(&st->stats, t1, (t1 - t0) / 1000);
    if (late || t1 - t0 > t->period_ns) {
        /* Never catch up with a burst: the schedule restarts from this tick's start, so the next
         * tick comes one period after it (at once if this one ran longer: the rate then follows
         * the work, one tick at a time, rather than idling a whole period after each). */
        st->stats.overruns++;
        t->deadline_ns = t0 + t->period_ns;
    } else {
        t->deadline_ns += t->period_ns;
    }
    int rc = arm(t);
    if (rc != 0) {
        fail(t, rc); /* cannot happen with a valid descriptor and time */
    }
    if (t->after != NULL) {
        t->after(t->after_ctx, t1);
    }
}

void ticker_after(struct ticker *t, void (*after)(void *ctx, uint64_t now_ns), void *ctx)
{
    t->after = after;
    t->after_ctx = ctx;
}

void ticker_stop(struct ticker *t)
{
    uv_handle_t *h = (uv_handle_t *)&t->poll;
    if (t->poll_ready && !uv_is_closing(h)) {
        uv_close(h, NULL);
    }
}

void ticker_close(struct ticker *t)
{
    if (t->fd >= 0) {
        close(t->fd); /* after its poll handle closed (the loop ran since ticker_stop) */
        t->fd = -1;
    }
    tick_arena_close(&t->arena);
    mmsg_batch_free(t->batch);
    t->batch = NULL;
}
