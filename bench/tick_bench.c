/* tick_bench: orientd's own tick (ticker_tick of daemon/ticker.h, which runs tick_run; linked
 * from orientd_server) driven directly at a fixed rate with N objects, moving or settled, or as a
 * transform tree (N / 11 settled roots, each with 10 moving children at an offset) against the
 * same objects flat (no parents), and one real subscriber socket on loopback. Each tick is timed on
 * its own, so the figures are exact per-tick distributions with no load phase mixed in: smoothing +
 * encoding + sending to one subscriber. It injects requests through handle_datagram with the
 * server's own UDP reply sink, the daemon's entry point for a received datagram. */
#define _GNU_SOURCE
#include "bench_clock.h"
#include "config.h"
#include "handle.h"
#include "server.h"
#include "ticker.h"

#include <arpa/inet.h>
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

/* Ticks run before timing starts: the first frame is full and caches are cold. */
#define TB_WARMUP_TICKS 10

typedef enum { TB_SETTLED, TB_MOVING, TB_TREE, TB_FLAT } tb_shape;

typedef struct {
    long objects;
    tb_shape shape;
    long ticks;
    double hz;
} tb_opts;

/* Children per root in the tree shapes. */
#define TB_CHILDREN 10

static void tb_sleep_until(uint64_t t)
{
    struct timespec ts = {.tv_sec = (time_t)(t / 1000000000u), .tv_nsec = (long)(t % 1000000000u)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
}

static int tb_cmp(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

/* A random unit quaternion from a seeded LCG (repeatable), so frames carry full-length numbers
 * as real orientations do. */
static void tb_quat(unsigned long long *seed, double q[4])
{
    double len = 0;
    for (int i = 0; i < 4; i++) {
        *seed = *seed * 6364136223846793005ULL + 1442695040888963407ULL;
        q[i] = (double)(*seed >> 11) / 9007199254740992.0 - 0.5;
        len += q[i] * q[i];
    }
    len = sqrt(len);
    for (int i = 0; i < 4; i++) {
        q[i] /= len;
    }
}

/* Hands one datagram from sa to the daemon, as the server's receive callback does. */
static void tb_inject(struct server *s, const struct sockaddr *sa, const char *buf, size_t len)
{
    struct netaddr from;
    if (netaddr_set(&from, sa) == 0) {
        handle_datagram(&s->st, &s->sink, &from, buf, len, state_clock(&s->st, bench_now_ns()));
    }
}

/* One set per object from a fake source; each round gives every object a new orientation. */
static void tb_load(struct server *s, long n, unsigned long long *seed)
{
    struct sockaddr_in src = {.sin_family = AF_INET, .sin_port = htons(9)};
    src.sin_addr.s_addr = htonl(0x7f000002); /* 127.0.0.2: replies, if any, go nowhere */
    for (long i = 0; i < n; i++) {
        double q[4];
        tb_quat(seed, q);
        char buf[160];
        int len =
            snprintf(buf, sizeof buf,
                     "{\"op\":\"set\",\"name\":\"obj/%06ld\",\"q\":[%.17g,%.17g,%.17g,%.17g]}", i,
                     q[0], q[1], q[2], q[3]);
        tb_inject(s, (const struct sockaddr *)&src, buf, (size_t)len);
    }
}

/* The tree shapes: n / (TB_CHILDREN + 1) roots obj/R, set once (settled), and under each
 * TB_CHILDREN children obj/R/C at an offset, given two targets (moving, with tau = 1 hour): in
 * a tree (tree) or as roots of their own (flat), the same names, poses and motion otherwise. */
static void tb_load_tree(struct server *s, long n, bool tree, unsigned long long *seed)
{
    struct sockaddr_in src = {.sin_family = AF_INET, .sin_port = htons(9)};
    src.sin_addr.s_addr = htonl(0x7f000002);
    long roots = n / (TB_CHILDREN + 1);
    char buf[256];
    for (long r = 0; r < roots; r++) {
        int len = snprintf(
            buf, sizeof buf,
            "{\"op\":\"set\",\"name\":\"obj/%06ld\",\"q\":[1,0,0,0],\"p\":[%ld,0,0]}", r, r);
        tb_inject(s, (const struct sockaddr *)&src, buf, (size_t)len);
    }
    for (int round = 0; round < 2; round++) {
        for (long r = 0; r < roots; r++) {
            for (int c = 0; c < TB_CHILDREN; c++) {
                double q[4];
                tb_quat(seed, q);
                char parent[48] = "";
                if (tree)
                    snprintf(parent, sizeof parent, ",\"parent\":\"obj/%06ld\"", r);
                int len = snprintf(buf, sizeof buf,
                                   "{\"op\":\"set\",\"name\":\"obj/%06ld/%02d\",\"q\":[%.17g,%.17g,"
                                   "%.17g,%.17g],\"p\":[0,%d,1]%s}",
                                   r, c, q[0], q[1], q[2], q[3], c, parent);
                tb_inject(s, (const struct sockaddr *)&src, buf, (size_t)len);
            }
        }
    }
}

/* Reads everything waiting on fd; returns the number of datagrams. */
static long tb_drain(int fd, char *buf, size_t cap)
{
    long n = 0;
    while (recv(fd, buf, cap, MSG_DONTWAIT) > 0) {
        n++;
    }
    return n;
}

/* Subscribes socket fd through the cookie handshake. 0, or -1 if no confirmation came. */
static int tb_subscribe(struct server *s, int fd)
{
    struct sockaddr_in me;
    socklen_t len = sizeof me;
    if (getsockname(fd, (struct sockaddr *)&me, &len) != 0) {
        return -1;
    }
    char buf[2048];
    char first[64] = "{\"op\":\"subscribe\"}"; /* padded: its challenge must fit 3x */
    size_t n_first = msg_pad(first, strlen(first), sizeof first, MSG_PAD_MIN);
    tb_inject(s, (const struct sockaddr *)&me, first, n_first);
    struct pollfd pfd = {.fd = fd, .events = POLLIN};
    if (poll(&pfd, 1, 1000) != 1) {
        return -1;
    }
    ssize_t n = recv(fd, buf, sizeof buf - 1, 0);
    if (n <= 0) {
        return -1;
    }
    buf[n] = '\0';
    const char *c = strstr(buf, "\"cookie\":\"");
    if (c == NULL) {
        fprintf(stderr, "orient-tick-bench: no challenge: %s\n", buf);
        return -1;
    }
    c += 10;
    size_t clen = strcspn(c, "\"");
    char req[256];
    int rl = snprintf(req, sizeof req, "{\"op\":\"subscribe\",\"cookie\":\"%.*s\"}", (int)clen, c);
    tb_inject(s, (const struct sockaddr *)&me, req, (size_t)rl);
    if (poll(&pfd, 1, 1000) != 1 || (n = recv(fd, buf, sizeof buf - 1, 0)) <= 0) {
        return -1;
    }
    buf[n] = '\0';
    return strstr(buf, "\"subscribed\"") != NULL ? 0 : -1;
}

static int tb_run(struct server *s, const tb_opts *o, int fd)
{
    uint64_t *us = calloc((size_t)o->ticks, sizeof *us);
    static char buf[65536];
    if (us == NULL) {
        return -1;
    }
    uint64_t period = (uint64_t)(1e9 / o->hz), next = bench_now_ns() + period;
    long datagrams = 0;
    double sum = 0;
    for (long t = -TB_WARMUP_TICKS; t < o->ticks; t++) {
        tb_sleep_until(next);
        next += period;
        uint64_t t0 = bench_now_ns();
        ticker_tick(&s->ticker);
        uint64_t t1 = bench_now_ns();
        long got = tb_drain(fd, buf, sizeof buf);
        if (t >= 0) {
            us[t] = t1 - t0;
            sum += (double)(t1 - t0);
            datagrams += got;
        }
        uint64_t now = bench_now_ns();
        if (now > next) {
            next = now; /* late: never a burst of catch-up ticks, as the daemon */
        }
    }
    qsort(us, (size_t)o->ticks, sizeof *us, tb_cmp);
    size_t n = (size_t)o->ticks;
    double p50 = (double)us[n / 2] / 1e3,
           p99 = (double)us[(size_t)ceil(0.99 * (double)n) - 1] / 1e3;
    double mean = sum / (double)n / 1e3;
    double per = o->objects > 0 ? p50 * 1e3 / (double)o->objects : 0;
    printf("objects=%u moving=%u ticks=%ld p50_us=%.2f p99_us=%.2f mean_us=%.2f max_us=%.2f "
           "ns_per_object_p50=%.2f datagrams_per_tick=%.1f\n",
           (unsigned)store_count(&s->st.store), (unsigned)store_moving_count(&s->st.store),
           o->ticks, p50, p99, mean, (double)us[n - 1] / 1e3, per, (double)datagrams / (double)n);
    fflush(stdout);
    free(us);
    return 0;
}

static int tb_parse(int argc, char **argv, tb_opts *o)
{
    static const char *const shapes[] = {"settled", "moving", "tree", "flat"};
    *o = (tb_opts){.objects = 1000, .shape = TB_MOVING, .ticks = 300, .hz = 60};
    if (argc > 1) {
        o->objects = strtol(argv[1], NULL, 10);
    }
    bool known = argc <= 2;
    for (int i = 0; i < 4 && argc > 2; i++) {
        if (strcmp(argv[2], shapes[i]) == 0) {
            o->shape = (tb_shape)i;
            known = true;
        }
    }
    if (argc > 3) {
        o->ticks = strtol(argv[3], NULL, 10);
    }
    if (argc > 4) {
        o->hz = strtod(argv[4], NULL);
    }
    if (argc > 5 || o->objects < 0 || o->objects > 1000000 || o->ticks < 1 || o->ticks > 1000000 ||
        !(o->hz >= 1 && o->hz <= 1000) || !known) {
        fprintf(stderr,
                "usage: orient-tick-bench [OBJECTS [moving|settled|tree|flat [TICKS [HZ]]]]\n"
                "  defaults: 1000 moving 300 60\n");
        return -1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    tb_opts o;
    if (tb_parse(argc, argv, &o) != 0) {
        return 2;
    }
    struct config cfg;
    config_defaults(&cfg);
    cfg.port = 0;
    cfg.tick_hz = (unsigned)o.hz;
    cfg.max_objects = (uint32_t)o.objects + 16;
    cfg.smoothing_ms = 3600e3; /* tau = 1 hour: a moved object keeps moving for the whole run */
    cfg.rate_limit = 0;
    cfg.sub_timeout_s = 3600;
    cfg.log_level = LOG_WARN;
    static struct server srv;
    int rc = 1;
    int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    struct sockaddr_in me = {.sin_family = AF_INET};
    me.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    int big = 8 << 20;
    if (fd >= 0 && bind(fd, (const struct sockaddr *)&me, sizeof me) == 0 &&
        setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &big, sizeof big) == 0 &&
        server_init(&srv, &cfg, stderr) == 0) {
        unsigned long long seed = 42;
        if (o.shape == TB_TREE || o.shape == TB_FLAT) {
            tb_load_tree(&srv, o.objects, o.shape == TB_TREE, &seed);
        } else {
            tb_load(&srv, o.objects, &seed);
            if (o.shape == TB_MOVING) {
                tb_load(&srv, o.objects, &seed);
            }
        }
        if (tb_subscribe(&srv, fd) != 0) {
            fprintf(stderr, "orient-tick-bench: subscribe failed\n");
        } else if (tb_run(&srv, &o, fd) == 0) {
            rc = 0;
        }
    }
    server_close(&srv);
    if (fd >= 0) {
        close(fd);
    }
    return rc;
}
