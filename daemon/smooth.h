/* daemon/smooth.h: how an object's broadcast local pose (shown, shown_p) follows its target.
 * Owns the smoothing configuration, the application of one set/rotate to an object (composition,
 * mode, teleport, interp samples) and the per-tick step of one moving object or of all of them,
 * with the velocity of that step. Smoothing acts on local poses (in the parent's frame); the
 * world poses are tree.h's, composed after it.
 *
 * Modes (enum msg_mode):
 * - SNAP: shown = target as soon as the update is applied.
 * - FOLLOW: each tick shown = slerp(shown, target, f) and shown_p = shown_p + f (target_p -
 *   shown_p), f = 1 - exp(-dt / tau_s), frame-rate independent; the step is capped at
 *   max_rad_per_s * dt (angle) and max_m_per_s * dt (distance) when those are > 0; within
 *   settle_rad and settle_m of the target shown snaps to it and the object is settled (off the
 *   MOVING list). Slerp and lerp with a fraction in [0, 1] never overshoot.
 * - INTERP: the pose of the interp history at render time now - d (interp.h: slerp for q, linear
 *   for p); the target is the newest sample. d is the object's delay, moved by its render clock
 *   (delay.h) toward a fixed delay or, with auto, the estimator's goal, never jumping. The object
 *   is moving while the render time has not passed the newest sample (plus the extrapolation
 *   cap).
 * Each object may have its own tau and delay (a set's "tau_ms" and "delay_ms", kept with its
 * interp history: interp.h's struct interp_own); otherwise the daemon's flags apply.
 * A new object (updates == 0) starts at its first target: no swing from identity. A teleport
 * sets shown = target at once in every mode (and restarts an interp history from that sample).
 *
 * Velocity (store.h: omega, vel, in the parent's frame): follow, the step just taken over its dt;
 * interp, the segment of samples around the render time; zero for snap, a teleport and a settled
 * object. Every change of shown, and a velocity that drops to zero, is recorded with
 * store_mark_changed(tick), so it goes out in the frame of that tick. Time: daemon clock seconds.
 * No allocation except an object's first interp history. */
#ifndef ORIENTD_SMOOTH_H
#define ORIENTD_SMOOTH_H

#include <stdbool.h>
#include <stdint.h>

#include "delay.h"
#include "msg.h"
#include "quat.h"
#include "store.h"

/* Errors follow state.h: 0 or a negative libuv code. */

/* Defaults of the daemon's flags, in the units used here. */
#define SMOOTH_TAU_DEFAULT_S        0.100 /* --smoothing-ms 100 */
#define SMOOTH_SETTLE_DEFAULT_RAD   1e-6  /* --settle-rad */
#define SMOOTH_SETTLE_DEFAULT_M     1e-6  /* --settle-m */
#define SMOOTH_INTERP_DELAY_DEFAULT 0.100 /* --interp-delay-ms 100 */

/* Smoothing parameters; set once from the flags, read-only afterwards. */
struct smooth_config {
    double tau_s;               /* follow time constant (s); <= 0 follows like snap */
    double max_rad_per_s;       /* follow angular speed cap (rad/s); <= 0 = off */
    double settle_rad;          /* follow: within this angle of the target, snap and settle */
    double max_m_per_s;         /* follow linear speed cap (m/s); <= 0 = off */
    double settle_m;            /* follow: ...and within this distance */
    double interp_delay_s;      /* interp: render time = now - this */
    bool interp_delay_auto;     /* interp: the adaptive delay instead (delay.h) */
    struct delay_params delay;  /* ...its estimator's weights and bounds */
    double max_extrapolate_s;   /* interp: extrapolate past the newest sample at most this long */
    enum msg_mode default_mode; /* for a new object whose update names no mode; never DEFAULT */
};

/* Fills c with the daemon's defaults: tau 0.1 s, no speed caps, settle 1e-6 rad and 1e-6 m,
 * interp delay 0.1 s (fixed; delay_params_default for auto), no extrapolation, FOLLOW. */
void smooth_config_default(struct smooth_config *c);

/* What one set or rotate does to an object's target. */
enum smooth_op {
    SMOOTH_SET = 0,          /* target = q (if has_q), target_p = p (if has_p) */
    SMOOTH_ROTATE_WORLD = 1, /* target = q * target, target_p += p (in the parent's frame) */
    SMOOTH_ROTATE_LOCAL = 2  /* target_p += rotate(target, p), then target = target * q */
};

struct smooth_update {
    enum smooth_op op;
    bool has_q; /* set: false keeps the target orientation (rotate: q is the identity) */
    quat q;     /* unit: the new target (set) or the delta (rotate) */
    bool has_p; /* a position (set) or translation (rotate) is given */
    vec3 p;
    enum msg_mode mode; /* MSG_MODE_DEFAULT keeps the object's mode (new object: default_mode) */
    bool teleport;      /* shown = target at once, whatever the mode */
    double sample_t;    /* interp: the sample's time on the daemon clock (mapped sender t, or
                           the arrival time when the request has no t) */
    struct msg_smoothing smoothing; /* the object's own tau and delay, from now on */
    bool exact; /* set: q is another daemon's target (merge.h), unit already and kept bit for bit,
                   so that every daemon holds the same target; else it is renormalized */
};

/* The local pose u makes from o's current target (a set's own, a rotate's composition,
 * renormalized), as smooth_apply composes it: what a tap reports, since a set of it reproduces
 * u. Call before smooth_apply. */
void smooth_target(const struct store_object *o, const struct smooth_update *u, quat *q, vec3 *p);

/* Fills *u from a parsed set or rotate (op, orientation, p or dp, mode, teleport, frame,
 * smoothing) and sample_t. False (u untouched) if m is not a set or rotate. */
bool smooth_update_from_msg(const struct msg_update *m, double sample_t, struct smooth_update *u);

/* Applies u to o at now: sets the mode and the object's own tau and delay if given, composes the
 * target, starts a new object at
 * its target, teleports, or adds an interp sample (not for an update with neither an orientation
 * nor a position, in the object's own mode: its target stays); puts o on the MOVING list if it must
 * move; records a change of shown for tick (the tick whose frame carries it: the next tick when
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

/* Interp objects stepped by one tick, by their delay: at most 5, 10, 20, 40, 80, 160, 320 ms, and
 * more (stats' interp_delay). */
#define SMOOTH_DELAY_BUCKETS 8
struct smooth_delays {
    uint32_t count[SMOOTH_DELAY_BUCKETS];
};

/* One tick: smooth_step on every object of the MOVING list (settled ones leave it). Cost grows
 * with the moving objects only. Returns how many objects' shown changed in this tick. delays
 * (may be NULL) is filled with the interp objects stepped, by delay. */
uint32_t smooth_tick(const struct smooth_config *c, struct store *s, double now, double dt,
                     uint64_t tick, struct smooth_delays *delays);

/* An interp object's render time at now: now minus its delay, its render clock advanced to now
 * (smooth_apply and the tick do the same, so calling it changes nothing they would not). For an
 * object without a history, now minus the delay it would start with. */
double smooth_render_time(const struct smooth_config *c, struct store_object *o, double now);

/* The object's own tau and delay as a set would give them (KEEP where it has none): for a tap
 * and a snapshot. */
void smooth_own_settings(const struct store_object *o, struct msg_smoothing *out);

/* Gives o the settings of m as a set does (KEEP leaves one, DAEMON drops it; the numbers in range,
 * as the codec checks), kept with its interp history (allocated here when m sets one). 0, or
 * UV_ENOMEM with o unchanged. smooth_apply calls it; a snapshot's restore too. */
int smooth_set_own(struct store *s, struct store_object *o, const struct msg_smoothing *m);

/* An object's smoothing as get shows it: the tau (s) and delay (s) in effect, whether the delay
 * adapts, and its estimator's interval and spread (s; NaN unless auto and measured). */
struct smooth_info {
    double tau_s, delay_s, interval_s, spread_s;
    bool delay_auto;
};
void smooth_info_of(const struct smooth_config *c, const struct store_object *o,
                    struct smooth_info *out);

#endif /* ORIENTD_SMOOTH_H */
