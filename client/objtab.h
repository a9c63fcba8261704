/* client/objtab.h: monitor's table of the objects it has seen, keyed by name (open addressing,
 * FNV-1a, grown by doubling at half load), so each frame entry costs O(1) however many objects
 * the subscription carries. The table owns its entries; pointers stay valid until the next
 * objtab_get that creates an entry (growth moves them) or objtab_close. */
#ifndef ORIENT_CLIENT_OBJTAB_H
#define ORIENT_CLIENT_OBJTAB_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "msg.h"

/* What monitor tracks per object. Counters "sec" are for the current one-second window. */
struct objtab_entry {
    char name[MSG_NAME_MAX + 1];   /* NUL-terminated */
    uint8_t name_len;              /* 0 marks a free slot */
    quat q;                        /* the last orientation received */
    bool has_p;                    /* a frame carried its position */
    vec3 p;                        /* ...the last one */
    char parent[MSG_NAME_MAX + 1]; /* the parent a local frame gave; "" for a root */
    vec3 omega, vel;               /* the last velocities (--velocity; zero when not carried) */
    uint64_t changed_ns;           /* uv_hrtime when q last changed (or was last updated) */
    bool age_known;                /* changed_ns is known: a change seen, or the daemon's age */
    bool age_asked;                /* a get for its age was sent */
    uint64_t frames_sec;           /* frames that carried it */
    uint64_t changes_sec;          /* frames that changed q */
    uint64_t lost;                 /* frames it missed since the start */
    uint64_t last_tick;            /* the tick of the last frame that carried it */
    bool removed;                  /* announced in "removed" since */
};

struct objtab {
    struct objtab_entry *slots;
    size_t cap;   /* a power of two, or 0 */
    size_t count; /* entries in use */
};

/* An empty table (no allocation yet). */
void objtab_init(struct objtab *t);

/* The entry for name (len bytes, a valid name), created zeroed when absent (*created set).
 * NULL when out of memory. */
struct objtab_entry *objtab_get(struct objtab *t, const char *name, size_t len, bool *created);

/* The entry for name, or NULL if there is none. */
struct objtab_entry *objtab_find(const struct objtab *t, const char *name, size_t len);

/* Fills out (room for t->count pointers) with every entry, sorted by name; returns the count. */
size_t objtab_sorted(const struct objtab *t, struct objtab_entry **out);

/* Frees the slots; t is empty again. */
void objtab_close(struct objtab *t);

#endif /* ORIENT_CLIENT_OBJTAB_H */
