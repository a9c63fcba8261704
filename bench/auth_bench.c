/* auth_bench: what authentication costs a request. The same set requests (NAMES names, seeded
 * random orientations, each carrying its address's cookie) go through handle_datagram, the
 * daemon's entry point for a datagram, three ways, each on a daemon state of its own:
 *
 *   open      no --keys (orientd as it runs on a trusted network)
 *   anonymous --keys, the requests unsigned, --anonymous write:* (the keyring's own cost)
 *   signed    --keys, each request signed with a fresh counter (key, ctr, tag: one BLAKE2b)
 *
 * and, as the reference measured in the same run, libsodium's crypto_generichash alone over the
 * same signed bytes: the least a signed request can cost on top of an open one. Each figure is the
 * median over ROUNDS rounds of the ns per datagram of a round of COUNT distinct datagrams (every
 * signed one with its own counter, so none is replayed). No sockets: replies (there are none
 * without ack) go to a sink that drops them. Output, one line:
 *   names=N count=C open_ns=.. anonymous_ns=.. signed_ns=.. hash_ns=.. signed_extra_ns=..
 * where signed_extra_ns = signed_ns - open_ns. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sodium.h>

#include "bench_clock.h"
#include "auth.h"
#include "handle.h"
#include "state.h"

#define AB_REQ_MAX 512
static const char AB_SECRET_HEX[] =
    "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";

enum ab_way { AB_OPEN, AB_ANONYMOUS, AB_SIGNED, AB_WAYS };

/* One prepared round: COUNT datagrams laid end to end. */
struct ab_batch {
    char *bytes;
    size_t *off, *len;
    size_t count;
};

static int ab_cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static void ab_drop(const struct reply_sink *sink, const struct netaddr *to, size_t len)
{
    (void)sink;
    (void)to;
    (void)len;
}

/* A daemon state for one way; its key file is written to a private temporary file and removed
 * once loaded. 0 or -1. */
static int ab_state(struct state *st, enum ab_way way)
{
    struct config cfg;
    config_defaults(&cfg);
    cfg.rate_limit = 0;
    cfg.log_level = LOG_ERROR;
    if (way != AB_OPEN) {
        snprintf(cfg.keys, sizeof cfg.keys, "/tmp/orient-auth-bench-XXXXXX");
        int fd = mkstemp(cfg.keys);
        char line[160];
        int n = snprintf(line, sizeof line, "bench %s write:* read:*\n", AB_SECRET_HEX);
        if (fd < 0 || write(fd, line, (size_t)n) != n || close(fd) != 0)
            return -1;
        snprintf(cfg.anonymous, sizeof cfg.anonymous, "write:*");
    }
    int rc = state_init(st, &cfg, NULL, 0);
    if (way != AB_OPEN)
        unlink(cfg.keys);
    return rc == 0 ? 0 : -1;
}

/* The round's datagrams for way, from address a with its cookie. */
static int ab_prepare(struct ab_batch *b, size_t count, long names, enum ab_way way,
                      const char *cookie, uint64_t *ctr, unsigned long long *seed,
                      const uint8_t secret[AUTH_SECRET_BYTES])
{
    b->bytes = malloc(count * AB_REQ_MAX);
    b->off = malloc(count * sizeof *b->off);
    b->len = malloc(count * sizeof *b->len);
    b->count = count;
    if (!b->bytes || !b->off || !b->len)
        return -1;
    for (size_t i = 0; i < count; i++) {
        char *p = b->bytes + i * AB_REQ_MAX;
        double q[4], len = 0;
        for (int k = 0; k < 4; k++) {
            *seed = *seed * 6364136223846793005ULL + 1442695040888963407ULL;
            q[k] = (double)(*seed >> 11) / 9007199254740992.0 - 0.5;
            len += q[k] * q[k];
        }
        for (int k = 0; k < 4; k++)
            q[k] /= sqrt(len);
        int n = snprintf(p, AB_REQ_MAX,
                         "{\"op\":\"set\",\"name\":\"bench/%ld\",\"q\":[%.10g,%.10g,%.10g,%.10g],"
                         "\"cookie\":\"%s\"}",
                         (long)(i % (size_t)names), q[0], q[1], q[2], q[3], cookie);
        size_t m = (size_t)n;
        if (way == AB_SIGNED && (m = auth_sign(p, m, AB_REQ_MAX, "bench", secret, ++*ctr)) == 0)
            return -1;
        b->off[i] = i * AB_REQ_MAX;
        b->len[i] = m;
    }
    return 0;
}

static void ab_free(struct ab_batch *b)
{
    free(b->bytes);
    free(b->off);
    free(b->len);
}

/* ns per datagram of handing the batch to the state, from a. */
static double ab_run(struct state *st, const struct reply_sink *sink, const struct netaddr *a,
                     const struct ab_batch *b, double *now)
{
    uint64_t t0 = bench_now_ns();
    for (size_t i = 0; i < b->count; i++) {
        *now += 1e-6;
        handle_datagram(st, sink, a, b->bytes + b->off[i], b->len[i], *now);
    }
    return (double)(bench_now_ns() - t0) / (double)b->count;
}

/* ns per datagram of the BLAKE2b of each signed datagram alone: the reference. */
static double ab_hash(const struct ab_batch *b, const uint8_t secret[AUTH_SECRET_BYTES])
{
    uint8_t tag[AUTH_TAG_BYTES];
    volatile uint8_t sum = 0; /* keeps the hashes from being optimized away */
    uint64_t t0 = bench_now_ns();
    for (size_t i = 0; i < b->count; i++) {
        struct auth_tagged t;
        const char *p = b->bytes + b->off[i];
        if (auth_find_tag(p, b->len[i], &t)) {
            auth_compute(secret, p, b->len[i], t.hex, tag);
            sum ^= tag[0];
        }
    }
    return (double)(bench_now_ns() - t0) / (double)b->count;
}

int main(int argc, char **argv)
{
    long names = argc > 1 ? strtol(argv[1], NULL, 10) : 100;
    long count = argc > 2 ? strtol(argv[2], NULL, 10) : 20000;
    long rounds = argc > 3 ? strtol(argv[3], NULL, 10) : 7;
    /* WAY: only that way runs (for callgrind, which counts the instructions of one way) */
    int only = -1;
    static const char *const way_names[AB_WAYS] = {"open", "anonymous", "signed"};
    for (int w = 0; argc > 4 && w < AB_WAYS; w++)
        only = strcmp(argv[4], way_names[w]) == 0 ? w : only;
    if (names < 1 || count < 1 || rounds < 1 || rounds > 99 || (argc > 4 && only < 0) ||
        sodium_init() < 0) {
        fprintf(stderr,
                "usage: orient-auth-bench [NAMES [COUNT [ROUNDS [open|anonymous|signed]]]]\n");
        return 2;
    }
    uint8_t secret[AUTH_SECRET_BYTES];
    auth_secret_from_hex(AB_SECRET_HEX, sizeof AB_SECRET_HEX - 1, secret);
    struct sockaddr_in in = {.sin_family = AF_INET, .sin_port = htons(40000)};
    in.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    struct netaddr a;
    netaddr_set(&a, (const struct sockaddr *)&in);
    char reply[MSG_DATAGRAM_MAX];
    struct reply_sink sink = {reply, sizeof reply, false, ab_drop, NULL, false};
    double ns[AB_WAYS + 1][99];
    static struct state st[AB_WAYS];
    double now[AB_WAYS] = {1.0, 1.0, 1.0};
    uint64_t ctr = 0;
    unsigned long long seed = 12345;
    for (int w = 0; w < AB_WAYS; w++) {
        if (ab_state(&st[w], (enum ab_way)w) != 0) {
            fprintf(stderr, "orient-auth-bench: state_init failed\n");
            return 1;
        }
    }
    for (long r = 0; r < rounds; r++) {
        for (int w = 0; w < AB_WAYS; w++) { /* interleaved, so drift hits every way alike */
            ns[w][r] = ns[AB_WAYS][r] = 0;
            if (only >= 0 && w != only)
                continue;
            char cookie[COOKIE_HEX_LEN + 1];
            cookie_make(&st[w].cookie, &a, now[w], cookie);
            struct ab_batch b;
            if (ab_prepare(&b, (size_t)count, names, (enum ab_way)w, cookie, &ctr, &seed, secret) !=
                0) {
                fprintf(stderr, "orient-auth-bench: out of memory\n");
                return 1;
            }
            ns[w][r] = ab_run(&st[w], &sink, &a, &b, &now[w]);
            if (w == AB_SIGNED)
                ns[AB_WAYS][r] = ab_hash(&b, secret);
            ab_free(&b);
        }
    }
    int checked = only >= 0 ? only : AB_SIGNED;
    uint64_t applied = st[checked].stats.updates_set, want = (uint64_t)(count * rounds);
    double med[AB_WAYS + 1];
    for (int w = 0; w <= AB_WAYS; w++) {
        qsort(ns[w], (size_t)rounds, sizeof ns[w][0], ab_cmp);
        med[w] = ns[w][rounds / 2];
    }
    printf("names=%ld count=%ld rounds=%ld open_ns=%.1f anonymous_ns=%.1f signed_ns=%.1f "
           "hash_ns=%.1f signed_extra_ns=%.1f signed_applied=%llu of=%llu\n",
           names, count, rounds, med[AB_OPEN], med[AB_ANONYMOUS], med[AB_SIGNED], med[AB_WAYS],
           med[AB_SIGNED] - med[AB_OPEN], (unsigned long long)applied, (unsigned long long)want);
    for (int w = 0; w < AB_WAYS; w++)
        state_close(&st[w]);
    return applied == want ? 0 : 1;
}
