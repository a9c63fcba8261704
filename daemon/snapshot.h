/* daemon/snapshot.h: the state file's format (docs/STATE.md): writing a snapshot of the objects
 * into a buffer a slice at a time, and reading one back. Owns nothing but the buffer it is given;
 * no I/O here (persist.h does the files), so the format is tested on its own.
 *
 * A snapshot is a 32-byte header (magic "ORIENTST", version, the wall-clock time it was begun),
 * one record per object (name, parent, mode, its position flag, updates, age, the broadcast and
 * target local poses as exact doubles, and in version 2 its own tau and delay when it has them),
 * and a trailer: an end mark, the number of records,
 * and the BLAKE2b-256 hash of every byte before the hash. Numbers are little-endian; doubles are
 * their IEEE-754 bits, so a pose comes back bit for bit.
 *
 * What a snapshot keeps, and why the rest is not needed, is docs/STATE.md's; in short: objects
 * with their local poses, targets, parents, modes and own smoothing settings. Subscribers, cookies,
 * seq records, sender clock offsets, interp sample histories and key counters are not kept. */
#ifndef ORIENTD_SNAPSHOT_H
#define ORIENTD_SNAPSHOT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include <sodium.h>

#include "msg.h"
#include "quat.h"

#define SNAPSHOT_MAGIC "ORIENTST"
/* Written: 2 (version 1 had no own smoothing settings). Read: 1 and 2. */
#define SNAPSHOT_VERSION    2
#define SNAPSHOT_HEADER     32
#define SNAPSHOT_HASH_BYTES 32
/* The most bytes one record takes: two 64-byte names with their lengths, mode, flags, updates,
 * age, 14 doubles, and the two settings (a kind byte and a double each). */
#define SNAPSHOT_RECORD_MAX                                                                        \
    (1 + 1 + MSG_NAME_MAX + 1 + MSG_NAME_MAX + 1 + 1 + 8 + 8 + 14 * 8 + 2 * (1 + 8))
/* The trailer: end mark, record count, hash. */
#define SNAPSHOT_TRAILER (1 + 4 + SNAPSHOT_HASH_BYTES)

/* One object as a snapshot holds it. */
struct snapshot_object {
    const char *name; /* valid name (borrowed) */
    size_t name_len;
    const char *parent; /* NULL for a root */
    size_t parent_len;
    enum msg_mode mode; /* SNAP, FOLLOW or INTERP */
    bool has_p;
    uint64_t updates;
    double age; /* seconds since its last update, >= 0 */
    quat shown, target;
    vec3 shown_p, target_p;
    /* its own tau (KEEP: none, or VALUE) and delay (KEEP, VALUE or AUTO), in ms */
    struct msg_smoothing own;
};

/* A snapshot being written into a caller-owned growable buffer. */
struct snapshot_writer {
    unsigned char *buf; /* owned by the writer until snapshot_writer_free */
    size_t len, cap;
    uint32_t count;
    crypto_generichash_state hash;
    size_t hashed; /* bytes of buf already fed to the hash */
    bool ok;       /* false once a growth failed: the snapshot is lost, try again later */
};

/* An empty writer (no allocation yet). */
void snapshot_writer_init(struct snapshot_writer *w);
/* Frees its buffer. */
void snapshot_writer_free(struct snapshot_writer *w);

/* Starts a snapshot in w (reusing its buffer), stamped with written_ns (ns since 1970). */
void snapshot_begin(struct snapshot_writer *w, uint64_t written_ns);
/* Appends one object. False (w->ok false from then on) if the buffer cannot grow. */
bool snapshot_add(struct snapshot_writer *w, const struct snapshot_object *o);
/* Closes the snapshot: the trailer and its hash. Returns its length (the bytes at w->buf), or 0
 * if any growth failed. */
size_t snapshot_end(struct snapshot_writer *w);

/* Why a snapshot could not be read. */
enum snapshot_error {
    SNAPSHOT_OK = 0,
    SNAPSHOT_EMPTY,     /* zero bytes */
    SNAPSHOT_NOT_STATE, /* no magic: not an orientd state file */
    SNAPSHOT_FUTURE,    /* a version newer than this orientd reads */
    SNAPSHOT_DAMAGED,   /* the hash does not match: cut short, or changed */
    SNAPSHOT_MALFORMED  /* the hash matches but a record does not parse (or the count is off) */
};

/* A one-line description of an error, for the daemon's message. */
const char *snapshot_error_text(enum snapshot_error e);

/* Reads the len bytes at buf: checks magic, version, hash and every record, and only then calls
 * each(ctx, o) for every object in file order (o's strings point into buf), so a file that does
 * not read whole gives nothing. *version and *written_ns get the header's (when readable),
 * *bad_record the record number (from 1) at fault for MALFORMED. A callback returning false
 * stops the calls (SNAPSHOT_OK is still returned). */
enum snapshot_error snapshot_read(const unsigned char *buf, size_t len,
                                  bool (*each)(void *ctx, const struct snapshot_object *o),
                                  void *ctx, uint32_t *version, uint64_t *written_ns,
                                  uint32_t *bad_record);

#endif /* ORIENTD_SNAPSHOT_H */
