/* bench/scale_bench.c: orient-scale-bench, how the tick's own work (smoothing, encoding, the
 * fan-out loop) and the memory grow with objects, subscribers and distinct filters, apart from
 * the kernel's send: the state and the tick of the daemon (orientd_state) driven on a synthetic
 * clock, with a frame sink that only counts. bench/run measure 12 fits the curves.
 *
 *   orient-scale-bench --objects N --subscribers S --groups G [--ticks T]
 *
 * N objects named g<k>/o<i> (k = i mod G) all move for the whole run (follow, tau one hour,
 * a random target each); S subscribers at fake addresses, subscriber j on the filter "g<j mod
 * G>/" + "*", held (never expire). Times T ticks at 60 Hz after a warm-up and prints
 *   tick_ns_p50= tick_ns_p99= per_object_ns= datagrams_per_tick= bytes_per_tick=
 *   rss_objects= rss_subscribers= (bytes added by the objects, then by the subscribers)
 */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "bench_clock.h"
#include "config.h"
#include "handle.h"
#include "state.h"
#include "tick.h"

#define SB_WARMUP 5
#define SB_HZ     60.0

struct sb_opts {
    long objects, subscribers, groups, ticks;
};

struct sb_count {
    uint64_t datagrams, bytes;
};

static long sb_rss(void)
{
    long pages = 0, resident = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (f != NULL) {
        if (fscanf(f, "%ld %ld", &pages, &resident) != 2)
            resident = 0;
        fclose(f);
    }
    return resident * sysconf(_SC_PAGESIZE);
}

static void sb_frame(void *ctx, const struct netaddr *to, const char *buf, size_t len)
{
    (void)to;
    (void)buf;
    struct sb_count *c = ctx;
    c->datagrams++;
    c->bytes += len;
}

static void sb_flush(void *ctx)
{
    (void)ctx;
}

static void sb_reply(const struct reply_sink *sink, const struct netaddr *to, size_t len)
{
    (void)sink;
    (void)to;
    (void)len;
}

/* A fake peer address: 10.x.y.z, port 1000 + i % 50000. */
static struct netaddr sb_addr(long i)
{
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)(1000 + i % 50000))};
    a.sin_addr.s_addr = htonl(0x0a000000u | (uint32_t)(i / 50000 + 1));
    struct netaddr n;
    (void)netaddr_set(&n, (const struct sockaddr *)&a);
    return n;
}

static int sb_parse(int argc, char **argv, struct sb_opts *o)
{
    *o = (struct sb_opts){.objects = 1000, .subscribers = 1, .groups = 1, .ticks = 60};
    for (int i = 1; i + 1 < argc; i += 2) {
        long v = atol(argv[i + 1]);
        if (strcmp(argv[i], "--objects") == 0)
            o->objects = v;
        else if (strcmp(argv[i], "--subscribers") == 0)
            o->subscribers = v;
        else if (strcmp(argv[i], "--groups") == 0)
            o->groups = v;
        else if (strcmp(argv[i], "--ticks") == 0)
            o->ticks = v;
        else
            return -1;
    }
    return o->objects > 0 && o->subscribers > 0 && o->groups > 0 && o->ticks > 0 ? 0 : -1;
}

static void sb_request(struct state *st, const struct reply_sink *sink, long from, const char *text,
                       double now)
{
    struct netaddr a = sb_addr(from);
    handle_datagram(st, sink, &a, text, strlen(text), now);
}

/* Two rounds of sets: a new object starts at its target, the second gives it one to move to. */
static void sb_load(struct state *st, const struct reply_sink *sink, const struct sb_opts *o)
{
    unsigned long long seed = 7;
    char buf[256];
    for (long i = 0; i < 2 * o->objects; i++) {
        double q[4], len = 0;
        for (int k = 0; k < 4; k++) {
            seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
            q[k] = (double)(seed >> 11) / 9007199254740992.0 - 0.5;
            len += q[k] * q[k];
        }
        len = sqrt(len);
        snprintf(buf, sizeof buf,
                 "{\"op\":\"set\",\"name\":\"g%ld/o%ld\",\"q\":[%.17g,%.17g,%.17g,%.17g]}",
                 i % o->objects % o->groups, i % o->objects, q[0] / len, q[1] / len, q[2] / len,
                 q[3] / len);
        sb_request(st, sink, 0, buf, 0.0);
    }
}

static void sb_subscribe(struct state *st, const struct reply_sink *sink, const struct sb_opts *o)
{
    char buf[128];
    for (long j = 0; j < o->subscribers; j++) {
        snprintf(buf, sizeof buf, "{\"op\":\"subscribe\",\"filter\":[\"g%ld/*\"],\"hz\":60}",
                 j % o->groups);
        sb_request(st, sink, 1 + j, buf, 0.0);
    }
}

/* Whether every group has classified every object (new groups do so a slice per tick). */
static bool sb_ready(struct state *st)
{
    for (struct sub_group *g = sub_group_first(&st->subs); g != NULL;
         g = sub_group_next(&st->subs, g))
        if (!sub_group_ready(g))
            return false;
    return true;
}

static int sb_cmp(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

int main(int argc, char **argv)
{
    struct sb_opts o;
    if (sb_parse(argc, argv, &o) != 0) {
        fprintf(stderr, "usage: orient-scale-bench --objects N --subscribers S --groups G "
                        "[--ticks T]\n");
        return 2;
    }
    struct config cfg;
    config_defaults(&cfg);
    cfg.rate_limit = 0;
    cfg.max_objects = (uint32_t)o.objects;
    cfg.max_subscribers = (uint32_t)o.subscribers;
    cfg.smoothing_ms = 3600e3; /* follow toward the target for an hour: every object moves */
    cfg.log_level = LOG_WARN;
    static struct state st;
    static struct tick_arena arena;
    static char reply[MSG_DATAGRAM_MAX];
    struct sb_count count = {0};
    long rss0 = sb_rss();
    if (state_init(&st, &cfg, stderr, 0) != 0 || tick_arena_init(&arena, cfg.payload_size) != 0)
        return 1;
    struct reply_sink sink = {reply, sizeof reply, true, sb_reply, NULL, true};
    struct frame_sink frames = {sb_frame, sb_flush, &count, NULL};
    sb_load(&st, &sink, &o);
    long rss1 = sb_rss();
    sb_subscribe(&st, &sink, &o);
    long rss2 = sb_rss();
    uint64_t *ns = calloc((size_t)o.ticks, sizeof *ns);
    if (ns == NULL)
        return 1;
    double now = 0, dt = 1.0 / SB_HZ;
    long classifying = 0; /* ticks until every group is ready: not timed */
    for (; !sb_ready(&st) && classifying < 1000000; classifying++) {
        now += dt;
        tick_run(&st, &arena, &frames, now, dt);
    }
    for (long t = 0; t < SB_WARMUP + o.ticks; t++) {
        now += dt;
        if (t == SB_WARMUP)
            count = (struct sb_count){0};
        uint64_t t0 = bench_now_ns();
        tick_run(&st, &arena, &frames, now, dt);
        if (t >= SB_WARMUP)
            ns[t - SB_WARMUP] = bench_now_ns() - t0;
    }
    qsort(ns, (size_t)o.ticks, sizeof *ns, sb_cmp);
    double p50 = (double)ns[o.ticks / 2], p99 = (double)ns[(size_t)((double)o.ticks * 0.99)];
    printf("tick_ns_p50=%.0f tick_ns_p99=%.0f per_object_ns=%.1f datagrams_per_tick=%.1f "
           "bytes_per_tick=%.0f rss_objects=%ld rss_subscribers=%ld moving=%u "
           "classifying_ticks=%ld\n",
           p50, p99, p50 / (double)o.objects, (double)count.datagrams / (double)o.ticks,
           (double)count.bytes / (double)o.ticks, rss1 - rss0, rss2 - rss1,
           store_moving_count(&st.store), classifying);
    free(ns);
    tick_arena_close(&arena);
    state_close(&st);
    return 0;
}
