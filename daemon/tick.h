/* daemon/tick.h: what one tick does to the state, whatever sends its frames: smoothing of moving
 * objects, TTL expiry, subscription expiry, and the encoding and fan-out of one frame per
 * subscriber group. Owns the frame arena's growth rules (struct tick_arena: its owner, the
 * ticker, creates and frees it) and the frame interface a sender gives it (struct frame_sink).
 *
 * A group frames every `every` ticks: full on its first frame, every --keyframe-ms, and after a
 * removal the removed log could not record (removed.h); otherwise a delta of the objects whose
 * shown orientation changed since its previous frame (the store's CHANGED list) and the names
 * removed since then. The frame is encoded once into the arena and sent to every member; a
 * member that joined since the previous frame gets a full frame of its own instead of that delta
 * (one more encoding, once per join). Time is passed in, so a unit test drives tick_run with a
 * capturing sink and any clock. */
#ifndef ORIENTD_TICK_H
#define ORIENTD_TICK_H

#include <stdbool.h>
#include <stddef.h>

#include "netaddr.h"
#include "state.h"

/* Parts of a frame an arena holds at first; it doubles when a frame needs more (up to
 * MSG_PARTS_MAX), so after warm-up a tick never allocates. */
#define TICK_ARENA_PARTS_INITIAL 16

/* Where a frame is encoded: parts of `payload` bytes each, part i at buf + i * payload, its
 * length in part_len[i]. Fields are private to tick.c. */
struct tick_arena {
    char *buf;
    size_t *part_len;
    size_t parts_cap;
    size_t payload;
    bool truncated_warned; /* the one warning that a frame did not fit MSG_PARTS_MAX parts */
};

/* An arena for parts of payload (>= MSG_PAYLOAD_MIN) bytes. 0 or UV_ENOMEM (close it anyway). */
int tick_arena_init(struct tick_arena *a, size_t payload);
/* Frees its buffers. Accepts an arena whose init failed, and one closed already. */
void tick_arena_close(struct tick_arena *a);

/* Where the frames go: a transport's batch, or a test's capture. */
struct frame_sink {
    /* Queues one datagram of len bytes for `to`; buf and to stay valid until flush. Never
     * blocks: what cannot go is dropped and counted by the sink. */
    void (*send)(void *ctx, const struct netaddr *to, const char *buf, size_t len);
    /* Sends everything queued: tick_run calls it before it reuses the arena. */
    void (*flush)(void *ctx);
    void *ctx;
    /* May be NULL. True when `to` is behind (a stream peer whose send queue is filling): it is
     * then sent only its group's keyframes, and once it has caught up, a full frame of its own
     * before any delta. */
    bool (*lagging)(void *ctx, const struct netaddr *to);
};

/* Runs one tick at daemon time now, dt seconds after the previous one (the real elapsed time:
 * follow's step depends on it): advances st->tick, steps the moving objects, removes expired
 * objects and subscriptions, and sends each due group's frame through out using arena. */
void tick_run(struct state *st, struct tick_arena *arena, const struct frame_sink *out, double now,
              double dt);

#endif /* ORIENTD_TICK_H */
