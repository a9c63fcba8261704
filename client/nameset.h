/* client/nameset.h: a set of object names (open addressing, FNV-1a, grown by doubling at half
 * load), for list to print each name once when it restarts its paging. The set owns copies of
 * the names; it allocates nothing until the first add. */
#ifndef ORIENT_CLIENT_NAMESET_H
#define ORIENT_CLIENT_NAMESET_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "msg.h"

struct nameset_slot {
    uint8_t len; /* 0 marks a free slot */
    char name[MSG_NAME_MAX];
};

struct nameset {
    struct nameset_slot *slots;
    size_t cap;   /* a power of two, or 0 */
    size_t count; /* names in the set */
};

/* An empty set (no allocation yet). */
void nameset_init(struct nameset *s);

/* Adds name (len bytes, 1..MSG_NAME_MAX). Returns 1 if it was new, 0 if already there, -1 when
 * out of memory or len is out of range (the set is then unchanged). */
int nameset_add(struct nameset *s, const char *name, size_t len);

/* Frees the slots; s is empty again. Accepts a set that never allocated. */
void nameset_close(struct nameset *s);

#endif /* ORIENT_CLIENT_NAMESET_H */
