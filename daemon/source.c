/* daemon/source.c: the per-source-address table (see source.h for the contract).
 *
 * Chained hash index keyed by the exact address bytes, an LRU list by last datagram, and entry
 * recycling: once max_sources entries exist, a new address takes over the least recently seen
 * entry in place, so a flood of spoofed addresses costs no memory beyond max_sources. */
#include "source.h"

#include <math.h>
#include <netinet/in.h>
#include <sodium.h>
#include <stdlib.h>
#include <string.h>

bool source_addr_from_sockaddr(const struct sockaddr *sa, struct source_addr *out)
{
    memset(out, 0, sizeof *out);
    if (sa == NULL)
        return false;
    if (sa->sa_family == AF_INET) {
        const struct sockaddr_in *in = (const struct sockaddr_in *)sa;
        out->family = AF_INET;
        out->port = in->sin_port;
        memcpy(out->addr, &in->sin_addr, sizeof in->sin_addr);
        return true;
    }
    if (sa->sa_family == AF_INET6) {
        const struct sockaddr_in6 *in6 = (const struct sockaddr_in6 *)sa;
        out->family = AF_INET6;
        out->port = in6->sin6_port;
        out->scope = in6->sin6_scope_id;
        memcpy(out->addr, &in6->sin6_addr, sizeof in6->sin6_addr);
        return true;
    }
    return false;
}

/* The keyed hash of an address; never 0, because 0 is store_seq_accept's empty slot. */
static uint64_t addr_hash(const struct source_table *t, const struct source_addr *a)
{
    unsigned char out[crypto_shorthash_BYTES];
    uint64_t h;

    crypto_shorthash(out, (const unsigned char *)a, sizeof *a, t->key);
    memcpy(&h, out, sizeof h);
    return h ? h : 1;
}

static uint32_t bucket_of(uint64_t h, uint32_t nbuckets)
{
    return (uint32_t)(h & (uint64_t)(nbuckets - 1));
}

int source_table_init(struct source_table *t, uint32_t max_sources, double rate)
{
    memset(t, 0, sizeof *t);
    if (max_sources == 0 || !isfinite(rate) || sodium_init() < 0)
        return -1;
    t->buckets = calloc(SOURCE_INDEX_MIN, sizeof *t->buckets);
    if (t->buckets == NULL)
        return -1;
    t->nbuckets = SOURCE_INDEX_MIN;
    t->max_sources = max_sources;
    t->rate = rate > 0 ? rate : 0;
    t->burst = rate > 1 ? rate : 1;
    randombytes_buf(t->key, sizeof t->key);
    return 0;
}

void source_table_close(struct source_table *t)
{
    if (t == NULL)
        return;
    while (t->lru_oldest != NULL) {
        struct source *s = t->lru_oldest;
        t->lru_oldest = s->lru_next;
        free(s);
    }
    free(t->buckets);
    sodium_memzero(t->key, sizeof t->key);
    memset(t, 0, sizeof *t);
}

static void lru_unlink(struct source_table *t, struct source *s)
{
    if (s->lru_prev)
        s->lru_prev->lru_next = s->lru_next;
    else
        t->lru_oldest = s->lru_next;
    if (s->lru_next)
        s->lru_next->lru_prev = s->lru_prev;
    else
        t->lru_newest = s->lru_prev;
    s->lru_prev = s->lru_next = NULL;
}

static void lru_append(struct source_table *t, struct source *s)
{
    s->lru_prev = t->lru_newest;
    s->lru_next = NULL;
    if (t->lru_newest)
        t->lru_newest->lru_next = s;
    else
        t->lru_oldest = s;
    t->lru_newest = s;
}

static void index_unlink(struct source_table *t, struct source *s)
{
    struct source **p = &t->buckets[bucket_of(s->key, t->nbuckets)];
    while (*p != s)
        p = &(*p)->chain;
    *p = s->chain;
}

/* Doubles the index past a 3/4 load; a failed allocation keeps the old one (still correct). */
static void grow_index(struct source_table *t)
{
    if (t->count + 1 <= t->nbuckets / 4 * 3 || t->nbuckets > UINT32_MAX / 2)
        return;
    uint32_t n = t->nbuckets * 2;
    struct source **b = calloc(n, sizeof *b);
    if (b == NULL)
        return;
    for (struct source *s = t->lru_oldest; s != NULL; s = s->lru_next) {
        uint32_t k = bucket_of(s->key, n);
        s->chain = b[k];
        b[k] = s;
    }
    free(t->buckets);
    t->buckets = b;
    t->nbuckets = n;
}

/* A fresh entry: the least recently seen one when the table is full, else a new allocation. */
static struct source *take_entry(struct source_table *t)
{
    if (t->count >= t->max_sources) {
        struct source *victim = t->lru_oldest;
        lru_unlink(t, victim);
        index_unlink(t, victim);
        t->count--;
        return victim;
    }
    grow_index(t);
    return malloc(sizeof(struct source));
}

static void fill_new(const struct source_table *t, struct source *s, const struct source_addr *a,
                     uint64_t key, double now)
{
    memset(s, 0, sizeof *s);
    s->addr = *a;
    s->key = key;
    s->tokens = t->burst;
    s->refilled = now;
    s->rate_error_sent = -INFINITY;
    for (int i = 0; i < SOURCE_CLOCK_SLOTS; i++) {
        s->clock_sec[i] = INT64_MIN;
        s->clock_min[i] = INFINITY;
    }
}

struct source *source_lookup_or_add(struct source_table *t, const struct sockaddr *sa, double now)
{
    struct source_addr a;

    if (t->nbuckets == 0 || !source_addr_from_sockaddr(sa, &a))
        return NULL;
    uint64_t h = addr_hash(t, &a);
    for (struct source *s = t->buckets[bucket_of(h, t->nbuckets)]; s; s = s->chain) {
        if (s->key == h && memcmp(&s->addr, &a, sizeof a) == 0) {
            if (t->lru_newest != s) {
                lru_unlink(t, s);
                lru_append(t, s);
            }
            return s;
        }
    }
    struct source *s = take_entry(t);
    if (s == NULL)
        return NULL;
    fill_new(t, s, &a, h, now);
    uint32_t k = bucket_of(h, t->nbuckets);
    s->chain = t->buckets[k];
    t->buckets[k] = s;
    lru_append(t, s);
    t->count++;
    return s;
}

uint32_t source_count(const struct source_table *t)
{
    return t->count;
}

bool source_take_token(const struct source_table *t, struct source *src, double now)
{
    if (t->rate <= 0)
        return true;
    double elapsed = now - src->refilled;
    if (elapsed > 0) { /* a clock that goes back (or NaN) refills nothing */
        src->tokens += elapsed * t->rate;
        if (src->tokens > t->burst)
            src->tokens = t->burst;
        src->refilled = now;
    }
    if (src->tokens < 1.0)
        return false;
    src->tokens -= 1.0;
    return true;
}

bool source_may_send_rate_error(struct source *src, double now)
{
    if (!(now - src->rate_error_sent >= 1.0))
        return false;
    src->rate_error_sent = now;
    return true;
}

/* The one-second slot of daemon time `arrival`; false if it is beyond int64 seconds. */
static bool second_of(double arrival, int64_t *sec)
{
    double f = floor(arrival);
    if (!(f > -9.0e18 && f < 9.0e18))
        return false;
    *sec = (int64_t)f;
    return true;
}

static int slot_of(int64_t sec)
{
    return (int)(((sec % SOURCE_CLOCK_SLOTS) + SOURCE_CLOCK_SLOTS) % SOURCE_CLOCK_SLOTS);
}

void source_observe_clock(struct source *src, double sender_t, double arrival)
{
    int64_t sec;
    double d = arrival - sender_t;

    if (!isfinite(d) || !second_of(arrival, &sec))
        return;
    /* arrival - t rounds, and t + d may land an ulp after arrival. Lowering d until it does not
     * (by the excess, or by one ulp of d where that is bigger; twice at most in practice) keeps
     * t + d <= arrival exactly; rounding is monotonic, so every later t mapped with this offset
     * lands at or before its arrival too, without the clamp in source_to_daemon_time, and a
     * repeated t keeps mapping to the same time. */
    for (int k = 0; k < 4 && sender_t + d > arrival; k++)
        d = fmin(nextafter(d, -INFINITY), d - ((sender_t + d) - arrival));
    int i = slot_of(sec);
    if (src->clock_sec[i] != sec) { /* a slot left over from an older second starts afresh */
        src->clock_sec[i] = sec;
        src->clock_min[i] = d;
    } else if (d < src->clock_min[i]) {
        src->clock_min[i] = d;
    }
}

double source_to_daemon_time(const struct source *src, double sender_t, double arrival)
{
    int64_t sec;
    double best = INFINITY;

    if (!isfinite(sender_t) || !second_of(arrival, &sec))
        return arrival;
    for (int i = 0; i < SOURCE_CLOCK_SLOTS; i++) {
        int64_t s = src->clock_sec[i];
        if (s != INT64_MIN && s <= sec && s > sec - SOURCE_CLOCK_SLOTS && src->clock_min[i] < best)
            best = src->clock_min[i];
    }
    if (best == INFINITY)
        return arrival;
    double mapped = sender_t + best;
    return mapped < arrival ? mapped : arrival;
}
