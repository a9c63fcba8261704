/* daemon/htab.h: the one hash table of the daemon, for every index it keeps (objects by name,
 * sources and subscribers by address, subscriber groups by filter). Owns its bucket arrays and
 * its random key; the elements are the caller's, each with a `struct htab_node` inside.
 *
 * Keys are hashed with SipHash-2-4 (libsodium crypto_shorthash) under a key drawn at init, so a
 * peer that chooses names or addresses cannot aim them at one bucket. Buckets are chains through
 * the nodes, each node keeping its full 64-bit hash: lookups compare hashes before keys, and
 * growing never hashes a key again.
 *
 * Growth is incremental, as in redis's dict.c: past a load of 3/4 the table allocates twice the
 * buckets and then moves HTAB_REHASH_STEP old buckets per insert or remove, so no single call
 * ever relinks the whole table (a million objects would otherwise stall the loop for
 * milliseconds). While it grows, each key lives in exactly one of the two arrays: in the new one
 * once its old bucket has moved. A failed allocation only postpones growth (chains get longer);
 * it is never an error.
 *
 * Costs: find, insert and remove are O(1) on average, plus at most HTAB_REHASH_STEP bucket moves
 * (and HTAB_REHASH_EMPTY_VISITS empty buckets skipped) while growing. Single-threaded; no I/O. */
#ifndef ORIENTD_HTAB_H
#define ORIENTD_HTAB_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Buckets of a new table unless the caller asks for more: a power of two. */
#define HTAB_MIN_BUCKETS 16
/* Old buckets moved per insert or remove while growing. The next growth is due after 3/4 of the
 * old size more inserts, so any step above 4/3 finishes a growth before the next one starts. */
#define HTAB_REHASH_STEP 4
/* Empty old buckets a step may skip over before it returns, so a sparse table costs a bounded
 * amount per call too. */
#define HTAB_REHASH_EMPTY_VISITS (10 * HTAB_REHASH_STEP)

/* The link inside an element. hash is set by the caller (htab_hash) before htab_insert. */
struct htab_node {
    struct htab_node *next;
    uint64_t hash;
};

/* The table. Embed it anywhere; fields are private. */
struct htab {
    struct htab_node **tab[2]; /* tab[1]: the larger array while growing, else NULL */
    uint32_t size[2];          /* buckets of each, powers of two (size[1] 0 unless growing) */
    uint32_t moved;            /* buckets of tab[0] already moved into tab[1] */
    uint32_t count;
    unsigned char key[16]; /* crypto_shorthash key */
};

/* Compares a node's element with a lookup key (whatever the caller's htab_find passes). */
typedef bool (*htab_eq_fn)(const struct htab_node *node, const void *key);

/* An empty table of min_buckets buckets (0: HTAB_MIN_BUCKETS; rounded up to a power of two) with
 * a fresh random key. 0; UV_EINVAL above 2^31 buckets; UV_ENOMEM; UV_EIO if libsodium cannot
 * initialize. Nothing to close after a failure. */
int htab_init(struct htab *t, uint32_t min_buckets);

/* Frees the bucket arrays and wipes the key; the nodes are untouched (their owner frees them).
 * Accepts NULL and a closed table. */
void htab_close(struct htab *t);

/* The keyed hash of n bytes at p under t's key; never 0, so a caller may use 0 as "none". */
uint64_t htab_hash(const struct htab *t, const void *p, size_t n);

/* The first node with this hash for which eq(node, key) holds, or NULL. */
struct htab_node *htab_find(const struct htab *t, uint64_t hash, htab_eq_fn eq, const void *key);

/* Adds node (its hash set, not already in t). Never fails: see growth above. */
void htab_insert(struct htab *t, struct htab_node *node);

/* Takes node (which must be in t) out of the table. */
void htab_remove(struct htab *t, struct htab_node *node);

/* The element of `type` whose member `field` is the node n. */
#define htab_data(n, type, field) ((type *)(void *)((char *)(n)-offsetof(type, field)))

/* Nodes in the table, and whether it is between two sizes (for tests and stats). */
uint32_t htab_count(const struct htab *t);
bool htab_growing(const struct htab *t);

#endif /* ORIENTD_HTAB_H */
