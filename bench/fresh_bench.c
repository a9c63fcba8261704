/* bench/fresh_bench.c: orient-fresh-bench, the freshness of every value subscribers receive,
 * from orientd and from Redis pub/sub measured the same way (bench/run measure 13).
 *
 *   orient-fresh-bench orientd|redis --to HOST:PORT [--rate N] [--seconds S] [--objects N]
 *                      [--subscribers K]
 *
 * One publisher sends N updates a second over `objects` names, round robin. Each orientation
 * is a turn about z whose angle encodes the send time (the nanoseconds within the second, as an
 * angle in [0, pi)), so a subscriber reads the age of what it got from the value itself, the
 * same way for both systems. K subscribers, each on a thread and socket of its own, record the
 * age of every value they receive, counting a repeated value of an object once. To orientd:
 * JSON sets over UDP, frames from UDP subscriptions (the cookie handshake, renewed). To Redis:
 * PUBLISH over one connection, PSUBSCRIBE per subscriber (RESP, written here: three commands).
 * Prints: samples= p50_us= p99_us= max_us= bytes_per_sub_s= sent= seconds=
 */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <math.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "msg.h"

#define FB_MAX_SUBS    64
#define FB_MAX_OBJECTS 100000
#define FB_BUF         (1 << 20)

struct fb_opts {
    bool redis;
    struct sockaddr_in to;
    double rate, seconds;
    int objects, subscribers;
};

struct fb_sub {
    const struct fb_opts *o;
    int fd;
    pthread_t thread;
    uint64_t *ages; /* ns */
    size_t n, cap;
    uint64_t bytes;
    double *last; /* per object: the last z seen, to count a repeat once */
    char cookie[128];
};

static atomic_bool fb_running = true;

static uint64_t fb_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts); /* both ends in this process: any clock would do */
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

/* The send time within its second, as the orientation (w, z) of a turn about z. */
static void fb_encode(uint64_t t, double *w, double *z)
{
    double a = (double)(t % 1000000000u) / 1e9 * M_PI;
    *w = cos(a / 2);
    *z = sin(a / 2);
}

/* The age of a value sent at the time (w, z) encodes, received at now (ages below 1 s). */
static uint64_t fb_age(double w, double z, uint64_t now)
{
    double a = 2 * atan2(z, w);
    uint64_t sent = (uint64_t)llround(a / M_PI * 1e9) % 1000000000u;
    uint64_t got = now % 1000000000u;
    return (got + 1000000000u - sent) % 1000000000u;
}

static void fb_record(struct fb_sub *s, int obj, double w, double z, uint64_t now)
{
    if (obj < 0 || obj >= s->o->objects || s->last[obj] == z)
        return; /* a repeat (a keyframe, a renewal's full frame): counted once */
    s->last[obj] = z;
    if (s->n == s->cap) {
        size_t cap = s->cap ? 2 * s->cap : 65536;
        uint64_t *a = realloc(s->ages, cap * sizeof *a);
        if (a == NULL)
            return;
        s->ages = a;
        s->cap = cap;
    }
    s->ages[s->n++] = fb_age(w, z, now);
}

/* ---- orientd ------------------------------------------------------------------------- */

static void fb_od_subscribe(struct fb_sub *s)
{
    char text[256];
    int n = snprintf(text, sizeof text, "{\"op\":\"subscribe\",\"filter\":[\"f/*\"]%s%s%s}",
                     s->cookie[0] ? ",\"cookie\":\"" : "", s->cookie, s->cookie[0] ? "\"" : "");
    size_t len = s->cookie[0] ? (size_t)n : msg_pad(text, (size_t)n, sizeof text, MSG_PAD_MIN);
    (void)sendto(s->fd, text, len, 0, (const struct sockaddr *)&s->o->to, sizeof s->o->to);
}

/* Every entry of a frame: "name":"f/NNNN" ... "q":[w,x,y,z]. */
static void fb_od_frame(struct fb_sub *s, const char *buf, uint64_t now)
{
    for (const char *p = strstr(buf, "\"name\":\"f/"); p != NULL;
         p = strstr(p + 1, "\"name\":\"f/")) {
        int obj = atoi(p + 10);
        const char *q = strstr(p, "\"q\":[");
        if (q == NULL)
            return;
        char *end;
        double w = strtod(q + 5, &end), x = strtod(end + 1, &end), y = strtod(end + 1, &end);
        double z = strtod(end + 1, &end);
        (void)x;
        (void)y;
        fb_record(s, obj, w, z, now);
    }
}

static void *fb_od_run(void *arg)
{
    struct fb_sub *s = arg;
    char *buf = malloc(65536 + 1);
    uint64_t renewed = 0;
    while (buf != NULL && atomic_load(&fb_running)) {
        uint64_t now = fb_now_ns();
        if (now - renewed > 2000000000u) {
            fb_od_subscribe(s);
            renewed = now;
        }
        struct pollfd pfd = {.fd = s->fd, .events = POLLIN};
        if (poll(&pfd, 1, 100) <= 0)
            continue;
        ssize_t n = recv(s->fd, buf, 65536, 0);
        now = fb_now_ns();
        if (n <= 0)
            continue;
        buf[n] = '\0';
        s->bytes += (uint64_t)n;
        if (strstr(buf, "\"op\":\"state\"") != NULL) {
            fb_od_frame(s, buf, now);
        } else if (strstr(buf, "\"challenge\"") != NULL) {
            const char *v = strstr(buf, "\"cookie\":\"");
            size_t len = v != NULL ? strcspn(v + 10, "\"") : 0;
            if (v != NULL && len < sizeof s->cookie) {
                memcpy(s->cookie, v + 10, len);
                s->cookie[len] = '\0';
                fb_od_subscribe(s);
            }
        }
    }
    free(buf);
    return NULL;
}

static int fb_od_publish(int fd, const struct fb_opts *o, int obj, uint64_t t)
{
    double w, z;
    fb_encode(t, &w, &z);
    char text[160];
    int n =
        snprintf(text, sizeof text,
                 "{\"op\":\"set\",\"name\":\"f/%04d\",\"q\":[%.17g,0,0,%.17g],\"mode\":\"snap\"}",
                 obj, w, z);
    return sendto(fd, text, (size_t)n, 0, (const struct sockaddr *)&o->to, sizeof o->to) == n ? 0
                                                                                              : -1;
}

/* ---- Redis --------------------------------------------------------------------------- */

static int fb_tcp(const struct fb_opts *o)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0), one = 1;
    if (fd < 0 || connect(fd, (const struct sockaddr *)&o->to, sizeof o->to) != 0) {
        if (fd >= 0)
            close(fd);
        return -1;
    }
    (void)setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    return fd;
}

/* pmessage arrays (*4, then "pmessage", the pattern, the channel f/NNNN and the payload "w z",
 * each as $len and the bytes). Returns the bytes consumed. */
static size_t fb_redis_parse(struct fb_sub *s, const char *b, size_t len, uint64_t now)
{
    size_t used = 0;
    for (;;) {
        const char *p = b + used, *end = b + len;
        if (p >= end || *p != '*')
            return used;
        const char *fields[4];
        size_t flen[4];
        int nf = 0;
        const char *q = memchr(p, '\n', (size_t)(end - p));
        int count = atoi(p + 1);
        while (q != NULL && nf < count && nf < 4) {
            p = q + 1;
            if (p < end && *p == ':') { /* an integer (a subscription count): a line */
                q = memchr(p, '\n', (size_t)(end - p));
                fields[nf] = p;
                flen[nf++] = 0;
                continue;
            }
            if (p >= end || *p != '$')
                return used;
            size_t l = (size_t)atol(p + 1);
            q = memchr(p, '\n', (size_t)(end - p));
            if (q == NULL || (size_t)(end - q - 1) < l + 2)
                return used;
            fields[nf] = q + 1;
            flen[nf++] = l;
            q = q + 1 + l + 1; /* past "\r\n": q at '\n' */
        }
        if (q == NULL || nf < count)
            return used;
        used = (size_t)(q + 1 - b);
        if (count == 4 && flen[0] == 8 && memcmp(fields[0], "pmessage", 8) == 0 && flen[2] > 2) {
            char tmp[64];
            size_t l = flen[3] < sizeof tmp - 1 ? flen[3] : sizeof tmp - 1;
            memcpy(tmp, fields[3], l);
            tmp[l] = '\0';
            char *e;
            double w = strtod(tmp, &e), z = strtod(e, NULL);
            fb_record(s, atoi(fields[2] + 2), w, z, now);
        }
    }
}

static void *fb_redis_run(void *arg)
{
    struct fb_sub *s = arg;
    char *buf = malloc(FB_BUF);
    size_t have = 0;
    static const char cmd[] = "*2\r\n$10\r\nPSUBSCRIBE\r\n$3\r\nf/*\r\n";
    if (buf == NULL || write(s->fd, cmd, sizeof cmd - 1) != (ssize_t)(sizeof cmd - 1)) {
        free(buf);
        return NULL;
    }
    while (atomic_load(&fb_running)) {
        struct pollfd pfd = {.fd = s->fd, .events = POLLIN};
        if (poll(&pfd, 1, 100) <= 0)
            continue;
        ssize_t n = recv(s->fd, buf + have, FB_BUF - have, 0);
        uint64_t now = fb_now_ns();
        if (n <= 0)
            break;
        s->bytes += (uint64_t)n;
        have += (size_t)n;
        size_t used = fb_redis_parse(s, buf, have, now);
        memmove(buf, buf + used, have - used);
        have -= used;
    }
    free(buf);
    return NULL;
}

static int fb_redis_publish(int fd, int obj, uint64_t t)
{
    double w, z;
    fb_encode(t, &w, &z);
    char payload[64], text[160];
    int pl = snprintf(payload, sizeof payload, "%.17g %.17g", w, z);
    int n = snprintf(text, sizeof text, "*3\r\n$7\r\nPUBLISH\r\n$6\r\nf/%04d\r\n$%d\r\n%s\r\n", obj,
                     pl, payload);
    if (write(fd, text, (size_t)n) != n)
        return -1;
    char sink[4096]; /* the replies (subscriber counts): read and dropped */
    while (recv(fd, sink, sizeof sink, MSG_DONTWAIT) > 0) {
    }
    return 0;
}

/* ---- The run ------------------------------------------------------------------------- */

static int fb_parse(int argc, char **argv, struct fb_opts *o)
{
    *o = (struct fb_opts){.rate = 10000, .seconds = 5, .objects = 1000, .subscribers = 8};
    if (argc < 2 || (strcmp(argv[1], "orientd") != 0 && strcmp(argv[1], "redis") != 0))
        return -1;
    o->redis = strcmp(argv[1], "redis") == 0;
    bool to = false;
    for (int i = 2; i + 1 < argc; i += 2) {
        if (strcmp(argv[i], "--to") == 0) {
            char host[64];
            int port;
            if (sscanf(argv[i + 1], "%63[^:]:%d", host, &port) != 2)
                return -1;
            o->to.sin_family = AF_INET;
            o->to.sin_port = htons((uint16_t)port);
            to = inet_pton(AF_INET, host, &o->to.sin_addr) == 1;
        } else if (strcmp(argv[i], "--rate") == 0) {
            o->rate = atof(argv[i + 1]);
        } else if (strcmp(argv[i], "--seconds") == 0) {
            o->seconds = atof(argv[i + 1]);
        } else if (strcmp(argv[i], "--objects") == 0) {
            o->objects = atoi(argv[i + 1]);
        } else if (strcmp(argv[i], "--subscribers") == 0) {
            o->subscribers = atoi(argv[i + 1]);
        } else {
            return -1;
        }
    }
    return to && o->rate > 0 && o->seconds > 0 && o->objects > 0 && o->objects <= FB_MAX_OBJECTS &&
                   o->subscribers > 0 && o->subscribers <= FB_MAX_SUBS
               ? 0
               : -1;
}

static int fb_cmp(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

static int fb_open_subs(const struct fb_opts *o, struct fb_sub *subs)
{
    for (int k = 0; k < o->subscribers; k++) {
        struct fb_sub *s = &subs[k];
        *s = (struct fb_sub){.o = o};
        s->last = calloc((size_t)o->objects, sizeof *s->last);
        s->fd = o->redis ? fb_tcp(o) : socket(AF_INET, SOCK_DGRAM, 0);
        int big = 4 << 20;
        if (s->last == NULL || s->fd < 0)
            return -1;
        (void)setsockopt(s->fd, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);
        if (pthread_create(&s->thread, NULL, o->redis ? fb_redis_run : fb_od_run, s) != 0)
            return -1;
    }
    return 0;
}

/* Publishes at o->rate for o->seconds; returns how many were sent. */
static long fb_publish(const struct fb_opts *o)
{
    int fd = o->redis ? fb_tcp(o) : socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0)
        return -1;
    struct timespec pause = {0, 300000000}; /* the subscriptions settle first */
    nanosleep(&pause, NULL);
    uint64_t start = fb_now_ns(), end = start + (uint64_t)(o->seconds * 1e9);
    double gap = 1e9 / o->rate;
    long sent = 0;
    for (uint64_t now = start; now < end; now = fb_now_ns()) {
        long due = (long)((double)(now - start) / gap);
        for (; sent <= due; sent++) {
            int obj = (int)(sent % o->objects);
            if ((o->redis ? fb_redis_publish(fd, obj, fb_now_ns())
                          : fb_od_publish(fd, o, obj, fb_now_ns())) != 0)
                break;
        }
        struct timespec nap = {0, 20000};
        nanosleep(&nap, NULL);
    }
    close(fd);
    return sent;
}

int main(int argc, char **argv)
{
    struct fb_opts o;
    static struct fb_sub subs[FB_MAX_SUBS];
    if (fb_parse(argc, argv, &o) != 0) {
        fprintf(stderr, "usage: orient-fresh-bench orientd|redis --to HOST:PORT [--rate N] "
                        "[--seconds S] [--objects N] [--subscribers K]\n");
        return 2;
    }
    if (fb_open_subs(&o, subs) != 0) {
        fprintf(stderr, "orient-fresh-bench: cannot open the subscribers\n");
        return 1;
    }
    uint64_t t0 = fb_now_ns();
    long sent = fb_publish(&o);
    struct timespec drain = {0, 200000000};
    nanosleep(&drain, NULL);
    atomic_store(&fb_running, false);
    double secs = (double)(fb_now_ns() - t0) / 1e9;
    size_t total = 0;
    uint64_t bytes = 0;
    for (int k = 0; k < o.subscribers; k++) {
        pthread_join(subs[k].thread, NULL);
        total += subs[k].n;
        bytes += subs[k].bytes;
    }
    uint64_t *all = malloc((total ? total : 1) * sizeof *all);
    if (all == NULL)
        return 1;
    size_t n = 0;
    for (int k = 0; k < o.subscribers; k++) {
        memcpy(all + n, subs[k].ages, subs[k].n * sizeof *all);
        n += subs[k].n;
        free(subs[k].ages);
        free(subs[k].last);
        close(subs[k].fd);
    }
    qsort(all, n, sizeof *all, fb_cmp);
    printf("samples=%zu p50_us=%.1f p99_us=%.1f max_us=%.1f bytes_per_sub_s=%.0f sent=%ld "
           "seconds=%.3f\n",
           n, n ? (double)all[n / 2] / 1e3 : 0,
           n ? (double)all[(size_t)((double)n * 0.99)] / 1e3 : 0, n ? (double)all[n - 1] / 1e3 : 0,
           (double)bytes / o.subscribers / secs, sent, secs);
    free(all);
    return sent < 0 ? 1 : 0;
}
