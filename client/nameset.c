/* client/nameset.c: list's set of names already printed (see nameset.h). */
#include "nameset.h"

#include "namehash.h"

#include <stdlib.h>
#include <string.h>

#define NAMESET_MIN_CAP 64

void nameset_init(struct nameset *s)
{
    memset(s, 0, sizeof *s);
}

/* The slot holding name, or the free slot where it goes. cap is a power of two, never full. */
static struct nameset_slot *probe(struct nameset_slot *slots, size_t cap, const char *name,
                                  size_t len)
{
    size_t i = (size_t)namehash(name, len) & (cap - 1);
    for (;;) {
        struct nameset_slot *e = &slots[i];
        if (e->len == 0 || (e->len == len && memcmp(e->name, name, len) == 0))
            return e;
        i = (i + 1) & (cap - 1);
    }
}

static bool grow(struct nameset *s)
{
    size_t cap = s->cap ? s->cap * 2 : NAMESET_MIN_CAP;
    struct nameset_slot *slots = calloc(cap, sizeof *slots);
    if (!slots)
        return false;
    for (size_t i = 0; i < s->cap; i++) {
        const struct nameset_slot *old = &s->slots[i];
        if (old->len)
            *probe(slots, cap, old->name, old->len) = *old;
    }
    free(s->slots);
    s->slots = slots;
    s->cap = cap;
    return true;
}

int nameset_add(struct nameset *s, const char *name, size_t len)
{
    if (len == 0 || len > MSG_NAME_MAX)
        return -1;
    if ((s->count + 1) * 2 > s->cap && !grow(s))
        return -1;
    struct nameset_slot *e = probe(s->slots, s->cap, name, len);
    if (e->len)
        return 0;
    e->len = (uint8_t)len;
    memcpy(e->name, name, len);
    s->count++;
    return 1;
}

void nameset_close(struct nameset *s)
{
    free(s->slots);
    nameset_init(s);
}
