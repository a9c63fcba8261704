/* daemon/server.c: the server's lifecycle: loop, socket, signals, buffers (see server.h).
 *
 * Receiving uses libuv's recvmmsg mode (UV_UDP_RECVMMSG): one buffer of SERVER_RECV_CHUNKS
 * chunks of 64 KiB, owned by the server and handed to libuv again on every read, so the receive
 * path never allocates. */
#define _GNU_SOURCE /* SO_RCVBUFFORCE, SO_SNDBUFFORCE */
#include "server.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include "handle.h"
#include "out.h"
#include "tick.h"

double server_clock_at(const struct server *s, uint64_t hrtime_ns)
{
    return (double)(hrtime_ns - s->start_ns) / 1e9;
}

double server_now(const struct server *s)
{
    return server_clock_at(s, uv_hrtime());
}

/* ---- Callbacks ------------------------------------------------------------------------ */

static void on_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf)
{
    (void)suggested;
    struct server *s = h->data;
    *buf = uv_buf_init(s->rbuf, SERVER_RECV_CHUNKS * SERVER_RECV_CHUNK);
}

static void on_recv(uv_udp_t *udp, ssize_t nread, const uv_buf_t *buf, const struct sockaddr *addr,
                    unsigned flags)
{
    (void)buf;
    struct server *s = udp->data;
    if (nread < 0) {
        /* A receive error on an unconnected UDP socket concerns one datagram (e.g. an ICMP
         * report); the socket stays usable. */
        log_write(&s->log, LOG_DEBUG, "receive: %s", uv_strerror((int)nread));
        return;
    }
    if (addr == NULL || s->stopping) {
        return; /* nothing more to read, or the end of an mmsg batch (our buffer: no free) */
    }
    if (flags & UV_UDP_PARTIAL) {
        /* Cannot happen with 64 KiB chunks; if it did, the datagram is larger than any limit. */
        nread = (ssize_t)s->cfg.max_request + 1;
    }
    handle_datagram(s, addr, buf->base, (size_t)nread);
}

static void on_close(uv_handle_t *h)
{
    struct server *s = h->data;
    s->open_handles--;
}

static void on_signal(uv_signal_t *sig, int signum)
{
    struct server *s = sig->data;
    log_write(&s->log, LOG_INFO, "%s: stopping", signum == SIGINT ? "SIGINT" : "SIGTERM");
    server_stop(s);
}

/* ---- Setup ---------------------------------------------------------------------------- */

static int bind_socket(struct server *s)
{
    union {
        struct sockaddr sa;
        struct sockaddr_in in4;
        struct sockaddr_in6 in6;
        struct sockaddr_storage ss;
    } a;
    memset(&a, 0, sizeof a);
    int rc = strchr(s->cfg.bind, ':') ? uv_ip6_addr(s->cfg.bind, s->cfg.port, &a.in6)
                                      : uv_ip4_addr(s->cfg.bind, s->cfg.port, &a.in4);
    if (rc != 0) {
        log_write(&s->log, LOG_ERROR, "--bind %s: %s", s->cfg.bind, uv_strerror(rc));
        return -1;
    }
    rc = uv_udp_init_ex(&s->loop, &s->udp, (unsigned)a.sa.sa_family | UV_UDP_RECVMMSG);
    if (rc != 0) {
        log_write(&s->log, LOG_ERROR, "udp socket: %s", uv_strerror(rc));
        return -1;
    }
    s->udp.data = s;
    s->open_handles++;
    /* No IPV6ONLY: "::" serves IPv4 too (as mapped ::ffff:a.b.c.d addresses), the usual
     * meaning of "all addresses" (net.ipv6.bindv6only permitting). */
    rc = uv_udp_bind(&s->udp, &a.sa, 0);
    if (rc != 0) {
        log_write(&s->log, LOG_ERROR, "bind udp://%s:%u: %s", s->cfg.bind, (unsigned)s->cfg.port,
                  uv_strerror(rc));
        return -1;
    }
    int namelen = sizeof a;
    rc = uv_udp_getsockname(&s->udp, &a.sa, &namelen);
    if (rc != 0) {
        log_write(&s->log, LOG_ERROR, "getsockname: %s", uv_strerror(rc));
        return -1;
    }
    char ip[INET6_ADDRSTRLEN] = "";
    if (a.sa.sa_family == AF_INET6) {
        uv_ip6_name(&a.in6, ip, sizeof ip);
        snprintf(s->host, sizeof s->host, "[%s]", ip);
        s->port = ntohs(a.in6.sin6_port);
    } else {
        uv_ip4_name(&a.in4, ip, sizeof ip);
        snprintf(s->host, sizeof s->host, "%s", ip);
        s->port = ntohs(a.in4.sin_port);
    }
    uv_os_fd_t fd;
    rc = uv_fileno((uv_handle_t *)&s->udp, &fd);
    if (rc != 0) {
        log_write(&s->log, LOG_ERROR, "socket descriptor: %s", uv_strerror(rc));
        return -1;
    }
    s->fd = fd;
    return 0;
}

/* Asks for cfg.rcvbuf bytes of receive buffer (and as much send buffer, for frame bursts). The
 * kernel caps the request at net.core.rmem_max unless we may force it (CAP_NET_ADMIN); Linux
 * reports twice what it books. What we got is logged, because a small buffer drops bursts
 * before the daemon sees them. */
static void size_buffers(struct server *s)
{
    if (s->cfg.rcvbuf > 0) {
        int want = (int)s->cfg.rcvbuf;
        int got = 0;
        if (uv_recv_buffer_size((uv_handle_t *)&s->udp, &want) == 0 &&
            uv_recv_buffer_size((uv_handle_t *)&s->udp, &got) == 0 && got < (int)s->cfg.rcvbuf) {
            int force = (int)s->cfg.rcvbuf;
            if (setsockopt(s->fd, SOL_SOCKET, SO_RCVBUFFORCE, &force, sizeof force) == 0) {
                got = 0;
                uv_recv_buffer_size((uv_handle_t *)&s->udp, &got);
            }
        }
        want = (int)s->cfg.rcvbuf;
        int sgot = 0;
        if (uv_send_buffer_size((uv_handle_t *)&s->udp, &want) == 0 &&
            uv_send_buffer_size((uv_handle_t *)&s->udp, &sgot) == 0 && sgot < (int)s->cfg.rcvbuf) {
            int force = (int)s->cfg.rcvbuf;
            if (setsockopt(s->fd, SOL_SOCKET, SO_SNDBUFFORCE, &force, sizeof force) == 0) {
                sgot = 0;
                uv_send_buffer_size((uv_handle_t *)&s->udp, &sgot);
            }
        }
    }
    int r = 0, w = 0;
    uv_recv_buffer_size((uv_handle_t *)&s->udp, &r);
    uv_send_buffer_size((uv_handle_t *)&s->udp, &w);
    s->rcvbuf = r > 0 ? (uint32_t)r : 0;
    s->sndbuf = w > 0 ? (uint32_t)w : 0;
    enum log_level lv = s->cfg.rcvbuf > 0 && s->rcvbuf < s->cfg.rcvbuf ? LOG_WARN : LOG_INFO;
    log_write(&s->log, lv, "socket buffers: receive %lu bytes (asked %lu), send %lu bytes%s",
              (unsigned long)s->rcvbuf, (unsigned long)s->cfg.rcvbuf, (unsigned long)s->sndbuf,
              lv == LOG_WARN ? "; raise net.core.rmem_max to absorb bursts" : "");
}

static int init_state(struct server *s)
{
    smooth_config_default(&s->smooth);
    s->smooth.tau_s = s->cfg.smoothing_ms / 1000.0;
    s->smooth.max_rad_per_s = s->cfg.max_dps * (3.14159265358979323846 / 180.0);
    s->smooth.settle_rad = s->cfg.settle_rad;
    s->smooth.interp_delay_s = s->cfg.interp_delay_ms / 1000.0;
    s->smooth.max_extrapolate_s = s->cfg.max_extrapolate_ms / 1000.0;
    s->smooth.default_mode = s->cfg.mode;

    if (store_init(&s->store, s->cfg.max_objects) != MSG_OK) {
        log_write(&s->log, LOG_ERROR, "object store: out of memory");
        return -1;
    }
    s->store_ready = true;
    if (source_table_init(&s->sources, s->cfg.max_sources, s->cfg.rate_limit) != 0) {
        log_write(&s->log, LOG_ERROR, "source table: cannot initialize");
        return -1;
    }
    s->sources_ready = true;
    if (cookie_init(&s->cookie) != 0) {
        log_write(&s->log, LOG_ERROR, "cookie key: libsodium cannot initialize");
        return -1;
    }
    s->cookie_ready = true;
    if (sub_table_init(&s->subs, s->cfg.max_subscribers) != MSG_OK) {
        log_write(&s->log, LOG_ERROR, "subscriber table: out of memory");
        return -1;
    }
    s->subs_ready = true;
    removed_init(&s->removed);
    stats_init(&s->stats);

    s->rbuf = malloc((size_t)SERVER_RECV_CHUNKS * SERVER_RECV_CHUNK);
    s->reply_cap = MSG_DATAGRAM_MAX;
    s->reply = malloc(s->reply_cap);
    s->parts_cap = SERVER_PARTS_INITIAL;
    s->arena = malloc(s->parts_cap * s->cfg.payload_size);
    s->part_len = malloc(s->parts_cap * sizeof *s->part_len);
    if (s->rbuf == NULL || s->reply == NULL || s->arena == NULL || s->part_len == NULL) {
        log_write(&s->log, LOG_ERROR, "buffers: out of memory");
        return -1;
    }
    return 0;
}

int server_init(struct server *s, const struct config *cfg, FILE *log_out)
{
    memset(s, 0, sizeof *s);
    s->cfg = *cfg;
    s->fd = -1;
    s->tick_fd = -1;
    log_init(&s->log, cfg->log_level, log_out);
    s->start_ns = uv_hrtime();
    s->period_ns = 1000000000u / cfg->tick_hz;
    if (init_state(s) != 0) {
        return -1;
    }
    int rc = uv_loop_init(&s->loop);
    if (rc != 0) {
        log_write(&s->log, LOG_ERROR, "event loop: %s", uv_strerror(rc));
        return -1;
    }
    s->loop_ready = true;
    s->loop.data = s;
    if (bind_socket(s) != 0) {
        return -1;
    }
    size_buffers(s);
    s->batch = out_batch_new(s->fd, &s->stats);
    if (s->batch == NULL) {
        log_write(&s->log, LOG_ERROR, "send batch: out of memory");
        return -1;
    }
    /* The tick's clock: libuv's timers count whole milliseconds (a 60 Hz tick would jitter by up
     * to 1 ms and a 1000 Hz one could not keep its rate); a timerfd armed at absolute
     * CLOCK_MONOTONIC deadlines (the clock of uv_hrtime) fires within microseconds. */
    s->tick_fd = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
    if (s->tick_fd < 0) {
        log_write(&s->log, LOG_ERROR, "tick timer: %s", uv_strerror(uv_translate_sys_error(errno)));
        return -1;
    }
    rc = uv_poll_init(&s->loop, &s->timer, s->tick_fd);
    if (rc != 0) {
        log_write(&s->log, LOG_ERROR, "tick timer: %s", uv_strerror(rc));
        return -1;
    }
    s->timer.data = s;
    s->open_handles++;
    uv_signal_t *sigs[2] = {&s->sigint, &s->sigterm};
    for (int i = 0; i < 2; i++) {
        uv_signal_init(&s->loop, sigs[i]);
        sigs[i]->data = s;
        s->open_handles++;
    }
    return 0;
}

int server_run(struct server *s)
{
    int rc = uv_signal_start(&s->sigint, on_signal, SIGINT);
    if (rc == 0) {
        rc = uv_signal_start(&s->sigterm, on_signal, SIGTERM);
    }
    if (rc == 0) {
        rc = uv_udp_recv_start(&s->udp, on_alloc, on_recv);
    }
    if (rc == 0) {
        rc = tick_start(s);
    }
    if (rc != 0) {
        log_write(&s->log, LOG_ERROR, "start: %s", uv_strerror(rc));
        server_stop(s);
        uv_run(&s->loop, UV_RUN_DEFAULT);
        return -1;
    }
    printf("orientd listening on udp://%s:%u\n", s->host, (unsigned)s->port);
    fflush(stdout);
    log_write(&s->log, LOG_INFO,
              "listening on udp://%s:%u: tick %u Hz, mode %s, payload %lu bytes, request max %lu",
              s->host, (unsigned)s->port, s->cfg.tick_hz, msg_mode_name(s->cfg.mode),
              (unsigned long)s->cfg.payload_size, (unsigned long)s->cfg.max_request);
    uv_run(&s->loop, UV_RUN_DEFAULT);
    log_write(&s->log, LOG_INFO, "stopped after %llu ticks, %llu datagrams in, %llu out",
              (unsigned long long)s->stats.ticks, (unsigned long long)s->stats.datagrams_in,
              (unsigned long long)s->stats.datagrams_out);
    return 0;
}

static void close_handle(uv_handle_t *h)
{
    if (h->loop != NULL && !uv_is_closing(h)) {
        uv_close(h, on_close);
    }
}

void server_stop(struct server *s)
{
    if (s->stopping || !s->loop_ready) {
        return;
    }
    s->stopping = true;
    /* Every handle that was initialized has its loop pointer set; closing them all lets uv_run
     * return as soon as their close callbacks have run (next loop iteration). */
    close_handle((uv_handle_t *)&s->timer);
    close_handle((uv_handle_t *)&s->sigint);
    close_handle((uv_handle_t *)&s->sigterm);
    close_handle((uv_handle_t *)&s->udp);
}

void server_close(struct server *s)
{
    if (s->loop_ready) {
        server_stop(s);
        uv_run(&s->loop, UV_RUN_DEFAULT);
        if (uv_loop_close(&s->loop) != 0) {
            log_write(&s->log, LOG_WARN, "event loop: handles still open at close");
        }
        s->loop_ready = false;
    }
    if (s->subs_ready) {
        sub_table_close(&s->subs);
    }
    if (s->cookie_ready) {
        cookie_close(&s->cookie);
    }
    if (s->sources_ready) {
        source_table_close(&s->sources);
    }
    if (s->store_ready) {
        store_close(&s->store);
    }
    s->subs_ready = s->cookie_ready = s->sources_ready = s->store_ready = false;
    if (s->tick_fd >= 0) {
        close(s->tick_fd); /* after its poll handle closed (uv_run above) */
        s->tick_fd = -1;
    }
    removed_close(&s->removed);
    out_batch_free(s->batch);
    free(s->rbuf);
    free(s->reply);
    free(s->arena);
    free(s->part_len);
    s->batch = NULL;
    s->rbuf = s->reply = s->arena = NULL;
    s->part_len = NULL;
}
