/* load_latency: `orient-load latency`. One process sends a set of one probe object and waits for
 * the first state frame that holds the new orientation, on the same monotonic clock; the next
 * probe leaves after a random part of a tick so that probes fall on every phase of the tick.
 * With --bare the probe goes straight to a local socket: the loopback floor under the daemon. */
#define _GNU_SOURCE
#include "load_modes.h"
#include "load_net.h"
#include "msg.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <poll.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#define LAT_MAX_SAMPLES 200000
/* Successive probes differ by this rotation angle about z: far above the codec's 1e-9 error. */
#define LAT_STEP_RAD 0.003
#define LAT_DISTINCT 997

typedef struct {
    const char *to;
    const char *watch; /* the daemon subscribed to (another of a federation); NULL: to */
    bool bare;
    double seconds;
    long count;
    double period_ms; /* the daemon's tick period: probes start at a random phase of it */
    double timeout_ms;
    const char *name;
    uint64_t seed;
} lat_opts;

typedef struct {
    int tx, rx;
    struct sockaddr_in daemon, watch; /* probes go to daemon; frames come from watch */
    char cookie[128];
    bool subscribed;
    uint64_t renewed;
} lat_conn;

static void lat_usage(FILE *out)
{
    fprintf(out,
            "usage: orient-load latency (--to HOST:PORT | --bare) [options]\n"
            "  --seconds S      run at most S (default 5)\n"
            "  --count N        probes at most (default 100000)\n"
            "  --period-ms P    tick period of the daemon, for the random phase (default 16.7)\n"
            "  --timeout-ms T   a probe not seen after T is lost (default 500)\n"
            "  --name N         probe object (default lat/probe; subscribes to its prefix)\n"
            "  --watch HOST:PORT  subscribe to this daemon instead (federation: end to end)\n"
            "Prints: samples=N lost=L p50_us= p99_us= max_us= mean_us=\n");
}

static int lat_parse(int argc, char **argv, lat_opts *o)
{
    static const struct option longs[] = {{"to", required_argument, 0, 't'},
                                          {"bare", no_argument, 0, 'b'},
                                          {"seconds", required_argument, 0, 's'},
                                          {"count", required_argument, 0, 'c'},
                                          {"period-ms", required_argument, 0, 'p'},
                                          {"timeout-ms", required_argument, 0, 'T'},
                                          {"name", required_argument, 0, 'n'},
                                          {"seed", required_argument, 0, 'S'},
                                          {"watch", required_argument, 0, 'w'},
                                          {"help", no_argument, 0, 'h'},
                                          {0, 0, 0, 0}};
    *o = (lat_opts){.seconds = 5,
                    .count = 100000,
                    .period_ms = 1000.0 / 60,
                    .timeout_ms = 500,
                    .name = "lat/probe",
                    .seed = 7};
    int c;
    while ((c = getopt_long(argc, argv, "", longs, NULL)) != -1) {
        switch (c) {
        case 't':
            o->to = optarg;
            break;
        case 'b':
            o->bare = true;
            break;
        case 's':
            o->seconds = load_arg_double("--seconds", optarg, 0.01, 3600);
            break;
        case 'c':
            o->count = load_arg_long("--count", optarg, 1, LAT_MAX_SAMPLES);
            break;
        case 'p':
            o->period_ms = load_arg_double("--period-ms", optarg, 0, 10000);
            break;
        case 'T':
            o->timeout_ms = load_arg_double("--timeout-ms", optarg, 1, 60000);
            break;
        case 'n':
            o->name = optarg;
            break;
        case 'S':
            o->seed = (uint64_t)load_arg_long("--seed", optarg, 1, 1L << 62);
            break;
        case 'w':
            o->watch = optarg;
            break;
        case 'h':
            lat_usage(stdout);
            exit(0);
        default:
            lat_usage(stderr);
            return -1;
        }
    }
    if ((o->to == NULL) == !o->bare || strlen(o->name) > 64) {
        lat_usage(stderr);
        return -1;
    }
    return 0;
}

/* Finds "name":"<name>" and then its "q":[w,x,y,z]; returns true and the z component. */
static bool lat_find_z(const char *text, const char *name, double *z)
{
    char pattern[96];
    snprintf(pattern, sizeof pattern, "\"name\":\"%s\"", name);
    const char *p = strstr(text, pattern);
    if (p == NULL) {
        return false;
    }
    p = strstr(p, "\"q\":[");
    if (p == NULL) {
        return false;
    }
    char *end = (char *)p + 5;
    double v[4];
    for (int i = 0; i < 4; i++) {
        v[i] = strtod(end, &end);
        while (*end == ',' || *end == ' ') {
            end++;
        }
    }
    *z = v[3];
    return true;
}

static void lat_send(int fd, const struct sockaddr_in *to, const char *text, size_t len)
{
    (void)sendto(fd, text, len, 0, (const struct sockaddr *)to, sizeof *to);
}

static void lat_subscribe(lat_conn *c, const lat_opts *o, uint64_t now)
{
    char text[256], prefix[72];
    snprintf(prefix, sizeof prefix, "%s", o->name);
    char *slash = strrchr(prefix, '/');
    if (slash != NULL) {
        slash[1] = '\0';
    }
    /* Padded (msg_pad), so that the challenge fits the 3x amplification limit for unproven
     * addresses. */
    int n = snprintf(text, sizeof text, "{\"op\":\"subscribe\",\"filter\":[\"%s*\"]%s%s%s}", prefix,
                     c->cookie[0] ? ",\"cookie\":\"" : "", c->cookie, c->cookie[0] ? "\"" : "");
    if (n <= 0 || (size_t)n >= sizeof text) {
        return;
    }
    size_t len = c->cookie[0] ? (size_t)n : msg_pad(text, (size_t)n, sizeof text, MSG_PAD_MIN);
    lat_send(c->rx, &c->watch, text, len);
    c->renewed = now;
}

/* Handles a non-frame datagram on the subscriber socket (the handshake). */
static void lat_control(lat_conn *c, const lat_opts *o, const char *text)
{
    if (strstr(text, "\"challenge\"") != NULL) {
        const char *v = strstr(text, "\"cookie\":\"");
        if (v != NULL) {
            v += 10;
            size_t n = strcspn(v, "\"");
            if (n < sizeof c->cookie) {
                memcpy(c->cookie, v, n);
                c->cookie[n] = '\0';
                lat_subscribe(c, o, load_now_ns());
            }
        }
    } else if (strstr(text, "\"subscribed\"") != NULL) {
        c->subscribed = true;
    }
}

/* Reads the subscriber socket until deadline; returns the arrival time of a frame holding z, or
 * 0 if none came. */
static uint64_t lat_wait(lat_conn *c, const lat_opts *o, double z, uint64_t deadline)
{
    static char buf[LOAD_DGRAM_MAX + 1];
    for (;;) {
        uint64_t now = load_now_ns();
        if (now >= deadline) {
            return 0;
        }
        struct pollfd pfd = {.fd = c->rx, .events = POLLIN};
        int wait_ms = (int)((deadline - now) / 1000000) + 1;
        if (poll(&pfd, 1, wait_ms) <= 0) {
            continue;
        }
        ssize_t n = recv(c->rx, buf, LOAD_DGRAM_MAX, MSG_DONTWAIT);
        uint64_t at = load_now_ns();
        if (n <= 0) {
            continue;
        }
        buf[n] = '\0';
        double got;
        if (lat_find_z(buf, o->name, &got)) {
            if (fabs(got - z) < 1e-7) {
                return at;
            }
        } else if (!o->bare) {
            lat_control(c, o, buf);
        }
    }
}

static int lat_open(lat_conn *c, const lat_opts *o)
{
    memset(c, 0, sizeof *c);
    c->tx = load_udp_socket(0);
    c->rx = load_udp_socket(0);
    if (c->tx < 0 || c->rx < 0) {
        return -1;
    }
    if (o->bare) {
        c->daemon.sin_family = AF_INET;
        c->daemon.sin_port = htons(load_local_port(c->rx));
        c->daemon.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        c->subscribed = true;
        return 0;
    }
    if (load_parse_addr(o->to, &c->daemon) != 0 ||
        load_parse_addr(o->watch != NULL ? o->watch : o->to, &c->watch) != 0) {
        return -1;
    }
    /* Handshake: subscribe, answer the challenge, wait for the confirmation (2 s at most). */
    uint64_t deadline = load_now_ns() + 2000000000ull;
    lat_subscribe(c, o, load_now_ns());
    while (!c->subscribed && load_now_ns() < deadline) {
        (void)lat_wait(c, o, 1e9, load_now_ns() + 100000000ull);
        if (!c->subscribed && load_now_ns() - c->renewed > 500000000ull) {
            lat_subscribe(c, o, load_now_ns());
        }
    }
    if (!c->subscribed) {
        fprintf(stderr, "orient-load latency: no subscription confirmed\n");
        return -1;
    }
    return 0;
}

static int lat_cmp(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

static double lat_pct(const uint64_t *s, size_t n, double p)
{
    size_t i = (size_t)ceil(p * (double)n) - 1;
    return n ? (double)s[i < n ? i : n - 1] / 1e3 : 0.0;
}

static int lat_run(lat_conn *c, const lat_opts *o)
{
    uint64_t *samples = malloc(sizeof *samples * (size_t)o->count);
    if (samples == NULL) {
        return -1;
    }
    load_rng rng = {.state = o->seed * 0x9E3779B97F4A7C15ULL | 1};
    size_t n = 0;
    long lost = 0;
    uint64_t end = load_now_ns() + (uint64_t)(o->seconds * 1e9);
    for (long k = 0; k < o->count && load_now_ns() < end; k++) {
        double angle = LAT_STEP_RAD * (double)(1 + k % LAT_DISTINCT);
        double z = sin(angle / 2);
        char text[256];
        int len = snprintf(text, sizeof text,
                           "{\"op\":\"set\",\"name\":\"%s\",\"q\":[%.17g,0,0,%.17g],"
                           "\"mode\":\"snap\"}",
                           o->name, cos(angle / 2), z);
        uint64_t t0 = load_now_ns();
        lat_send(c->tx, &c->daemon, text, (size_t)len);
        uint64_t t1 = lat_wait(c, o, z, t0 + (uint64_t)(o->timeout_ms * 1e6));
        if (t1 == 0) {
            lost++;
        } else {
            samples[n++] = t1 - t0;
        }
        if (!o->bare && load_now_ns() - c->renewed > 3000000000ull) {
            lat_subscribe(c, o, load_now_ns());
        }
        load_sleep_until(load_now_ns() + (uint64_t)(load_rng_unit(&rng) * o->period_ms * 1e6));
    }
    qsort(samples, n, sizeof *samples, lat_cmp);
    double sum = 0;
    for (size_t i = 0; i < n; i++) {
        sum += (double)samples[i] / 1e3;
    }
    printf("samples=%zu lost=%ld p50_us=%.1f p99_us=%.1f max_us=%.1f mean_us=%.1f\n", n, lost,
           lat_pct(samples, n, 0.50), lat_pct(samples, n, 0.99),
           n ? (double)samples[n - 1] / 1e3 : 0, n ? sum / (double)n : 0);
    fflush(stdout);
    free(samples);
    return 0;
}

int load_latency_main(int argc, char **argv)
{
    lat_opts o;
    if (lat_parse(argc, argv, &o) != 0) {
        return 2;
    }
    lat_conn c;
    int rc = lat_open(&c, &o) == 0 && lat_run(&c, &o) == 0 ? 0 : 1;
    if (c.tx >= 0) {
        close(c.tx);
    }
    if (c.rx >= 0) {
        close(c.rx);
    }
    return rc;
}
