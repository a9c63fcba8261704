/* daemon/source.c: the per-source-address table (see source.h for the contract).
 *
 * The daemon's hash table keyed by the address's canonical bytes, an LRU list by last datagram,
 * and entry recycling: once max_sources entries exist, a new address takes over the least recently
 * seen entry in place, so a flood of spoofed addresses costs no memory beyond max_sources. */
#include "source.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <uv.h>

static bool addr_equal(const struct htab_node *n, const void *key)
{
    return netaddr_key_equal(&htab_data(n, struct source, node)->addr, key);
}

void source_table_set_rate(struct source_table *t, double rate)
{
    if (!isfinite(rate))
        return;
    t->rate = rate > 0 ? rate : 0;
    t->burst = rate > 1 ? rate : 1;
}

int source_table_init(struct source_table *t, uint32_t max_sources, double rate)
{
    memset(t, 0, sizeof *t);
    queue_init(&t->lru);
    if (max_sources == 0 || !isfinite(rate))
        return UV_EINVAL;
    int rc = htab_init(&t->index, SOURCE_INDEX_MIN);
    if (rc != 0)
        return rc;
    t->max_sources = max_sources;
    t->rate = rate > 0 ? rate : 0;
    t->burst = rate > 1 ? rate : 1;
    return 0;
}

void source_table_close(struct source_table *t)
{
    if (t == NULL || t->index.size[0] == 0)
        return;
    for (struct queue *q = queue_head(&t->lru), *next; q != &t->lru; q = next) {
        next = queue_next(q); /* before the free; the list goes with the table */
        free(queue_data(q, struct source, lru));
    }
    htab_close(&t->index);
    memset(t, 0, sizeof *t);
    queue_init(&t->lru);
}

/* A fresh entry: the least recently seen one when the table is full, else a new allocation. */
static struct source *take_entry(struct source_table *t)
{
    if (htab_count(&t->index) >= t->max_sources) {
        struct source *victim = queue_data(queue_head(&t->lru), struct source, lru);
        queue_remove(&victim->lru);
        htab_remove(&t->index, &victim->node);
        return victim;
    }
    return malloc(sizeof(struct source));
}

static void fill_new(const struct source_table *t, struct source *s, const struct netaddr_key *a,
                     uint64_t key, double now)
{
    memset(s, 0, sizeof *s);
    s->addr = *a;
    s->key = key;
    s->node.hash = key;
    queue_init(&s->lru);
    s->tokens = t->burst;
    s->refilled = now;
    s->work = SOURCE_WORK_STEPS_PER_S;
    s->work_refilled = now;
    s->rate_error_sent = -INFINITY;
    clock_init(&s->clock);
    cookie_memo_init(&s->cookie);
}

struct source *source_lookup_or_add(struct source_table *t, const struct netaddr *a, double now)
{
    if (t->index.size[0] == 0)
        return NULL;
    uint64_t h = htab_hash(&t->index, a->key.b, sizeof a->key.b);
    struct htab_node *n = htab_find(&t->index, h, addr_equal, &a->key);
    if (n != NULL) {
        struct source *s = htab_data(n, struct source, node);
        queue_remove(&s->lru);
        queue_insert_tail(&t->lru, &s->lru);
        return s;
    }
    struct source *s = take_entry(t);
    if (s == NULL)
        return NULL;
    fill_new(t, s, &a->key, h, now);
    htab_insert(&t->index, &s->node);
    queue_insert_tail(&t->lru, &s->lru);
    return s;
}

uint32_t source_count(const struct source_table *t)
{
    return htab_count(&t->index);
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

bool source_take_work(struct source *src, double steps, double now)
{
    double elapsed = now - src->work_refilled;
    if (elapsed > 0) {
        src->work = fmin(SOURCE_WORK_STEPS_PER_S, src->work + elapsed * SOURCE_WORK_STEPS_PER_S);
        src->work_refilled = now;
    }
    if (!(steps <= src->work))
        return false;
    src->work -= steps;
    return true;
}

bool source_may_send_rate_error(struct source *src, double now)
{
    if (!(now - src->rate_error_sent >= 1.0))
        return false;
    src->rate_error_sent = now;
    return true;
}
