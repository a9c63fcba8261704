/* daemon/store.c: the named-object store (see store.h for the contract).
 *
 * The index is chained: each object carries its bucket link and its full 64-bit hash, so a
 * rehash relinks objects without allocating per object and without hashing names again. The
 * dense array gives O(1) iteration for full frames and O(1) removal by swapping the last entry
 * into the hole. Every other order is an intrusive list through the object itself. */
#include "store.h"

#include <sodium.h>
#include <stdlib.h>
#include <string.h>

#include "interp.h"
#include "serial.h"

static uint64_t name_hash(const struct store *s, const char *name, size_t len)
{
    unsigned char out[crypto_shorthash_BYTES];
    uint64_t h;

    crypto_shorthash(out, (const unsigned char *)name, len, s->key);
    memcpy(&h, out, sizeof h);
    return h;
}

static uint32_t bucket_of(uint64_t hash, uint32_t nbuckets)
{
    return (uint32_t)(hash & (uint64_t)(nbuckets - 1));
}

enum msg_err store_init(struct store *s, uint32_t max_objects)
{
    memset(s, 0, sizeof *s);
    if (max_objects == 0)
        return MSG_ERR_BAD_VALUE;
    if (sodium_init() < 0)
        return MSG_ERR_INTERNAL;
    s->buckets = calloc(STORE_INDEX_MIN, sizeof *s->buckets);
    if (s->buckets == NULL)
        return MSG_ERR_INTERNAL;
    s->nbuckets = STORE_INDEX_MIN;
    s->max_objects = max_objects;
    randombytes_buf(s->key, sizeof s->key);
    return MSG_OK;
}

static void free_object(struct store_object *o)
{
    free(o->ring);
    free(o);
}

void store_close(struct store *s)
{
    if (s == NULL)
        return;
    for (uint32_t i = 0; i < s->count; i++)
        free_object(s->dense[i]);
    while (s->free_list != NULL) {
        struct store_object *o = s->free_list;
        s->free_list = o->chain;
        free_object(o);
    }
    free(s->dense);
    free(s->buckets);
    sodium_memzero(s->key, sizeof s->key);
    memset(s, 0, sizeof *s);
}

struct store_object *store_find(const struct store *s, const char *name, size_t len)
{
    if (len == 0 || len > STORE_NAME_MAX || s->nbuckets == 0)
        return NULL;
    uint64_t h = name_hash(s, name, len);
    for (struct store_object *o = s->buckets[bucket_of(h, s->nbuckets)]; o; o = o->chain) {
        if (o->hash == h && o->name_len == len && memcmp(o->name, name, len) == 0)
            return o;
    }
    return NULL;
}

/* Doubles the index once the load passes 3/4. A failed allocation keeps the old index: lookups
 * stay correct, only chains grow, so it is not an error. */
static void grow_index(struct store *s)
{
    if (s->count + 1 <= s->nbuckets / 4 * 3 || s->nbuckets > UINT32_MAX / 2)
        return;
    uint32_t n = s->nbuckets * 2;
    struct store_object **b = calloc(n, sizeof *b);
    if (b == NULL)
        return;
    for (uint32_t i = 0; i < s->count; i++) {
        struct store_object *o = s->dense[i];
        uint32_t k = bucket_of(o->hash, n);
        o->chain = b[k];
        b[k] = o;
    }
    free(s->buckets);
    s->buckets = b;
    s->nbuckets = n;
}

/* Makes room for one more dense entry; false if that needs memory that is not there. */
static bool grow_dense(struct store *s)
{
    if (s->count < s->dense_cap)
        return true;
    uint32_t n = s->dense_cap ? s->dense_cap * 2 : 64;
    if (n > s->max_objects)
        n = s->max_objects;
    struct store_object **d = realloc(s->dense, (size_t)n * sizeof *d);
    if (d == NULL)
        return false;
    s->dense = d;
    s->dense_cap = n;
    return true;
}

/* An object from the free list (its ring kept and emptied) or from malloc; NULL if none. */
static struct store_object *take_object(struct store *s)
{
    struct store_object *o = s->free_list;
    if (o != NULL) {
        s->free_list = o->chain;
        s->free_count--;
        struct interp_ring *ring = o->ring;
        memset(o, 0, sizeof *o);
        o->ring = ring;
        if (ring != NULL)
            interp_reset(ring);
        return o;
    }
    return calloc(1, sizeof *o);
}

static void lru_unlink(struct store *s, struct store_object *o)
{
    if (o->lru.prev)
        o->lru.prev->lru.next = o->lru.next;
    else
        s->lru_oldest = o->lru.next;
    if (o->lru.next)
        o->lru.next->lru.prev = o->lru.prev;
    else
        s->lru_newest = o->lru.prev;
    o->lru.prev = o->lru.next = NULL;
}

static void lru_append(struct store *s, struct store_object *o)
{
    o->lru.prev = s->lru_newest;
    o->lru.next = NULL;
    if (s->lru_newest)
        s->lru_newest->lru.next = o;
    else
        s->lru_oldest = o;
    s->lru_newest = o;
}

static void fill_new(struct store_object *o, const char *name, size_t len, uint64_t h, double now)
{
    o->target = quat_identity();
    o->shown = quat_identity();
    o->updated = now;
    o->hash = h;
    o->mode = MSG_MODE_FOLLOW;
    o->name_len = (uint8_t)len;
    memcpy(o->name, name, len);
    o->name[len] = '\0';
}

enum msg_err store_get_or_create(struct store *s, const char *name, size_t len, double now,
                                 struct store_object **out, bool *created)
{
    if (len == 0 || len > STORE_NAME_MAX)
        return MSG_ERR_BAD_NAME;
    struct store_object *o = store_find(s, name, len);
    *created = false;
    if (o != NULL) {
        *out = o;
        return MSG_OK;
    }
    if (s->count >= s->max_objects)
        return MSG_ERR_TOO_MANY_OBJECTS;
    if (!grow_dense(s))
        return MSG_ERR_INTERNAL;
    grow_index(s);
    o = take_object(s);
    if (o == NULL)
        return MSG_ERR_INTERNAL;
    fill_new(o, name, len, name_hash(s, name, len), now);
    uint32_t k = bucket_of(o->hash, s->nbuckets);
    o->chain = s->buckets[k];
    s->buckets[k] = o;
    o->index = s->count;
    s->dense[s->count++] = o;
    lru_append(s, o);
    *out = o;
    *created = true;
    return MSG_OK;
}

static void index_unlink(struct store *s, struct store_object *o)
{
    struct store_object **p = &s->buckets[bucket_of(o->hash, s->nbuckets)];
    while (*p != o)
        p = &(*p)->chain;
    *p = o->chain;
}

static void changed_unlink(struct store *s, struct store_object *o)
{
    if (o->shown_tick == 0)
        return;
    if (o->changed.prev)
        o->changed.prev->changed.next = o->changed.next;
    else
        s->changed_oldest = o->changed.next;
    if (o->changed.next)
        o->changed.next->changed.prev = o->changed.prev;
    else
        s->changed_newest = o->changed.prev;
    o->changed.prev = o->changed.next = NULL;
}

void store_remove(struct store *s, struct store_object *o)
{
    store_set_moving(s, o, false);
    changed_unlink(s, o);
    lru_unlink(s, o);
    index_unlink(s, o);
    struct store_object *last = s->dense[--s->count];
    s->dense[o->index] = last;
    last->index = o->index;
    o->chain = s->free_list;
    s->free_list = o;
    s->free_count++;
}

void store_touch(struct store *s, struct store_object *o, double now)
{
    o->updated = now;
    o->updates++;
    if (s->lru_newest != o) {
        lru_unlink(s, o);
        lru_append(s, o);
    }
}

/* The slot of source_key's record, or, when o has none, the least recent one (evicted by a
 * record). */
static uint32_t seq_slot(const struct store_object *o, uint64_t source_key)
{
    uint32_t i = 0;
    while (i < STORE_SEQ_SOURCES - 1 && o->seqs[i].source_key != source_key)
        i++;
    return i;
}

bool store_seq_newer(const struct store_object *o, uint64_t source_key, uint32_t seq)
{
    if (source_key == 0)
        return true; /* no identity to remember it by */
    uint32_t i = seq_slot(o, source_key);
    return o->seqs[i].source_key != source_key || serial_newer(seq, o->seqs[i].seq);
}

void store_seq_record(struct store_object *o, uint64_t source_key, uint32_t seq)
{
    if (source_key == 0)
        return;
    /* Slot i is the match or, when there is none, the least recent (evicted); the more recent
     * ones move down one so the recorded source becomes the most recent. */
    uint32_t i = seq_slot(o, source_key);
    memmove(&o->seqs[1], &o->seqs[0], i * sizeof o->seqs[0]);
    o->seqs[0].source_key = source_key;
    o->seqs[0].seq = seq;
}

bool store_seq_accept(struct store_object *o, uint64_t source_key, uint32_t seq)
{
    if (!store_seq_newer(o, source_key, seq))
        return false;
    store_seq_record(o, source_key, seq);
    return true;
}

void store_set_moving(struct store *s, struct store_object *o, bool moving)
{
    if (o->is_moving == moving)
        return;
    if (moving) {
        o->moving.prev = NULL;
        o->moving.next = s->moving_head;
        if (s->moving_head)
            s->moving_head->moving.prev = o;
        s->moving_head = o;
        s->moving_count++;
    } else {
        if (o->moving.prev)
            o->moving.prev->moving.next = o->moving.next;
        else
            s->moving_head = o->moving.next;
        if (o->moving.next)
            o->moving.next->moving.prev = o->moving.prev;
        o->moving.prev = o->moving.next = NULL;
        s->moving_count--;
    }
    o->is_moving = moving;
}

void store_mark_changed(struct store *s, struct store_object *o, uint64_t tick)
{
    if (tick == 0)
        tick = 1; /* 0 means "never changed" (not on the list) */
    if (s->changed_newest == o) {
        o->shown_tick = tick;
        return;
    }
    changed_unlink(s, o);
    o->shown_tick = tick;
    o->changed.prev = s->changed_newest;
    o->changed.next = NULL;
    if (s->changed_newest)
        s->changed_newest->changed.next = o;
    else
        s->changed_oldest = o;
    s->changed_newest = o;
}

struct store_object *store_moving_first(const struct store *s)
{
    return s->moving_head;
}

struct store_object *store_moving_next(const struct store_object *o)
{
    return o->moving.next;
}

struct store_object *store_changed_newest(const struct store *s)
{
    return s->changed_newest;
}

struct store_object *store_changed_older(const struct store_object *o)
{
    return o->changed.prev;
}

struct store_object *store_oldest(const struct store *s)
{
    return s->lru_oldest;
}

struct store_object *store_lru_newer(const struct store_object *o)
{
    return o->lru.next;
}

uint32_t store_count(const struct store *s)
{
    return s->count;
}

uint32_t store_moving_count(const struct store *s)
{
    return s->moving_count;
}

struct store_object *store_at(const struct store *s, uint32_t i)
{
    return i < s->count ? s->dense[i] : NULL;
}

struct interp_ring *store_ring(struct store *s, struct store_object *o)
{
    (void)s; /* the ring is per object; the store is the owner named in the contract */
    if (o->ring == NULL) {
        o->ring = malloc(sizeof *o->ring);
        if (o->ring != NULL)
            interp_reset(o->ring);
    }
    return o->ring;
}
