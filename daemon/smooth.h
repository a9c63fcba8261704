/* daemon/smooth.h: how an object's broadcast orientation (shown) follows its target. Owns the
 * smoothing configuration, the application of one set/rotate to an object (composition, mode,
 * teleport, interp samples) and the per-tick step of one moving object or of all of them.
 *
 * Modes (enum msg_mode):
 * - SNAP: shown = target as soon as the update is applied.
 * - FOLLOW: each tick shown = slerp(shown, target, 1 - exp(-dt / tau_s)), frame-rate independent;
 *   the step angle is capped at max_rad_per_s * dt when that is > 0; within settle_rad of the
 *   target shown snaps to it and the object is settled (off the MOVING list). Slerp with a
 *   fraction in [0, 1] along the shorter arc never overshoots.
 * - INTERP: shown = the interp history sampled at render time now - interp_delay_s (interp.h); the
 *   target is the newest sample. The object is moving while the render time has not passed the
 *   newest sample (plus the extrapolation cap).
 * A new object (updates == 0) starts at its first target: no swing from identity. A teleport
 * sets shown = target at once in every mode (and restarts an interp history from that sample).
 *
 * Every change of shown is recorded with store_mark_changed(tick), so it goes out in the frame
 * of that tick. Time: daemon clock seconds. No allocation except an object's first interp history.
 */
#ifndef ORIENTD_SMOOTH_H
#define ORIENTD_SMOOTH_H

#include <stdbool.h>
#include <stdint.h>

#include "msg.h"
#include "quat.h"
#include "store.h"

/* Errors follow state.h: 0 or a negative libuv code. */

/* Defaults of the daemon's flags, in the units used here. */
#define SMOOTH_TAU_DEFAULT_S        0.100 /* --smoothing-ms 100 */
#define SMOOTH_SETTLE_DEFAULT_RAD   1e-6  /* --settle-rad */
#define SMOOTH_INTERP_DELAY_DEFAULT 0.100 /* --interp-delay-ms 100 */

/* Smoothing parameters; set once from the flags, read-only afterwards. */
struct smooth_config {
    double tau_s;               /* follow time constant (s); <= 0 follows like snap */
    double max_rad_per_s;       /* follow angular speed cap (rad/s); <= 0 = off */
    double settle_rad;          /* follow: within this angle of the target, snap and settle */
    double interp_delay_s;      /* interp: render time = now - this */
    double max_extrapolate_s;   /* interp: extrapolate past the newest sample at most this long */
    enum msg_mode default_mode; /* for a new object whose update names no mode; never DEFAULT */
};

/* Fills c with the daemon's defaults: tau 0.1 s, no speed cap, settle 1e-6 rad, interp delay
 * 0.1 s, no extrapolation, FOLLOW. */
void smooth_config_default(struct smooth_config *c);

/* What one set or rotate does to an object. */
enum smooth_op {
    SMOOTH_SET = 0,          /* target = q */
    SMOOTH_ROTATE_WORLD = 1, /* target = q * target (delta in the world frame) */
    SMOOTH_ROTATE_LOCAL = 2  /* target = target * q (delta in the object's frame) */
};

struct smooth_update {
    enum smooth_op op;
    quat q;             /* unit: the new target (set) or the delta (rotate) */
    enum msg_mode mode; /* MSG_MODE_DEFAULT keeps the object's mode (new object: default_mode) */
    bool teleport;      /* shown = target at once, whatever the mode */
    double sample_t;    /* interp: the sample's time on the daemon clock (mapped sender t, or
                           the arrival time when the request has no t) */
};

/* Fills *u from a parsed set or rotate (op, q, mode, teleport, frame) and sample_t. False (u
 * untouched) if req is not a set or rotate. */
bool smooth_update_from_request(const struct msg_request *req, double sample_t,
                                struct smooth_update *u);

/* Applies u to o at now: sets the mode if given, composes the target, starts a new object at
 * its target, teleports, or adds an interp sample; puts o on the MOVING list if it must move;
 * records a change of shown for tick (the tick whose frame carries it: the next tick when
 * called between ticks); then store_touch(s, o, now). The seq check comes before and the seq
 * is recorded after, only if this succeeds (store_seq_newer, store_seq_record).
 * 0; UV_EALREADY if the interp history drops the sample (its time is held already, it is older
 * than a full history or a teleport, or it is not finite: interp.h); UV_ENOMEM if the first
 * interp history cannot be allocated. After an error o is unchanged (not touched either). */
int smooth_apply(const struct smooth_config *c, struct store *s, struct store_object *o,
                 const struct smooth_update *u, double now, uint64_t tick);

/* Advances one object by dt seconds (the real elapsed time since the previous tick; dt <= 0 or
 * not finite changes nothing for follow) to time now, by its mode. Records a change of shown
 * for tick. Takes o off the MOVING list when it has settled and returns false; true while it
 * still moves. Call only for objects on the MOVING list. */
bool smooth_step(const struct smooth_config *c, struct store *s, struct store_object *o, double now,
                 double dt, uint64_t tick);

/* One tick: smooth_step on every object of the MOVING list (settled ones leave it). Cost grows
 * with the moving objects only. Returns how many objects' shown changed in this tick. */
uint32_t smooth_tick(const struct smooth_config *c, struct store *s, double now, double dt,
                     uint64_t tick);

#endif /* ORIENTD_SMOOTH_H */
