/* bench/nats_bench.c: orient-nats-bench, NATS alone between a publisher and a subscriber: the
 * reference the federation's rows are measured against (bench/run measure 11), with messages of
 * a federation record's size on subjects shaped like the federation's.
 *
 *   orient-nats-bench latency --url URL [--seconds S] [--size B]
 *       one message at a time, published (sent at once) and awaited on a second connection;
 *       prints samples= p50_us= p99_us= max_us=
 *   orient-nats-bench throughput --url URL [--seconds S] [--size B] [--subjects N]
 *       publishes as fast as the connection takes it for S seconds, the subscriber counting;
 *       prints sent= received= seconds= rate=  (rate: messages received per second)
 */
#include <nats/nats.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_clock.h"

#define NB_MAX_SAMPLES 100000

struct nb_opts {
    const char *mode, *url;
    double seconds;
    int size, subjects;
};

static int nb_usage(void)
{
    fprintf(stderr, "usage: orient-nats-bench latency|throughput --url URL [--seconds S] "
                    "[--size BYTES] [--subjects N]\n");
    return 2;
}

static int nb_parse(int argc, char **argv, struct nb_opts *o)
{
    *o = (struct nb_opts){.seconds = 2, .size = 300, .subjects = 1000};
    if (argc < 2)
        return -1;
    o->mode = argv[1];
    for (int i = 2; i + 1 < argc; i += 2) {
        if (strcmp(argv[i], "--url") == 0)
            o->url = argv[i + 1];
        else if (strcmp(argv[i], "--seconds") == 0)
            o->seconds = atof(argv[i + 1]);
        else if (strcmp(argv[i], "--size") == 0)
            o->size = atoi(argv[i + 1]);
        else if (strcmp(argv[i], "--subjects") == 0)
            o->subjects = atoi(argv[i + 1]);
        else
            return -1;
    }
    bool ok = o->url != NULL && o->seconds > 0 && o->size > 0 && o->size <= 65536 &&
              o->subjects > 0 &&
              (strcmp(o->mode, "latency") == 0 || strcmp(o->mode, "throughput") == 0);
    return ok ? 0 : -1;
}

static natsStatus nb_connect(natsConnection **nc, const char *url, bool asap)
{
    natsOptions *opts = NULL;
    natsStatus s = natsOptions_Create(&opts);
    if (s == NATS_OK)
        s = natsOptions_SetURL(opts, url);
    if (s == NATS_OK)
        s = natsOptions_SetSendAsap(opts, asap);
    if (s == NATS_OK)
        s = natsConnection_Connect(nc, opts);
    natsOptions_Destroy(opts);
    return s;
}

static int nb_cmp(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

static natsStatus nb_latency(natsConnection *pub, natsConnection *sub, const struct nb_opts *o,
                             char *payload)
{
    natsSubscription *s = NULL;
    uint64_t *samples = malloc(sizeof *samples * NB_MAX_SAMPLES);
    natsStatus st =
        samples != NULL ? natsConnection_SubscribeSync(&s, sub, "bench.lat") : NATS_NO_MEMORY;
    if (st == NATS_OK)
        st = natsConnection_Flush(sub);
    size_t n = 0;
    uint64_t end = bench_now_ns() + (uint64_t)(o->seconds * 1e9);
    while (st == NATS_OK && n < NB_MAX_SAMPLES && bench_now_ns() < end) {
        natsMsg *m = NULL;
        uint64_t t0 = bench_now_ns();
        st = natsConnection_Publish(pub, "bench.lat", payload, o->size);
        if (st == NATS_OK)
            st = natsSubscription_NextMsg(&m, s, 1000);
        if (st == NATS_OK)
            samples[n++] = bench_now_ns() - t0;
        natsMsg_Destroy(m);
    }
    if (st == NATS_OK) {
        qsort(samples, n, sizeof *samples, nb_cmp);
        printf("samples=%zu p50_us=%.1f p99_us=%.1f max_us=%.1f\n", n,
               n ? (double)samples[n / 2] / 1e3 : 0,
               n ? (double)samples[(size_t)((double)n * 0.99)] / 1e3 : 0,
               n ? (double)samples[n - 1] / 1e3 : 0);
    }
    natsSubscription_Destroy(s);
    free(samples);
    return st;
}

static void nb_count(natsConnection *nc, natsSubscription *sub, natsMsg *msg, void *closure)
{
    (void)nc;
    (void)sub;
    natsMsg_Destroy(msg);
    __atomic_add_fetch((uint64_t *)closure, 1, __ATOMIC_RELAXED);
}

static natsStatus nb_throughput(natsConnection *pub, natsConnection *sub, const struct nb_opts *o,
                                char *payload)
{
    uint64_t received = 0, sent = 0;
    natsSubscription *s = NULL;
    natsStatus st = natsConnection_Subscribe(&s, sub, "bench.tp.>", nb_count, &received);
    if (st == NATS_OK)
        st = natsSubscription_SetPendingLimits(s, -1, -1);
    if (st == NATS_OK)
        st = natsConnection_Flush(sub);
    uint64_t t0 = bench_now_ns(), end = t0 + (uint64_t)(o->seconds * 1e9);
    char subject[64];
    while (st == NATS_OK && bench_now_ns() < end) {
        for (int k = 0; k < 256 && st == NATS_OK; k++, sent++) {
            snprintf(subject, sizeof subject, "bench.tp.obj.%d",
                     (int)(sent % (uint64_t)o->subjects));
            st = natsConnection_Publish(pub, subject, payload, o->size);
        }
    }
    if (st == NATS_OK)
        st = natsConnection_Flush(pub);
    /* what is in flight arrives within a moment; stop once the count stands still */
    uint64_t last = UINT64_MAX;
    while (st == NATS_OK && __atomic_load_n(&received, __ATOMIC_RELAXED) != last) {
        last = __atomic_load_n(&received, __ATOMIC_RELAXED);
        nats_Sleep(100);
    }
    double secs = (double)(bench_now_ns() - t0) / 1e9 - 0.1;
    if (st == NATS_OK)
        printf("sent=%llu received=%llu seconds=%.3f rate=%.0f\n", (unsigned long long)sent,
               (unsigned long long)last, secs, (double)last / secs);
    natsSubscription_Destroy(s);
    return st;
}

int main(int argc, char **argv)
{
    struct nb_opts o;
    if (nb_parse(argc, argv, &o) != 0)
        return nb_usage();
    char *payload = malloc((size_t)o.size);
    if (payload == NULL)
        return 1;
    memset(payload, 'x', (size_t)o.size);
    natsConnection *pub = NULL, *sub = NULL;
    bool latency = strcmp(o.mode, "latency") == 0;
    natsStatus s = nb_connect(&pub, o.url, latency);
    if (s == NATS_OK)
        s = nb_connect(&sub, o.url, false);
    if (s == NATS_OK)
        s = latency ? nb_latency(pub, sub, &o, payload) : nb_throughput(pub, sub, &o, payload);
    if (s != NATS_OK)
        fprintf(stderr, "orient-nats-bench: %s\n", natsStatus_GetText(s));
    natsConnection_Destroy(pub);
    natsConnection_Destroy(sub);
    free(payload);
    nats_Close();
    return s == NATS_OK ? 0 : 1;
}
