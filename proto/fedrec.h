/* proto/fedrec.h: the federation record, what one orientd tells the others through NATS about an
 * update it accepted (docs/PROTOCOL.md "Federation"), and the mapping of object names to the
 * NATS subject tokens the records travel on.
 *
 * A record is a JSON object carrying the object's whole local pose after the update (a rotate
 * travels as the set of what it composed), so that applying the newest record alone gives every
 * daemon the same target: no record depends on an earlier one. Deletes travel as tombstones.
 * Times are integer microseconds since the Unix epoch (exact in JSON's doubles up to 2^53). */
#ifndef ORIENT_FEDREC_H
#define ORIENT_FEDREC_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "msg.h"
#include "quat.h"

/* The record format's version, the field "v". A daemon drops (and counts) another version. */
#define FEDREC_VERSION 1
/* The largest encoded record: two names, seven exact numbers, the stamps and the field names. */
#define FEDREC_MAX 1024
/* The largest subject key of a name: each byte becomes at most three ("=3A"). */
#define FEDREC_KEY_MAX (3 * MSG_NAME_MAX)
/* Origin ids are below 2^48, and times below 2^53 us: both exact in a JSON number. */
#define FEDREC_ORIGIN_LIMIT (UINT64_C(1) << 48)
#define FEDREC_TIME_LIMIT   (UINT64_C(1) << 53)

struct fedrec {
    char name[MSG_NAME_MAX + 1]; /* NUL-terminated, msg_name_valid */
    size_t name_len;
    bool deleted; /* a tombstone: only name and the stamps are meaningful */
    quat q;       /* the target local orientation, unit, w-first */
    bool has_p;
    vec3 p;                        /* the target local position (m), in the parent's frame */
    char parent[MSG_NAME_MAX + 1]; /* "" for a root */
    size_t parent_len;
    enum msg_mode mode; /* SNAP, FOLLOW or INTERP */
    bool teleport;
    struct msg_smoothing smoothing; /* VALUE or AUTO where the object has its own, else DAEMON */
    uint64_t t_us;     /* the sample's time (the sender's t, mapped), federation time */
    uint64_t stamp_us; /* the ordering stamp: newer (stamp_us, origin) wins (fedrec_newer) */
    uint64_t origin;   /* the id of the daemon that accepted the update, < 2^48 */
    uint64_t oseq;     /* that daemon's count of records it published, from 1 */
};

/* Whether stamp (a_us, a_origin) is newer than (b_us, b_origin): the later time, and on a tie
 * the higher origin id. The one conflict rule of the federation. */
static inline bool fedrec_newer(uint64_t a_us, uint64_t a_origin, uint64_t b_us, uint64_t b_origin)
{
    return a_us > b_us || (a_us == b_us && a_origin > b_origin);
}

/* Encodes r into buf (cap bytes, FEDREC_MAX is always enough): numbers exactly, so the decoded
 * record is bit-identical. Returns the length (no NUL), or 0 if it does not fit. */
size_t fedrec_encode(char *buf, size_t cap, const struct fedrec *r);

/* Decodes len bytes at buf (no NUL needed) into *r. False, with *why a static reason, for
 * anything that is not a valid record of FEDREC_VERSION: unknown or repeated fields, a bad name,
 * a quaternion not of unit length within 1e-6 (one within 1e-12 is kept bit for bit, as its
 * origin had it; one further off is renormalized), non-finite numbers,
 * times or ids out of range. Never reads past len. */
bool fedrec_decode(const char *buf, size_t len, struct fedrec *r, const char **why);

/* The subject key of a name (a valid one: msg_name_valid): '/' becomes the token separator '.'
 * where it leaves no token empty, and every byte other than A-Z a-z 0-9 _ - is "=XX" (its hex,
 * upper case), '/' included where it is not a separator. So "arm/elbow" is "arm.elbow" and
 * "cell:1/a.b" is "cell=3A1.a=2Eb". Writes at most FEDREC_KEY_MAX bytes and a NUL into key;
 * returns the length. */
size_t fedrec_key_of(const char *name, size_t len, char *key);

/* The name of a subject key (the inverse of fedrec_key_of) into name (MSG_NAME_MAX + 1 bytes):
 * its length, or 0 if key is not one fedrec_key_of makes. */
size_t fedrec_name_of(const char *key, size_t len, char *name);

#endif /* ORIENT_FEDREC_H */
