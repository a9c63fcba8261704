/* lib/assembly.h: state frames assembled by tick and applied to a world (world.h).
 *
 * A frame too big for one datagram comes as parts that share its tick (PROTOCOL.md "State
 * frames"). The parts of a tick are kept (copied) until all have come, then applied together, in
 * tick order. A frame still incomplete when a newer one is complete, or ASSEMBLY_GIVE_UP_MIN_S
 * (at least 2 frame intervals) after its first part, is given up: the parts that came are
 * applied, the objects of the lost ones keep their previous state, and the loss is counted. A
 * datagram of a tick already applied (late) changes only the objects no newer frame described; one
 * older than the last complete keyframe is ignored (stale). A complete keyframe is the whole
 * world. When the owner suspects a daemon restart (its cookie changed, or silence), a keyframe
 * with a smaller tick than any seen starts a new epoch instead of being ignored as old.
 *
 * A single-part frame, the common case, is applied straight from the datagram (no copy). Memory:
 * the part buffers grow to the largest frame seen and are reused. Time is passed in (ns, any
 * monotonic origin). Not thread-safe; internal to liborient (not installed). */
#ifndef ORIENT_LIB_ASSEMBLY_H
#define ORIENT_LIB_ASSEMBLY_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "msg.h"
#include "orient/orient.h"
#include "world.h"

/* Ticks assembled at once: frames come in order but for a few; more incomplete ones than
 * this means loss, and the oldest is given up. */
#define ASSEMBLY_PENDING_MAX 8
/* An incomplete frame is given up this long after its first part (at least; 2 frame
 * intervals otherwise) unless a newer frame completes first (s). */
#define ASSEMBLY_GIVE_UP_MIN_S 0.2

struct assembly_pending {
    bool used;
    int64_t tick;
    double t;
    bool full;
    uint32_t parts, got;
    uint64_t first_ns;
    uint8_t *seen; /* parts bytes: 1 once that part came */
    size_t seen_cap;
    char *data; /* the parts' datagrams, one after another */
    size_t len, cap;
    size_t *ends; /* where each part received ends in data (got of them) */
    size_t ends_cap;
};

/* A frame applied (or given up and applied in part). */
typedef void (*assembly_frame_cb)(void *ctx, const orient_frame *f);

struct assembly {
    struct world *w;
    struct assembly_pending pend[ASSEMBLY_PENDING_MAX];
    int64_t newest;    /* the largest tick seen in this epoch; -1 none */
    int64_t floor;     /* ticks below it are older than the last complete keyframe */
    int64_t last_done; /* the tick of the newest frame applied; -1 none */
    bool suspect;      /* a restart may have happened: a smaller keyframe starts an epoch */
    uint32_t every;    /* ticks between frames (the subscribed reply's), for frames_lost */
    uint64_t give_up_ns;
    uint64_t frames, parts_lost, frames_lost, late, stale, restarts;
    bool oom; /* a part could not be kept or applied for want of memory */
    assembly_frame_cb on_frame;
    void *ctx;
};

/* An empty assembly applying to w. */
void assembly_init(struct assembly *a, struct world *w, assembly_frame_cb on_frame, void *ctx);

/* The subscription's frame rate (hz > 0; else the default give-up time) and `every`. */
void assembly_set_rate(struct assembly *a, double hz, uint32_t every);

/* One state datagram (buf/len, hdr its parsed header) received at now_ns. */
void assembly_part(struct assembly *a, const char *buf, size_t len, const struct msg_reply *hdr,
                   uint64_t now_ns);

/* Gives up the frames whose time is up at now_ns. */
void assembly_expire(struct assembly *a, uint64_t now_ns);

/* When the next frame is to be given up (ns), or 0 if none is pending. */
uint64_t assembly_deadline(const struct assembly *a);

/* Forgets every pending frame and every tick: a new subscription (the world is cleared apart). */
void assembly_reset(struct assembly *a);

/* Frees the part buffers. */
void assembly_close(struct assembly *a);

#endif /* ORIENT_LIB_ASSEMBLY_H */
