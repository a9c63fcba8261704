/* daemon/store.c: the named-object store (see store.h for the contract).
 *
 * The index is the daemon's hash table (htab.h): each object carries its node and full hash, so
 * growing relinks objects without allocating per object and without hashing names again. The
 * dense array gives O(1) iteration for full frames and O(1) removal by swapping the last entry
 * into the hole. Every other order is an intrusive list (queue.h) through the object itself. */
#include "store.h"

#include <stdlib.h>
#include <string.h>
#include <uv.h>

#include "interp.h"
#include "tree.h"

int store_init(struct store *s, uint32_t max_objects)
{
    memset(s, 0, sizeof *s);
    queue_init(&s->moving);
    queue_init(&s->changed);
    queue_init(&s->lru);
    if (max_objects == 0)
        return UV_EINVAL;
    int rc = htab_init(&s->index, STORE_INDEX_MIN);
    if (rc != 0)
        return rc;
    s->max_objects = max_objects;
    return 0;
}

static void free_object(struct store_object *o)
{
    free(o->history);
    free(o->tree);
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
        s->free_list = (struct store_object *)(void *)o->node.next;
        free_object(o);
    }
    free(s->dense);
    free(s->slots);
    htab_close(&s->index);
    memset(s, 0, sizeof *s);
    queue_init(&s->moving);
    queue_init(&s->changed);
    queue_init(&s->lru);
}

/* A lookup key for htab_find: the name and its length. */
struct name_key {
    const char *name;
    size_t len;
};

static bool name_equal(const struct htab_node *n, const void *key)
{
    const struct store_object *o = htab_data(n, struct store_object, node);
    const struct name_key *k = key;
    return o->name_len == k->len && memcmp(o->name, k->name, k->len) == 0;
}

static struct store_object *find_hashed(const struct store *s, const char *name, size_t len,
                                        uint64_t h)
{
    struct name_key k = {name, len};
    struct htab_node *n = htab_find(&s->index, h, name_equal, &k);
    return n ? htab_data(n, struct store_object, node) : NULL;
}

struct store_object *store_find(const struct store *s, const char *name, size_t len)
{
    if (len == 0 || len > STORE_NAME_MAX || s->index.size[0] == 0)
        return NULL;
    return find_hashed(s, name, len, htab_hash(&s->index, name, len));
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

/* Makes room for one more slot when a new object's memory will need one. */
static bool grow_slots(struct store *s)
{
    if (s->free_list != NULL || s->nslots < s->slots_cap)
        return true;
    uint32_t n = s->slots_cap ? s->slots_cap * 2 : 64;
    struct store_object **d = realloc(s->slots, (size_t)n * sizeof *d);
    if (d == NULL)
        return false;
    s->slots = d;
    s->slots_cap = n;
    return true;
}

/* An object from the free list (its history and slot kept, the history emptied) or from malloc
 * with a new slot (room made by grow_slots); NULL if malloc fails. */
static struct store_object *take_object(struct store *s)
{
    struct store_object *o = s->free_list;
    if (o != NULL) {
        s->free_list = (struct store_object *)(void *)o->node.next;
        s->free_count--;
        struct interp_history *history = o->history;
        struct tree_node *tree = o->tree;
        uint32_t slot = o->slot;
        memset(o, 0, sizeof *o);
        o->history = history;
        o->tree = tree;
        o->slot = slot;
        if (history != NULL)
            interp_forget(history);
        if (tree != NULL)
            tree_node_reset(tree);
        return o;
    }
    o = calloc(1, sizeof *o);
    if (o != NULL)
        o->slot = s->nslots++;
    return o;
}

static void fill_new(struct store_object *o, const char *name, size_t len, uint64_t h, double now)
{
    o->target = quat_identity();
    o->shown = quat_identity();
    o->updated = now;
    o->node.hash = h;
    o->mode = MSG_MODE_FOLLOW;
    o->name_len = (uint8_t)len;
    memcpy(o->name, name, len);
    o->name[len] = '\0';
    queue_init(&o->moving);
    queue_init(&o->changed);
    queue_init(&o->lru);
}

int store_get_or_create(struct store *s, const char *name, size_t len, double now,
                        struct store_object **out, bool *created)
{
    *created = false;
    if (len == 0 || len > STORE_NAME_MAX)
        return UV_EINVAL;
    uint64_t h = htab_hash(&s->index, name, len);
    struct store_object *o = find_hashed(s, name, len, h);
    if (o != NULL) {
        *out = o;
        return 0;
    }
    if (s->count >= s->max_objects)
        return UV_ENOSPC;
    if (!grow_dense(s) || !grow_slots(s))
        return UV_ENOMEM;
    o = take_object(s);
    if (o == NULL)
        return UV_ENOMEM;
    fill_new(o, name, len, h, now);
    htab_insert(&s->index, &o->node);
    o->index = s->count;
    s->dense[s->count++] = o;
    s->slots[o->slot] = o;
    queue_insert_tail(&s->lru, &o->lru);
    *out = o;
    *created = true;
    return 0;
}

void store_remove(struct store *s, struct store_object *o)
{
    store_set_moving(s, o, false);
    queue_remove(&o->changed);
    queue_remove(&o->lru);
    htab_remove(&s->index, &o->node);
    struct store_object *last = s->dense[--s->count];
    s->dense[o->index] = last;
    last->index = o->index;
    s->slots[o->slot] = NULL;
    o->node.next = (struct htab_node *)(void *)s->free_list;
    s->free_list = o;
    s->free_count++;
}

void store_touch(struct store *s, struct store_object *o, double now)
{
    o->updated = now;
    o->updates++;
    queue_remove(&o->lru);
    queue_insert_tail(&s->lru, &o->lru);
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
    return o->seqs[i].source_key != source_key || msg_seq_newer(seq, o->seqs[i].seq);
}

bool store_seq_is_last(const struct store_object *o, uint64_t source_key, uint32_t seq)
{
    uint32_t i = seq_slot(o, source_key);
    return source_key != 0 && o->seqs[i].source_key == source_key && o->seqs[i].seq == seq;
}

void store_seq_record(struct store_object *o, uint64_t source_key, uint32_t seq)
{
    if (source_key == 0)
        return;
    /* Slot i is the match or, when there is none, the least recent (evicted); the more recent
     * ones move down one so the recorded source becomes the most recent. */
    uint32_t i = seq_slot(o, source_key);
    memmove(&o->seqs[1], &o->seqs[0], i * sizeof o->seqs[0]);
    memmove(&o->seq_runs[1], &o->seq_runs[0], i * sizeof o->seq_runs[0]);
    o->seqs[0] = (struct store_seq){.source_key = source_key, .seq = seq};
    o->seq_runs[0] = 0;
}

bool store_seq_resync(struct store_object *o, uint64_t source_key, uint32_t seq)
{
    uint32_t i = seq_slot(o, source_key);
    struct store_seq *r = &o->seqs[i];
    if (source_key == 0 || r->source_key != source_key || r->seq - seq <= STORE_SEQ_RESYNC_GAP)
        return false; /* a duplicate, or reordered within the gap: simply stale */
    uint8_t *run = &o->seq_runs[i];
    if (*run > 0 && msg_seq_newer(seq, r->resync_seq))
        *run = *run < STORE_SEQ_RESYNC ? (uint8_t)(*run + 1) : *run;
    else
        *run = 1;
    r->resync_seq = seq;
    return *run >= STORE_SEQ_RESYNC;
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
    if (queue_linked(&o->moving) == moving)
        return;
    if (moving) {
        queue_insert_head(&s->moving, &o->moving);
        s->moving_count++;
    } else {
        queue_remove(&o->moving);
        s->moving_count--;
    }
}

bool store_is_moving(const struct store_object *o)
{
    return queue_linked(&o->moving);
}

void store_mark_changed(struct store *s, struct store_object *o, uint64_t tick)
{
    store_mark_world_changed(s, o, tick);
    o->local_tick = o->shown_tick;
}

void store_mark_world_changed(struct store *s, struct store_object *o, uint64_t tick)
{
    if (tick == 0)
        tick = 1; /* 0 means "never changed" (not on the list) */
    o->shown_tick = tick;
    if (queue_last(&s->changed) == &o->changed)
        return;
    queue_remove(&o->changed);
    queue_insert_tail(&s->changed, &o->changed);
}

/* The object whose `field` link is q on the list at head h, or NULL when q is the head (the
 * walk's end). */
#define AT(h, q, field) ((q) == (h) ? NULL : queue_data((q), struct store_object, field))

struct store_object *store_moving_first(const struct store *s)
{
    return AT(&s->moving, queue_head(&s->moving), moving);
}

struct store_object *store_moving_next(const struct store *s, const struct store_object *o)
{
    return AT(&s->moving, queue_next(&o->moving), moving);
}

struct store_object *store_changed_newest(const struct store *s)
{
    return AT(&s->changed, queue_last(&s->changed), changed);
}

struct store_object *store_changed_older(const struct store *s, const struct store_object *o)
{
    return AT(&s->changed, queue_prev(&o->changed), changed);
}

struct store_object *store_oldest(const struct store *s)
{
    return AT(&s->lru, queue_head(&s->lru), lru);
}

struct store_object *store_lru_newer(const struct store *s, const struct store_object *o)
{
    return AT(&s->lru, queue_next(&o->lru), lru);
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

uint32_t store_slot_count(const struct store *s)
{
    return s->nslots;
}

struct store_object *store_at_slot(const struct store *s, uint32_t i)
{
    return i < s->nslots ? s->slots[i] : NULL;
}

struct interp_history *store_history(struct store *s, struct store_object *o)
{
    (void)s; /* the history is per object; the store is the owner named in the contract */
    if (o->history == NULL) {
        o->history = malloc(sizeof *o->history);
        if (o->history != NULL)
            interp_forget(o->history);
    }
    return o->history;
}
