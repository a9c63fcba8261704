/* lib/objtab.c: the name-keyed object table (see objtab.h). */
#include "objtab.h"

#include "namehash.h"

#include <stdlib.h>
#include <string.h>

#define OBJTAB_MIN_CAP 64

void objtab_init(struct objtab *t, size_t size)
{
    memset(t, 0, sizeof *t);
    t->size = size;
}

static struct objtab_key *at(const struct objtab *t, unsigned char *slots, size_t i)
{
    return (struct objtab_key *)(void *)(slots + i * t->size);
}

/* The slot holding name, or the free slot where it would go. */
static size_t probe(const struct objtab *t, unsigned char *slots, size_t cap, const char *name,
                    size_t len)
{
    size_t i = (size_t)namehash(name, len) & (cap - 1);
    for (;;) {
        const struct objtab_key *k = at(t, slots, i);
        if (k->name_len == 0 || (k->name_len == len && memcmp(k->name, name, len) == 0))
            return i;
        i = (i + 1) & (cap - 1);
    }
}

void *objtab_find(const struct objtab *t, const char *name, size_t len)
{
    if (t->cap == 0 || len == 0 || len > MSG_NAME_MAX)
        return NULL;
    struct objtab_key *k = at(t, t->slots, probe(t, t->slots, t->cap, name, len));
    return k->name_len ? k : NULL;
}

static bool grow(struct objtab *t)
{
    size_t cap = t->cap ? t->cap * 2 : OBJTAB_MIN_CAP;
    unsigned char *slots = calloc(cap, t->size);
    if (!slots)
        return false;
    for (size_t i = 0; i < t->cap; i++) {
        struct objtab_key *old = at(t, t->slots, i);
        if (old->name_len)
            memcpy(at(t, slots, probe(t, slots, cap, old->name, old->name_len)), old, t->size);
    }
    free(t->slots);
    t->slots = slots;
    t->cap = cap;
    return true;
}

void *objtab_get(struct objtab *t, const char *name, size_t len, bool *created)
{
    *created = false;
    if (len == 0 || len > MSG_NAME_MAX)
        return NULL;
    if (t->cap) {
        struct objtab_key *k = at(t, t->slots, probe(t, t->slots, t->cap, name, len));
        if (k->name_len)
            return k;
    }
    if ((t->count + 1) * 2 > t->cap && !grow(t))
        return NULL;
    struct objtab_key *k = at(t, t->slots, probe(t, t->slots, t->cap, name, len));
    memset(k, 0, t->size);
    memcpy(k->name, name, len);
    k->name[len] = '\0';
    k->name_len = (uint8_t)len;
    t->count++;
    *created = true;
    return k;
}

void objtab_del(struct objtab *t, void *e)
{
    size_t i = (size_t)((unsigned char *)e - t->slots) / t->size;
    memset(e, 0, t->size);
    t->count--;
    /* Re-place the rest of the cluster, so that no probe stops early at the hole. */
    for (size_t j = (i + 1) & (t->cap - 1);; j = (j + 1) & (t->cap - 1)) {
        struct objtab_key *k = at(t, t->slots, j);
        if (k->name_len == 0)
            return;
        size_t home = probe(t, t->slots, t->cap, k->name, k->name_len);
        if (home != j) {
            memcpy(at(t, t->slots, home), k, t->size);
            memset(k, 0, t->size);
        }
    }
}

void *objtab_slot(const struct objtab *t, size_t i)
{
    if (i >= t->cap)
        return NULL;
    struct objtab_key *k = at(t, t->slots, i);
    return k->name_len ? k : NULL;
}

static int by_name(const void *a, const void *b)
{
    const struct objtab_key *x = *(const struct objtab_key *const *)a;
    const struct objtab_key *y = *(const struct objtab_key *const *)b;
    return strcmp(x->name, y->name);
}

size_t objtab_sorted(const struct objtab *t, void **out)
{
    size_t n = 0;
    for (size_t i = 0; i < t->cap; i++) {
        struct objtab_key *k = at(t, t->slots, i);
        if (k->name_len)
            out[n++] = k;
    }
    if (n > 1) /* qsort of zero elements with a NULL array is undefined (C17 7.22.5) */
        qsort(out, n, sizeof *out, by_name);
    return n;
}

void objtab_close(struct objtab *t)
{
    size_t size = t->size;
    free(t->slots);
    objtab_init(t, size);
}
