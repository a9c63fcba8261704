/* daemon/server.c: the server's lifecycle: loop, UDP socket, signals (see server.h).
 *
 * Receiving uses libuv's recvmmsg mode (UV_UDP_RECVMMSG): one buffer of SERVER_RECV_CHUNKS
 * chunks of 64 KiB, owned by the server and handed to libuv again on every read, so the receive
 * path never allocates. */
#define _GNU_SOURCE /* SO_RCVBUFFORCE, SO_SNDBUFFORCE */
#include "server.h"

#include <signal.h>
#include <stdlib.h>
#include <string.h>

/* ---- The UDP transport ---------------------------------------------------------------- */

/* One datagram now, or a counted drop when the socket will not take it. */
static void udp_send(struct server *s, const struct netaddr *to, const char *buf, size_t len)
{
    uv_buf_t b = uv_buf_init((char *)buf, (unsigned)len);
    if (uv_udp_try_send(&s->udp, &b, 1, &to->u.sa) >= 0) {
        s->st.stats.datagrams_out++;
        s->st.stats.bytes_out += len;
    } else {
        s->st.stats.send_drops++;
    }
}

/* The reply sink's send. */
static void udp_reply(const struct reply_sink *sink, const struct netaddr *to, size_t len)
{
    udp_send(sink->ctx, to, sink->buf, len);
}

/* The tap sink's send: an entry goes out as a reply does, on the peer's transport. */
static void udp_tap(void *ctx, const struct netaddr *to, const char *buf, size_t len)
{
    struct server *s = ctx;
    if (netaddr_is_conn(to)) {
        ws_send(&s->ws, to, buf, len);
    } else {
        udp_send(s, to, buf, len);
    }
}

/* Frames for WebSocket connections, from the ticker. */
static void ws_frame(void *ctx, const struct netaddr *to, const char *buf, size_t len)
{
    ws_send(ctx, to, buf, len);
}

static bool ws_frame_lagging(void *ctx, const struct netaddr *to)
{
    return ws_lagging(ctx, to);
}

static void on_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf)
{
    (void)suggested;
    struct server *s = h->data;
    *buf = uv_buf_init(s->rbuf, SERVER_RECV_CHUNKS * SERVER_RECV_CHUNK);
}

static void on_recv(uv_udp_t *udp, ssize_t nread, const uv_buf_t *buf, const struct sockaddr *addr,
                    unsigned flags)
{
    struct server *s = udp->data;
    if (nread < 0) {
        /* A receive error on an unconnected UDP socket concerns one datagram (e.g. an ICMP
         * report); the socket stays usable. */
        log_write(&s->st.log, LOG_DEBUG, "receive: %s", uv_strerror((int)nread));
        return;
    }
    if (addr == NULL || s->stopping) {
        return; /* nothing more to read, or the end of an mmsg batch (our buffer: no free) */
    }
    struct netaddr from;
    if (netaddr_set(&from, addr) != 0) {
        return; /* a family we do not serve: nothing to answer to */
    }
    if (flags & UV_UDP_PARTIAL) {
        /* Cannot happen with 64 KiB chunks; if it did, the datagram is larger than any limit. */
        nread = (ssize_t)s->st.cfg.max_request + 1;
    }
    handle_datagram(&s->st, &s->sink, &from, buf->base, (size_t)nread,
                    state_clock(&s->st, uv_hrtime()));
}

/* ---- Signals and failures --------------------------------------------------------------- */

/* What each handled signal does. Everything else keeps its default: SIGPIPE is ignored (main.c),
 * SIGKILL and SIGSTOP cannot be caught, and the crash signals are reported by main.c. */
enum sig_action { SIG_STOP_CLEANLY, SIG_RELOAD, SIG_LOG_ONLY, SIG_CORE };

static const struct {
    int signum;
    const char *name;
    enum sig_action action;
} server_signals[SERVER_SIGNALS] = {
    {SIGINT, "SIGINT", SIG_STOP_CLEANLY}, {SIGTERM, "SIGTERM", SIG_STOP_CLEANLY},
    {SIGHUP, "SIGHUP", SIG_RELOAD},       {SIGQUIT, "SIGQUIT", SIG_CORE},
    {SIGUSR1, "SIGUSR1", SIG_LOG_ONLY},   {SIGUSR2, "SIGUSR2", SIG_LOG_ONLY},
    {SIGALRM, "SIGALRM", SIG_LOG_ONLY},   {SIGVTALRM, "SIGVTALRM", SIG_LOG_ONLY},
    {SIGPROF, "SIGPROF", SIG_LOG_ONLY},   {SIGIO, "SIGIO", SIG_LOG_ONLY},
    {SIGPWR, "SIGPWR", SIG_LOG_ONLY},     {SIGXFSZ, "SIGXFSZ", SIG_LOG_ONLY},
};

void server_set_command_line(struct server *s, int argc, char **argv)
{
    s->argc = argc;
    s->argv = argv;
}

/* SIGHUP: the configuration again (the file, then the flags), or only the keys without a
 * command line. What the parser says about a bad file goes to the log, and nothing changes. */
static void reload(struct server *s)
{
    if (s->argv == NULL) {
        (void)state_reload(&s->st);
        return;
    }
    notify_reloading(&s->notify);
    char *msg = NULL;
    size_t len = 0;
    FILE *err = open_memstream(&msg, &len);
    struct config fresh;
    enum config_result r =
        err != NULL ? config_parse(&fresh, s->argc, s->argv, err, err) : CONFIG_USAGE;
    if (err != NULL)
        fclose(err);
    if (r != CONFIG_RUN) {
        log_write(&s->st.log, LOG_ERROR, "reload: not reloaded, the settings stay: %.*s",
                  (int)(len > 0 && msg[len - 1] == '\n' ? len - 1 : len), msg ? msg : "");
    } else {
        double was = s->st.cfg.snapshot_ms;
        unsigned n = state_apply_config(&s->st, &fresh);
        if (s->persist_ready && s->st.cfg.snapshot_ms != was)
            persist_set_interval(&s->persist, s->st.cfg.snapshot_ms / 1000.0);
        log_write(&s->st.log, LOG_INFO, "reload: %u setting(s) changed", n);
    }
    free(msg);
    notify_reloaded(&s->notify);
}

static void on_signal(uv_signal_t *sig, int signum)
{
    struct server *s = sig->data;
    size_t i = (size_t)(sig - s->signals);
    const char *name = server_signals[i].name;
    switch (server_signals[i].action) {
    case SIG_STOP_CLEANLY:
        log_write(&s->st.log, LOG_INFO, "%s: stopping", name);
        server_stop(s);
        break;
    case SIG_RELOAD:
        log_write(&s->st.log, LOG_INFO, "%s: reloading", name);
        reload(s); /* it logs the outcome; a bad file leaves the old settings and keys */
        break;
    case SIG_LOG_ONLY:
        log_write(&s->st.log, LOG_WARN, "%s: ignored", name);
        break;
    case SIG_CORE:
        /* Keep SIGQUIT's meaning (quit and dump core) but say so first: the default action,
         * once libuv's handler is gone. */
        log_write(&s->st.log, LOG_ERROR, "%s: quitting with a core dump", name);
        uv_signal_stop(sig);
        signal(signum, SIG_DFL);
        raise(signum);
        break;
    }
}

/* After each tick: the watchdog and the status for systemd. */
static void on_tick_done(void *ctx, uint64_t now_ns)
{
    struct server *s = ctx;
    notify_tick(&s->notify, now_ns, store_count(&s->st.store), sub_count(&s->st.subs));
}

static void on_ticker_failed(void *ctx)
{
    server_stop(ctx);
}

/* ---- Setup ---------------------------------------------------------------------------- */

static int bind_socket(struct server *s)
{
    const struct config *cfg = &s->st.cfg;
    union {
        struct sockaddr sa;
        struct sockaddr_in in4;
        struct sockaddr_in6 in6;
        struct sockaddr_storage ss;
    } a;
    memset(&a, 0, sizeof a);
    int rc = strchr(cfg->bind, ':') ? uv_ip6_addr(cfg->bind, cfg->port, &a.in6)
                                    : uv_ip4_addr(cfg->bind, cfg->port, &a.in4);
    if (rc != 0) {
        log_write(&s->st.log, LOG_ERROR, "--bind %s: %s", cfg->bind, uv_strerror(rc));
        return -1;
    }
    rc = uv_udp_init_ex(&s->loop, &s->udp, (unsigned)a.sa.sa_family | UV_UDP_RECVMMSG);
    if (rc != 0) {
        log_write(&s->st.log, LOG_ERROR, "udp socket: %s", uv_strerror(rc));
        return -1;
    }
    s->udp.data = s;
    /* No IPV6ONLY: "::" serves IPv4 too (as mapped ::ffff:a.b.c.d addresses), the usual
     * meaning of "all addresses" (net.ipv6.bindv6only permitting). */
    rc = uv_udp_bind(&s->udp, &a.sa, 0);
    if (rc != 0) {
        log_write(&s->st.log, LOG_ERROR, "bind udp://%s:%u: %s", cfg->bind, (unsigned)cfg->port,
                  uv_strerror(rc));
        return -1;
    }
    int namelen = sizeof a;
    struct netaddr bound;
    rc = uv_udp_getsockname(&s->udp, &a.sa, &namelen);
    if (rc == 0) {
        rc = netaddr_set(&bound, &a.sa);
    }
    uv_os_fd_t fd;
    if (rc == 0) {
        rc = uv_fileno((uv_handle_t *)&s->udp, &fd);
    }
    if (rc != 0) {
        log_write(&s->st.log, LOG_ERROR, "bound socket: %s", uv_strerror(rc));
        return -1;
    }
    netaddr_format_host(&bound, s->host, sizeof s->host);
    s->port = netaddr_port(&bound);
    s->fd = fd;
    return 0;
}

/* Sets one socket buffer to `want` bytes through libuv (get(h, &v) with v = 0 reads it), forcing
 * it past the system's cap where we may (CAP_NET_ADMIN); returns what the kernel gave. */
static uint32_t size_buffer(struct server *s, int (*get)(uv_handle_t *, int *), int force_opt,
                            uint32_t want)
{
    uv_handle_t *h = (uv_handle_t *)&s->udp;
    int v = (int)want, got = 0;
    if (want > 0 && get(h, &v) == 0 && get(h, &got) == 0 && got < (int)want) {
        int force = (int)want;
        if (setsockopt(s->fd, SOL_SOCKET, force_opt, &force, sizeof force) != 0) {
            log_write(&s->st.log, LOG_DEBUG, "cannot force the socket buffer (no CAP_NET_ADMIN)");
        }
    }
    got = 0;
    get(h, &got);
    return got > 0 ? (uint32_t)got : 0;
}

/* Asks for cfg.rcvbuf bytes of receive buffer (and as much send buffer, for frame bursts). The
 * kernel caps the request at net.core.rmem_max unless we may force it; Linux reports twice what
 * it books. What we got is logged, because a small buffer drops bursts before the daemon sees
 * them. */
static void size_buffers(struct server *s)
{
    uint32_t want = s->st.cfg.rcvbuf;
    s->st.rcvbuf = size_buffer(s, uv_recv_buffer_size, SO_RCVBUFFORCE, want);
    s->sndbuf = size_buffer(s, uv_send_buffer_size, SO_SNDBUFFORCE, want);
    enum log_level lv = want > 0 && s->st.rcvbuf < want ? LOG_WARN : LOG_INFO;
    log_write(&s->st.log, lv, "socket buffers: receive %lu bytes (asked %lu), send %lu bytes%s",
              (unsigned long)s->st.rcvbuf, (unsigned long)want, (unsigned long)s->sndbuf,
              lv == LOG_WARN ? "; raise net.core.rmem_max to absorb bursts" : "");
}

int server_init(struct server *s, const struct config *cfg, FILE *log_out)
{
    memset(s, 0, sizeof *s);
    s->fd = -1;
    s->state_ready = true; /* state_close is due even after a failed state_init */
    if (state_init(&s->st, cfg, log_out, uv_hrtime()) != 0) {
        return -1;
    }
    if (cfg->state[0] != '\0' &&
        persist_load(&s->st, cfg->state, cfg->state_reset, state_clock(&s->st, uv_hrtime())) != 0) {
        return -1; /* persist_load said why, naming the file */
    }
    s->rbuf = malloc((size_t)SERVER_RECV_CHUNKS * SERVER_RECV_CHUNK);
    s->reply = malloc(MSG_DATAGRAM_MAX);
    if (s->rbuf == NULL || s->reply == NULL) {
        log_write(&s->st.log, LOG_ERROR, "buffers: out of memory");
        return -1;
    }
    s->sink = (struct reply_sink){s->reply, MSG_DATAGRAM_MAX, false, udp_reply, s, false};
    tap_set_sink(&s->st.taps, &(struct tap_sink){udp_tap, s});
    int rc = uv_loop_init(&s->loop);
    if (rc != 0) {
        log_write(&s->st.log, LOG_ERROR, "event loop: %s", uv_strerror(rc));
        return -1;
    }
    s->loop_ready = true;
    s->loop.data = s;
    if (bind_socket(s) != 0) {
        return -1;
    }
    size_buffers(s);
    s->ticker_ready = true; /* from here ticker_close is due, even if its init fails */
    if (ticker_init(&s->ticker, &s->loop, &s->st, s->fd, on_ticker_failed, s) != 0) {
        return -1;
    }
    char where[80];
    snprintf(where, sizeof where, "udp://%s:%u", s->host, (unsigned)s->port);
    notify_init(&s->notify, &s->st.log, where);
    ticker_after(&s->ticker, on_tick_done, s);
    s->ws_ready = true; /* ws_close is due from here */
    if (ws_init(&s->ws, &s->loop, &s->st) != 0) {
        return -1;
    }
    ticker_set_conns(&s->ticker, &(struct frame_sink){ws_frame, NULL, &s->ws, ws_frame_lagging});
    if (cfg->nats[0] != '\0') {
        s->fed_ready = true; /* fed_close is due from here */
        if (fed_init(&s->fed, &s->loop, &s->st) != 0) {
            return -1;
        }
    }
    if (cfg->state[0] != '\0') {
        s->persist_ready = true;
        if (persist_init(&s->persist, &s->loop, &s->st, cfg->state, cfg->snapshot_ms / 1000.0) !=
            0) {
            return -1;
        }
    }
    for (size_t i = 0; i < SERVER_SIGNALS; i++) {
        uv_signal_init(&s->loop, &s->signals[i]);
        s->signals[i].data = s;
    }
    return 0;
}

/* Starts receiving, ticking and snapshotting, and says so: stdout's lines, the log, systemd. */
static int start_serving(struct server *s)
{
    int rc = uv_udp_recv_start(&s->udp, on_alloc, on_recv);
    if (rc == 0) {
        rc = ticker_start(&s->ticker);
    }
    if (rc == 0 && s->persist_ready) {
        rc = persist_start(&s->persist);
    }
    if (rc != 0) {
        log_write(&s->st.log, LOG_ERROR, "start: %s", uv_strerror(rc));
        return rc;
    }
    const struct config *cfg = &s->st.cfg;
    printf("orientd listening on udp://%s:%u\n", s->host, (unsigned)s->port);
    if (s->ws.ctx != NULL) {
        printf("orientd serving http://%s:%u/\n", s->host, (unsigned)s->ws.port);
    }
    fflush(stdout);
    log_write(&s->st.log, LOG_INFO,
              "listening on udp://%s:%u: tick %u Hz, mode %s, payload %lu bytes, request max %lu",
              s->host, (unsigned)s->port, cfg->tick_hz, msg_mode_name(cfg->mode),
              (unsigned long)cfg->payload_size, (unsigned long)cfg->max_request);
    notify_ready(&s->notify, uv_hrtime(), store_count(&s->st.store), sub_count(&s->st.subs));
    return 0;
}

/* The federation's first resync is done: the daemon has every object, and may serve. */
static void on_federated(void *ctx)
{
    struct server *s = ctx;
    if (start_serving(s) != 0) {
        s->start_failed = true;
        server_stop(s);
    }
}

int server_run(struct server *s)
{
    int rc = 0;
    for (size_t i = 0; i < SERVER_SIGNALS && rc == 0; i++) {
        rc = uv_signal_start(&s->signals[i], on_signal, server_signals[i].signum);
    }
    if (rc != 0) {
        log_write(&s->st.log, LOG_ERROR, "start: %s", uv_strerror(rc));
    } else if (s->fed_ready) {
        log_write(&s->st.log, LOG_INFO, "federation %s: reading the bucket before serving",
                  s->st.cfg.federation);
        fed_start(&s->fed, on_federated, s);
    } else {
        rc = start_serving(s);
    }
    if (rc != 0) {
        server_stop(s);
        uv_run(&s->loop, UV_RUN_DEFAULT);
        return -1;
    }
    uv_run(&s->loop, UV_RUN_DEFAULT);
    if (s->start_failed) {
        return -1;
    }
    if (s->persist_ready) {
        (void)persist_final(&s->persist); /* logged either way; the exit stays clean */
    }
    const struct stats *st = &s->st.stats;
    log_write(&s->st.log, LOG_INFO, "stopped after %llu ticks, %llu datagrams in, %llu out",
              (unsigned long long)st->ticks, (unsigned long long)st->datagrams_in,
              (unsigned long long)st->datagrams_out);
    return 0;
}

static void close_handle(uv_handle_t *h)
{
    if (h->loop != NULL && !uv_is_closing(h)) {
        uv_close(h, NULL);
    }
}

void server_stop(struct server *s)
{
    if (s->stopping || !s->loop_ready) {
        return;
    }
    s->stopping = true;
    notify_stopping(&s->notify);
    /* Every handle that was initialized has its loop pointer set; closing them all lets uv_run
     * return as soon as their close callbacks have run (next loop iteration). */
    if (s->ticker_ready) {
        ticker_stop(&s->ticker);
    }
    if (s->persist_ready) {
        persist_stop(&s->persist);
    }
    for (size_t i = 0; i < SERVER_SIGNALS; i++) {
        close_handle((uv_handle_t *)&s->signals[i]);
    }
    close_handle((uv_handle_t *)&s->udp);
    if (s->ws_ready) {
        ws_stop(&s->ws);
    }
    if (s->fed_ready) {
        fed_stop(&s->fed);
    }
}

void server_close(struct server *s)
{
    if (s->loop_ready) {
        server_stop(s);
        uv_run(&s->loop, UV_RUN_DEFAULT);
        if (uv_loop_close(&s->loop) != 0) {
            log_write(&s->st.log, LOG_WARN, "event loop: handles still open at close");
        }
        s->loop_ready = false;
    }
    if (s->ticker_ready) {
        ticker_close(&s->ticker); /* its poll handle closed in the uv_run above */
        s->ticker_ready = false;
    }
    if (s->persist_ready) {
        persist_close(&s->persist);
        s->persist_ready = false;
    }
    if (s->ws_ready) {
        ws_close(&s->ws); /* its handles closed in the uv_run above */
        s->ws_ready = false;
    }
    if (s->fed_ready) {
        fed_close(&s->fed); /* its handles closed in the uv_run above */
        s->fed_ready = false;
    }
    if (s->state_ready) {
        state_close(&s->st);
        s->state_ready = false;
    }
    free(s->rbuf);
    free(s->reply);
    s->rbuf = s->reply = NULL;
}
