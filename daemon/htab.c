/* daemon/htab.c: the keyed, incrementally growing hash table (see htab.h for the contract). */
#include "htab.h"

#include <sodium.h>
#include <stdlib.h>
#include <string.h>
#include <uv.h>

_Static_assert(sizeof(((struct htab *)0)->key) == crypto_shorthash_KEYBYTES,
               "the table key is SipHash's key");

int htab_init(struct htab *t, uint32_t min_buckets)
{
    memset(t, 0, sizeof *t);
    if (min_buckets > (UINT32_C(1) << 31))
        return UV_EINVAL;
    uint32_t n = HTAB_MIN_BUCKETS;
    while (n < min_buckets)
        n *= 2;
    if (sodium_init() < 0)
        return UV_EIO;
    t->tab[0] = calloc(n, sizeof *t->tab[0]);
    if (t->tab[0] == NULL)
        return UV_ENOMEM;
    t->size[0] = n;
    randombytes_buf(t->key, sizeof t->key);
    return 0;
}

void htab_close(struct htab *t)
{
    if (t == NULL)
        return;
    free(t->tab[0]);
    free(t->tab[1]);
    sodium_memzero(t->key, sizeof t->key);
    memset(t, 0, sizeof *t);
}

uint64_t htab_hash(const struct htab *t, const void *p, size_t n)
{
    unsigned char out[crypto_shorthash_BYTES];
    uint64_t h;

    crypto_shorthash(out, p, n, t->key);
    memcpy(&h, out, sizeof h);
    return h ? h : 1;
}

/* The chain that holds (or would hold) hash: the old array's bucket until it has moved. */
static struct htab_node **chain_of(const struct htab *t, uint64_t hash)
{
    uint32_t i = (uint32_t)(hash & (t->size[0] - 1));
    if (t->tab[1] != NULL && i < t->moved)
        return &t->tab[1][hash & (t->size[1] - 1)];
    return &t->tab[0][i];
}

struct htab_node *htab_find(const struct htab *t, uint64_t hash, htab_eq_fn eq, const void *key)
{
    if (t->size[0] == 0)
        return NULL;
    for (struct htab_node *n = *chain_of(t, hash); n != NULL; n = n->next) {
        if (n->hash == hash && eq(n, key))
            return n;
    }
    return NULL;
}

/* Moves up to HTAB_REHASH_STEP old buckets; the old array goes once the last has moved. */
static void grow_step(struct htab *t)
{
    uint32_t moved = 0, empty = 0;
    while (t->moved < t->size[0] && moved < HTAB_REHASH_STEP && empty < HTAB_REHASH_EMPTY_VISITS) {
        struct htab_node *n = t->tab[0][t->moved];
        t->tab[0][t->moved++] = NULL;
        if (n == NULL) {
            empty++;
            continue;
        }
        while (n != NULL) {
            struct htab_node *next = n->next;
            struct htab_node **dst = &t->tab[1][n->hash & (t->size[1] - 1)];
            n->next = *dst;
            *dst = n;
            n = next;
        }
        moved++;
    }
    if (t->moved == t->size[0]) {
        free(t->tab[0]);
        t->tab[0] = t->tab[1];
        t->size[0] = t->size[1];
        t->tab[1] = NULL;
        t->size[1] = 0;
        t->moved = 0;
    }
}

/* Starts growing once the load passes 3/4; a failed allocation tries again at the next insert. */
static void maybe_grow(struct htab *t)
{
    if (t->tab[1] != NULL) {
        grow_step(t);
        return;
    }
    if (t->count + 1 <= t->size[0] / 4 * 3 || t->size[0] > UINT32_MAX / 2)
        return;
    uint32_t n = t->size[0] * 2;
    struct htab_node **b = calloc(n, sizeof *b);
    if (b == NULL)
        return;
    t->tab[1] = b;
    t->size[1] = n;
    t->moved = 0;
    grow_step(t);
}

void htab_insert(struct htab *t, struct htab_node *node)
{
    maybe_grow(t);
    struct htab_node **c = chain_of(t, node->hash);
    node->next = *c;
    *c = node;
    t->count++;
}

void htab_remove(struct htab *t, struct htab_node *node)
{
    struct htab_node **p = chain_of(t, node->hash);
    while (*p != node)
        p = &(*p)->next;
    *p = node->next;
    node->next = NULL;
    t->count--;
    if (t->tab[1] != NULL)
        grow_step(t);
}

uint32_t htab_count(const struct htab *t)
{
    return t->count;
}

bool htab_growing(const struct htab *t)
{
    return t->tab[1] != NULL;
}
