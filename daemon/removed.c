/* daemon/removed.c: the ring of recently removed names (see removed.h). */
#include "removed.h"

#include <stdlib.h>
#include <string.h>

void removed_init(struct removed_log *r)
{
    memset(r, 0, sizeof *r);
}

void removed_close(struct removed_log *r)
{
    if (r == NULL) {
        return;
    }
    free(r->ring);
    memset(r, 0, sizeof *r);
}

static bool grow(struct removed_log *r)
{
    size_t cap = r->cap ? r->cap * 2 : 64;
    if (cap > REMOVED_MAX) {
        cap = REMOVED_MAX;
    }
    struct removed_entry *ring = malloc(cap * sizeof *ring);
    if (ring == NULL) {
        return false;
    }
    for (size_t i = 0; i < r->count; i++) {
        ring[i] = r->ring[(r->head + i) % r->cap];
    }
    free(r->ring);
    r->ring = ring;
    r->cap = cap;
    r->head = 0;
    return true;
}

bool removed_add(struct removed_log *r, uint64_t tick, const char *name, size_t len)
{
    if (len == 0 || len > MSG_NAME_MAX) {
        r->lost_tick = tick;
        return false;
    }
    if (r->count == r->cap && r->cap == REMOVED_MAX) {
        const struct removed_entry *oldest = &r->ring[r->head];
        if (oldest->tick > r->lost_tick) {
            r->lost_tick = oldest->tick;
        }
        r->head = (r->head + 1) % r->cap;
        r->count--;
    } else if (r->count == r->cap && !grow(r)) {
        r->lost_tick = tick;
        return false;
    }
    struct removed_entry *e = &r->ring[(r->head + r->count) % r->cap];
    e->tick = tick;
    e->len = (uint8_t)len;
    memcpy(e->name, name, len);
    e->name[len] = '\0';
    r->count++;
    return true;
}

void removed_trim(struct removed_log *r, uint64_t upto)
{
    while (r->count > 0 && r->ring[r->head].tick <= upto) {
        r->head = (r->head + 1) % r->cap;
        r->count--;
    }
}

bool removed_lost_since(const struct removed_log *r, uint64_t since)
{
    return r->lost_tick > since;
}

size_t removed_count(const struct removed_log *r)
{
    return r->count;
}

const struct removed_entry *removed_at(const struct removed_log *r, size_t i)
{
    return i < r->count ? &r->ring[(r->head + i) % r->cap] : NULL;
}
