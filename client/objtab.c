/* client/objtab.c: monitor's name-keyed object table (see objtab.h). */
#include "objtab.h"

#include "namehash.h"

#include <stdlib.h>
#include <string.h>

#define OBJTAB_MIN_CAP 64

void objtab_init(struct objtab *t)
{
    memset(t, 0, sizeof *t);
}

static struct objtab_entry *probe(struct objtab_entry *slots, size_t cap, const char *name,
                                  size_t len)
{
    size_t i = (size_t)namehash(name, len) & (cap - 1);
    for (;;) {
        struct objtab_entry *e = &slots[i];
        if (e->name_len == 0 || (e->name_len == len && memcmp(e->name, name, len) == 0))
            return e;
        i = (i + 1) & (cap - 1);
    }
}

struct objtab_entry *objtab_find(const struct objtab *t, const char *name, size_t len)
{
    if (t->cap == 0 || len == 0 || len > MSG_NAME_MAX)
        return NULL;
    struct objtab_entry *e = probe(t->slots, t->cap, name, len);
    return e->name_len ? e : NULL;
}

static bool grow(struct objtab *t)
{
    size_t cap = t->cap ? t->cap * 2 : OBJTAB_MIN_CAP;
    struct objtab_entry *slots = calloc(cap, sizeof *slots);
    if (!slots)
        return false;
    for (size_t i = 0; i < t->cap; i++) {
        struct objtab_entry *old = &t->slots[i];
        if (old->name_len)
            *probe(slots, cap, old->name, old->name_len) = *old;
    }
    free(t->slots);
    t->slots = slots;
    t->cap = cap;
    return true;
}

struct objtab_entry *objtab_get(struct objtab *t, const char *name, size_t len, bool *created)
{
    *created = false;
    if (len == 0 || len > MSG_NAME_MAX)
        return NULL;
    if (t->cap) {
        struct objtab_entry *e = probe(t->slots, t->cap, name, len);
        if (e->name_len)
            return e;
    }
    if ((t->count + 1) * 2 > t->cap && !grow(t))
        return NULL;
    struct objtab_entry *e = probe(t->slots, t->cap, name, len);
    memcpy(e->name, name, len);
    e->name[len] = '\0';
    e->name_len = (uint8_t)len;
    t->count++;
    *created = true;
    return e;
}

static int by_name(const void *a, const void *b)
{
    const struct objtab_entry *x = *(struct objtab_entry *const *)a;
    const struct objtab_entry *y = *(struct objtab_entry *const *)b;
    return strcmp(x->name, y->name);
}

size_t objtab_sorted(const struct objtab *t, struct objtab_entry **out)
{
    size_t n = 0;
    for (size_t i = 0; i < t->cap; i++) {
        if (t->slots[i].name_len)
            out[n++] = &t->slots[i];
    }
    if (n > 1) /* qsort of zero elements with a NULL array is undefined (C17 7.22.5) */
        qsort(out, n, sizeof *out, by_name);
    return n;
}

void objtab_close(struct objtab *t)
{
    free(t->slots);
    objtab_init(t);
}
