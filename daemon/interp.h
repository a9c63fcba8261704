/* daemon/interp.h: snapshot interpolation for objects in interp mode. Owns struct interp_history, a
 * small fixed array of timestamped local poses (orientation and position) kept in time order,
 * and the rule that turns it into the pose, and the velocity, at a render time (now - interp
 * delay).
 *
 * Times are the daemon clock in seconds: a sample's time is the sender's t mapped through
 * source_to_daemon_time, or its arrival time. No allocation, no I/O; every operation is bounded
 * by INTERP_CAP, not by the number of objects.
 *
 * Rules: a sample is inserted where its time belongs, so late (reordered) ones land in order; a
 * sample whose time equals one already held is dropped (duplicate); when the history is full the
 * oldest sample gives way (or, while rendering still needs it, a sample in the densest part of
 * the history: interp_add_rendering), and a sample older than every held one is then dropped
 * (outside the window), as is one older than a teleport (interp_restart). Sampling at render time
 * r: before the oldest sample, the oldest; between two, the slerp (orientation) and the linear
 * interpolation (position) of the two bracketing samples; exactly on one, that one; past the
 * newest, the newest (hold), or with max_extrapolate_s > 0 the newest carried on along the
 * angular and linear velocity of the last two samples for at most max_extrapolate_s seconds,
 * then held there. The velocity at r is that of the segment r falls in (between two samples, or
 * the extrapolated last one), and zero where the pose holds. */
#ifndef ORIENTD_INTERP_H
#define ORIENTD_INTERP_H

#include <stdbool.h>
#include <stdint.h>

#include "delay.h"
#include "msg.h"
#include "quat.h"

/* Samples per history. The render time lags the newest sample by the interp delay, so the history
 * must reach back delay x sender rate samples: 8 hold every sample of 100 ms at up to 70 Hz; a
 * faster sender's samples are thinned (interp_add_rendering) so that the history still spans the
 * delay, interpolating over gaps of about delay / 7. The history is 8 * 64 + 16 bytes, with the
 * render clock and the own settings 608, allocated only for objects that use interp or have
 * settings of their own. */
#define INTERP_CAP 8

struct interp_sample {
    double t; /* daemon clock, seconds */
    quat q;   /* unit */
    vec3 p;   /* metres */
};

/* An object's own smoothing (a set's "tau_ms" and "delay_ms"): KEEP uses the daemon's flag, VALUE
 * tau_s or delay_s (seconds), AUTO (the delay only) the adaptive delay. */
struct interp_own {
    enum msg_setting tau, delay;
    double tau_s, delay_s;
};

/* Samples s[0..n-1], strictly increasing in t. The caller owns the memory (store_history). The
 * object's render clock and its own smoothing settings travel with its history (one allocation,
 * made for an object in interp mode or with settings of its own, so store_object stays small);
 * smooth.c keeps them, and nothing here but interp_forget touches them. */
struct interp_history {
    struct interp_sample s[INTERP_CAP];
    double floor; /* samples older than this are dropped; -inf unless set by interp_restart */
    uint32_t n;
    struct delay_clock clock; /* delay.h */
    struct interp_own own;
};

/* Why interp_add kept or dropped a sample. */
enum interp_add_result {
    INTERP_ADDED = 0,     /* inserted in time order (the oldest may have given way) */
    INTERP_DUPLICATE = 1, /* a sample with exactly this t is held: dropped */
    INTERP_TOO_OLD = 2, /* older than every sample of a full history, or than the floor: dropped */
    INTERP_BAD = 3      /* t is not finite: dropped */
};

/* Empties the history (and clears its floor). The clock and the own settings stay. */
void interp_reset(struct interp_history *r);

/* interp_reset, and forgets the render clock and the own settings too: for recycled memory. */
void interp_forget(struct interp_history *r);

/* Empties the history and holds (t, q, p) as its only sample, and from now on drops samples older
 * than t (INTERP_TOO_OLD), so a teleport is not undone by a reordered datagram sent before it. A
 * non-finite t gives an empty history without a floor. */
void interp_restart(struct interp_history *r, double t, quat q, vec3 p);

/* Adds sample (t, q, p) by the rules above; q must be unit (the codec normalizes). A full history
 * gives up its oldest sample. */
enum interp_add_result interp_add(struct interp_history *r, double t, quat q, vec3 p);

/* As interp_add, for a history rendered at rt and later: a full history gives up its oldest sample
 * only once the next one is at or before rt (rendering never needs it again); before that (a
 * sender faster than INTERP_CAP samples per delay) it drops the sample between the closest pair
 * of neighbours, so the history keeps spanning back to rt and the render time stays bracketed.
 * smooth_apply uses this with rt = now - interp_delay_s. */
enum interp_add_result interp_add_rendering(struct interp_history *r, double t, quat q, vec3 p,
                                            double rt);

/* The pose at render time rt into *q and *p (p may be NULL) by the rules above; false (and both
 * untouched) if the history is empty. max_extrapolate_s <= 0 (or not finite) holds the newest
 * sample. */
bool interp_sample(const struct interp_history *r, double rt, double max_extrapolate_s, quat *q,
                   vec3 *p);

/* The velocity at render time rt (angular, rad/s, in the frame the samples are in, and linear,
 * m/s) by the rules above: zero for an empty history and wherever the pose holds. */
void interp_velocity(const struct interp_history *r, double rt, double max_extrapolate_s,
                     vec3 *omega, vec3 *vel);

/* Re-expresses every sample in another frame: q' = q * q_s, p' = rotate(q, p_s) + p (for an
 * object that changes parent and keeps its world pose). q must be unit. */
void interp_transform(struct interp_history *r, quat q, vec3 p);

/* True while sampling at render times after rt can still give a different orientation: rt is
 * before the newest sample, or extrapolation (max_extrapolate_s > 0, at least two samples) has
 * not yet reached its cap. False for an empty history. The tick keeps an interp object moving
 * while this holds. */
bool interp_in_motion(const struct interp_history *r, double rt, double max_extrapolate_s);

/* Number of samples held (0..INTERP_CAP), and the time of the newest (NaN if empty). */
uint32_t interp_count(const struct interp_history *r);
double interp_newest_t(const struct interp_history *r);

#endif /* ORIENTD_INTERP_H */
