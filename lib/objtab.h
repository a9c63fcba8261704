/* lib/objtab.h: the one table of objects by name, for the library's world state (world.h) and
 * orientctl's monitor: open addressing, FNV-1a (namehash.h), grown by doubling at half load, so
 * each frame entry costs O(1) however many objects a subscription carries.
 *
 * Entries are the caller's struct, of the size given to objtab_init, whose first member is a
 * struct objtab_key (the name): the table copies and compares only that, and zeroes the rest
 * of a new entry. The table owns its entries; pointers stay valid until the next objtab_get
 * that creates an entry (growth moves them), objtab_del, or objtab_close. Not thread-safe.
 * Internal to liborient: not installed. */
#ifndef ORIENT_LIB_OBJTAB_H
#define ORIENT_LIB_OBJTAB_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "msg.h"

/* The first member of every entry: the name, NUL-terminated; name_len 0 marks a free slot. */
struct objtab_key {
    char name[MSG_NAME_MAX + 1];
    uint8_t name_len;
};

struct objtab {
    unsigned char *slots; /* cap entries of size bytes each */
    size_t size;          /* bytes per entry (>= sizeof(struct objtab_key)) */
    size_t cap;           /* a power of two, or 0 */
    size_t count;         /* entries in use */
};

/* An empty table of entries of `size` bytes (no allocation yet). */
void objtab_init(struct objtab *t, size_t size);

/* The entry for name (len bytes, 1..MSG_NAME_MAX), created zeroed but for its key when absent
 * (*created set). NULL when out of memory or len is out of range. */
void *objtab_get(struct objtab *t, const char *name, size_t len, bool *created);

/* The entry for name, or NULL if there is none (or len is out of range). */
void *objtab_find(const struct objtab *t, const char *name, size_t len);

/* Removes the entry e (a pointer the table gave), keeping the probe chains whole. Pointers to
 * other entries may move (they are re-placed). */
void objtab_del(struct objtab *t, void *e);

/* Slot i (0..cap-1): its entry, or NULL when the slot is free. For walking the table. */
void *objtab_slot(const struct objtab *t, size_t i);

/* Fills out (room for t->count pointers) with every entry, sorted by name; returns the count. */
size_t objtab_sorted(const struct objtab *t, void **out);

/* Frees the slots; t is empty again (same entry size). */
void objtab_close(struct objtab *t);

#endif /* ORIENT_LIB_OBJTAB_H */
