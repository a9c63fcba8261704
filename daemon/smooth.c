/* daemon/smooth.c: applying updates to objects and stepping moving objects (see smooth.h).
 *
 * Follow decays the angle and the distance to the target by exactly exp(-dt / tau) per step:
 * moving a fraction f of the way along the geodesic (slerp, at constant angular speed) and the
 * straight line leaves (1 - f) of each, and f = -expm1(-dt / tau) keeps full precision for dt
 * much smaller than tau. */
#include "smooth.h"

#include <math.h>
#include <uv.h>

#include "interp.h"

void smooth_config_default(struct smooth_config *c)
{
    c->tau_s = SMOOTH_TAU_DEFAULT_S;
    c->max_rad_per_s = 0;
    c->settle_rad = SMOOTH_SETTLE_DEFAULT_RAD;
    c->max_m_per_s = 0;
    c->settle_m = SMOOTH_SETTLE_DEFAULT_M;
    c->interp_delay_s = SMOOTH_INTERP_DELAY_DEFAULT;
    c->interp_delay_auto = false;
    delay_params_default(&c->delay);
    c->max_extrapolate_s = 0;
    c->default_mode = MSG_MODE_FOLLOW;
}

bool smooth_update_from_msg(const struct msg_update *m, double sample_t, struct smooth_update *u)
{
    if (m->op == MSG_OP_SET)
        u->op = SMOOTH_SET;
    else if (m->op == MSG_OP_ROTATE)
        u->op = m->space == MSG_SPACE_LOCAL ? SMOOTH_ROTATE_LOCAL : SMOOTH_ROTATE_WORLD;
    else
        return false;
    u->has_q = m->form != MSG_ORIENT_NONE;
    u->q = u->has_q ? m->q : quat_identity();
    u->has_p = m->has_p;
    u->p = m->has_p ? m->p : (vec3){0, 0, 0};
    u->mode = m->mode;
    u->teleport = m->teleport;
    u->sample_t = sample_t;
    u->smoothing = m->smoothing;
    u->exact = false;
    return true;
}

static bool same_quat(quat a, quat b)
{
    return a.w == b.w && a.x == b.x && a.y == b.y && a.z == b.z;
}

static bool same_vec3(vec3 a, vec3 b)
{
    return a.x == b.x && a.y == b.y && a.z == b.z;
}

static bool is_zero(vec3 v)
{
    return v.x == 0 && v.y == 0 && v.z == 0;
}

static const vec3 zero3 = {0, 0, 0};

/* Sets the broadcast pose to (q, p) and records the change, if it is one (or always, when
 * force). */
static void show(struct store *s, struct store_object *o, quat q, vec3 p, uint64_t tick, bool force)
{
    if (!force && same_quat(o->shown, q) && same_vec3(o->shown_p, p))
        return;
    o->shown = q;
    o->shown_p = p;
    store_mark_changed(s, o, tick);
}

/* Sets the velocity; one that drops to zero is a change too (the subscribers see it stop, and
 * the object's subtree is composed again without it). */
static void set_velocity(struct store *s, struct store_object *o, vec3 omega, vec3 vel,
                         uint64_t tick)
{
    if (is_zero(omega) && is_zero(vel) && !(is_zero(o->omega) && is_zero(o->vel)))
        store_mark_changed(s, o, tick);
    o->omega = omega;
    o->vel = vel;
}

static void show_target(struct store *s, struct store_object *o, uint64_t tick, bool force)
{
    show(s, o, o->target, o->target_p, tick, force);
    set_velocity(s, o, zero3, zero3, tick);
}

static bool valid_mode(enum msg_mode m)
{
    return m == MSG_MODE_SNAP || m == MSG_MODE_FOLLOW || m == MSG_MODE_INTERP;
}

static enum msg_mode resolve_mode(const struct smooth_config *c, const struct store_object *o,
                                  enum msg_mode requested)
{
    if (valid_mode(requested))
        return requested;
    if (o->updates > 0)
        return o->mode;
    return valid_mode(c->default_mode) ? c->default_mode : MSG_MODE_FOLLOW;
}

/* ---- The object's own tau and delay ---------------------------------------------------- */

static const struct interp_own no_own = {MSG_SETTING_KEEP, MSG_SETTING_KEEP, 0, 0};

static const struct interp_own *own_of(const struct store_object *o)
{
    return o->history != NULL ? &o->history->own : &no_own;
}

static double tau_of(const struct smooth_config *c, const struct store_object *o)
{
    const struct interp_own *own = own_of(o);
    return own->tau == MSG_SETTING_VALUE ? own->tau_s : c->tau_s;
}

static bool delay_auto(const struct smooth_config *c, const struct store_object *o)
{
    enum msg_setting d = own_of(o)->delay;
    return d == MSG_SETTING_AUTO || (d == MSG_SETTING_KEEP && c->interp_delay_auto);
}

static double delay_fixed(const struct smooth_config *c, const struct store_object *o)
{
    const struct interp_own *own = own_of(o);
    return own->delay == MSG_SETTING_VALUE ? own->delay_s : c->interp_delay_s;
}

/* Where o's render clock is heading: its fixed delay, or the estimator's goal (NaN, so the clock
 * holds, until the estimator has measured an interval). */
static double delay_goal_of(const struct smooth_config *c, const struct store_object *o,
                            const struct delay_clock *k)
{
    return delay_auto(c, o) ? delay_goal(k, &c->delay) : delay_fixed(c, o);
}

/* The delay a fresh history starts at: the fixed one, or for auto the default fixed delay within
 * the estimator's bounds (it adapts from there once two samples have come). */
static double delay_start_of(const struct smooth_config *c, const struct store_object *o)
{
    if (delay_auto(c, o))
        return fmin(fmax(SMOOTH_INTERP_DELAY_DEFAULT, c->delay.min_s), c->delay.max_s);
    return delay_fixed(c, o);
}

double smooth_render_time(const struct smooth_config *c, struct store_object *o, double now)
{
    if (o->history == NULL)
        return now - delay_start_of(c, o);
    struct delay_clock *k = &o->history->clock;
    return now - delay_advance(k, delay_goal_of(c, o, k), now);
}

void smooth_info_of(const struct smooth_config *c, const struct store_object *o,
                    struct smooth_info *out)
{
    out->tau_s = tau_of(c, o);
    out->delay_auto = delay_auto(c, o);
    out->interval_s = out->spread_s = NAN;
    if (o->history == NULL || o->mode != MSG_MODE_INTERP) {
        out->delay_s = delay_start_of(c, o);
        return;
    }
    const struct delay_clock *k = &o->history->clock;
    out->delay_s = delay_current(k);
    if (out->delay_auto) {
        out->interval_s = delay_interval(k);
        out->spread_s = delay_spread(k);
    }
}

void smooth_own_settings(const struct store_object *o, struct msg_smoothing *out)
{
    const struct interp_own *own = own_of(o);
    *out = (struct msg_smoothing){own->tau, own->delay, own->tau_s * 1000.0, own->delay_s * 1000.0};
}

/* One setting a set or rotate gives (KEEP: unchanged; DAEMON: back to the flag's). */
static void set_own(enum msg_setting given, double ms, enum msg_setting *own, double *s)
{
    if (given == MSG_SETTING_KEEP)
        return;
    *own = given == MSG_SETTING_DAEMON ? MSG_SETTING_KEEP : given;
    *s = given == MSG_SETTING_VALUE ? ms / 1000.0 : 0;
}

int smooth_set_own(struct store *s, struct store_object *o, const struct msg_smoothing *m)
{
    bool sets = m->tau == MSG_SETTING_VALUE || m->delay == MSG_SETTING_VALUE ||
                m->delay == MSG_SETTING_AUTO;
    if (o->history == NULL && !sets)
        return 0; /* nothing of its own to keep or to drop */
    struct interp_history *h = store_history(s, o);
    if (h == NULL)
        return UV_ENOMEM;
    set_own(m->tau, m->tau_ms, &h->own.tau, &h->own.tau_s);
    set_own(m->delay, m->delay_ms, &h->own.delay, &h->own.delay_s);
    return 0;
}

/* smooth_set_own, and *was gets what o had, for restore_own. */
static int apply_own(struct store *s, struct store_object *o, const struct msg_smoothing *m,
                     struct interp_own *was)
{
    *was = *own_of(o);
    return smooth_set_own(s, o, m);
}

static void restore_own(struct store_object *o, const struct interp_own *was)
{
    if (o->history != NULL)
        o->history->own = *was;
}

/* ---- Applying an update ---------------------------------------------------------------- */

struct target {
    quat q;
    vec3 p;
};

/* The composed target, renormalized so that long chains of rotates do not drift off unit. */
static struct target compose(const struct store_object *o, const struct smooth_update *u)
{
    struct target t = {o->target, o->target_p};
    quat q = t.q, out;
    if (u->op == SMOOTH_SET) {
        if (u->has_q)
            q = u->q;
        if (u->has_p)
            t.p = u->p;
    } else if (u->op == SMOOTH_ROTATE_WORLD) {
        q = quat_mul(u->q, t.q);
        t.p = vec3_add(t.p, u->p);
    } else {
        t.p = vec3_add(t.p, quat_rotate(t.q, u->p)); /* along its axes before the turn */
        q = quat_mul(t.q, u->q);
    }
    if (u->op == SMOOTH_SET && u->has_q && u->exact)
        t.q = q;
    else if (quat_normalize(q, &out)) /* only non-unit garbage fails, never from the codec */
        t.q = out;
    return t;
}

void smooth_target(const struct store_object *o, const struct smooth_update *u, quat *q, vec3 *p)
{
    struct target t = compose(o, u);
    *q = t.q;
    *p = t.p;
}

/* Interp: puts the new sample in o's history and feeds its time to the delay estimator; the
 * target becomes the newest sample. A fresh history (a new object, or a switch into interp)
 * starts its render clock (delay_start_of). A teleport restarts the history from its sample
 * (older ones, reordered, are dropped from then on) and keeps the clock; a new object starts
 * with an empty history; a history that starts in an object already shown elsewhere
 * (a switch from follow or snap) is seeded with shown at the current render time, so the switch
 * blends instead of jumping. A sample the history drops (duplicate time, too old, not finite) is
 * UV_EALREADY with o unchanged: the history is untouched (interp_add_rendering changes nothing
 * when it drops), and a fresh history only matters once o->mode becomes interp, which the caller
 * then does not do. */
static int add_sample(const struct smooth_config *c, struct store *s, struct store_object *o,
                      const struct smooth_update *u, struct target t, double now, bool first)
{
    struct interp_history *history = store_history(s, o);
    if (history == NULL)
        return UV_ENOMEM;
    bool fresh = first || o->mode != MSG_MODE_INTERP;
    struct delay_clock clock = history->clock; /* restored if the sample is dropped */
    if (fresh)
        delay_start(&history->clock, delay_start_of(c, o), now);
    double rt = smooth_render_time(c, o, now);
    if (u->teleport) {
        interp_restart(history, u->sample_t, t.q, t.p);
    } else {
        if (fresh) {
            interp_reset(history);
            if (!first && rt < u->sample_t) /* into an empty history: only a NaN rt is dropped */
                (void)interp_add(history, rt, o->shown, o->shown_p);
        }
        if (interp_add_rendering(history, u->sample_t, t.q, t.p, rt) != INTERP_ADDED) {
            history->clock = clock;
            return UV_EALREADY;
        }
    }
    delay_observe(&history->clock, u->sample_t, now);
    uint32_t n = interp_count(history);
    /* empty only if sample_t was not finite */
    o->target = n > 0 ? history->s[n - 1].q : t.q;
    o->target_p = n > 0 ? history->s[n - 1].p : t.p;
    return 0;
}

int smooth_apply(const struct smooth_config *c, struct store *s, struct store_object *o,
                 const struct smooth_update *u, double now, uint64_t tick)
{
    bool first = o->updates == 0;
    enum msg_mode mode = resolve_mode(c, o, u->mode);
    struct interp_own was;
    int err = apply_own(s, o, &u->smoothing, &was);
    if (err != 0)
        return err;
    struct target target = compose(o, u);
    /* An update that gives neither an orientation nor a position (a change of parent alone)
     * leaves the target where it is, and is no interp sample: one stamped with its arrival
     * time would outrank a sender's later-arriving sample stamped earlier. */
    bool no_sample = !u->has_q && !u->has_p && !first && !u->teleport && o->mode == mode;

    if (no_sample) {
        /* the target is unchanged: nothing to add */
    } else if (mode == MSG_MODE_INTERP) {
        err = add_sample(c, s, o, u, target, now, first);
        if (err != 0) {
            restore_own(o, &was);
            return err;
        }
    } else {
        o->target = target.q;
        o->target_p = target.p;
    }
    o->mode = mode;
    if (u->has_p)
        o->has_p = true;
    if (first || u->teleport) {
        show_target(s, o, tick, true);
        store_set_moving(s, o, false);
    } else if (mode == MSG_MODE_SNAP) {
        show_target(s, o, tick, false);
        store_set_moving(s, o, false);
    } else if (mode == MSG_MODE_INTERP || !same_quat(o->shown, o->target) ||
               !same_vec3(o->shown_p, o->target_p)) {
        store_set_moving(s, o, true);
    }
    store_touch(s, o, now);
    return 0;
}

/* What one follow step may do, the same for every object of a tick with the daemon's tau: the
 * fraction of the remaining angle to cover (0: dt unusable, change nothing) and the speed cap in
 * radians for this step (0: off). Computed once per tick by smooth_tick, so expm1 is not paid per
 * object (only by objects with a tau of their own). */
struct follow_step {
    double f;
    double cap_rad, cap_m;
    double dt; /* for the velocity */
};

static struct follow_step follow_step_for(const struct smooth_config *c, double tau_s, double dt)
{
    struct follow_step fs = {0, 0, 0, 0};
    if (!(dt > 0) || !isfinite(dt))
        return fs;
    fs.f = tau_s > 0 ? -expm1(-dt / tau_s) : 1.0;
    if (c->max_rad_per_s > 0)
        fs.cap_rad = c->max_rad_per_s * dt;
    if (c->max_m_per_s > 0)
        fs.cap_m = c->max_m_per_s * dt;
    fs.dt = dt;
    return fs;
}

/* Follow's trigonometry. Most follow steps are at small angles (the angle decays exponentially,
 * and an object driven steadily lags its target by a few degrees), where Taylor series are exact
 * to rounding and several times cheaper than atan2 and sincos. Below this bound on the argument
 * (the tangent of the half angle for atan, the half angle for sin and cos) the first omitted
 * term is under 2^-60 of the result. */
#define SMOOTH_SERIES_MAX 0.125

/* atan(x) for |x| <= SMOOTH_SERIES_MAX: x (1 - x^2/3 + x^4/5 - ... + x^20/21), by Horner,
 * written out (a loop is not unrolled at -O2 and costs twice the arithmetic). */
static double atan_small(double x)
{
    double u = x * x;
    double p = 1.0 / 17 - u * (1.0 / 19 - u * (1.0 / 21));
    p = 1.0 / 9 - u * (1.0 / 11 - u * (1.0 / 13 - u * (1.0 / 15 - u * p)));
    p = 1.0 - u * (1.0 / 3 - u * (1.0 / 5 - u * (1.0 / 7 - u * p)));
    return x * p;
}

/* sin(h) and cos(h) for |h| <= SMOOTH_SERIES_MAX, through the h^15 and h^14 terms:
 * sin h = h (1 - u/3! + u^2/5! - ...), cos h = 1 - u/2! + u^2/4! - ..., u = h^2. */
static void sincos_small(double h, double *sn, double *cs)
{
    double u = h * h;
    double ps =
        1.0 / 5040 -
        u * (1.0 / 362880 - u * (1.0 / 39916800 - u * (1.0 / 6227020800.0 - u / 1307674368000.0)));
    double pc = 1.0 / 720 -
                u * (1.0 / 40320 - u * (1.0 / 3628800 - u * (1.0 / 479001600 - u / 87178291200.0)));
    *sn = h * (1.0 - u * (1.0 / 6 - u * (1.0 / 120 - u * ps)));
    *cs = 1.0 - u * (1.0 / 2 - u * (1.0 / 24 - u * pc));
}

/* atan2(y, x) for y >= 0, x >= 0 (a half angle in [0, pi/2]); NaN for NaN input. */
static double half_angle(double y, double x)
{
    return y <= SMOOTH_SERIES_MAX * x ? atan_small(y / x) : atan2(y, x);
}

static void half_sincos(double h, double *sn, double *cs)
{
    if (h <= SMOOTH_SERIES_MAX) {
        sincos_small(h, sn, cs);
    } else {
        *sn = sin(h);
        *cs = cos(h);
    }
}

/* Hamilton products for the follow step, written out here because quat.h's functions live in
 * another translation unit: called per moving object per tick, passing quaternions by value
 * through calls cost more than the arithmetic (measured: about half of a step). */
static inline quat mul(quat a, quat b)
{
    return (quat){a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
                  a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                  a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                  a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

/* conj(a) * b: the rotation from a to b in a's frame. */
static inline quat conj_mul(quat a, quat b)
{
    return mul((quat){a.w, -a.x, -a.y, -a.z}, b);
}

static inline vec3 rotate(quat q, vec3 v)
{
    quat r = mul(mul(q, (quat){0, v.x, v.y, v.z}), (quat){q.w, -q.x, -q.y, -q.z});
    return (vec3){r.x, r.y, r.z};
}

/* The fraction of a remaining amount (an angle or a distance) one step covers: f, or less under
 * the cap (0: none) for this step. */
static double capped(double f, double amount, double cap)
{
    return cap > 0 && f * amount > cap ? cap / amount : f;
}

/* Follow: one exponential step toward the target; false once settled on it. The relative
 * rotation r = shown^-1 target gives the angle (accurate at any size: atan2, no acos) and the
 * axis, and shown * r^f moves exactly f of the way along the shorter arc: the same as
 * quat_slerp(shown, target, f), with one atan and one sincos instead of acos and three sines.
 * The position moves f of the straight way. The velocity is the step over dt: the rotation's
 * axis taken to the parent's frame (rotate(shown, axis)) times its angle, and the displacement. */
static bool step_follow(const struct smooth_config *c, struct store *s, struct store_object *o,
                        struct follow_step fs, uint64_t tick)
{
    quat r = conj_mul(o->shown, o->target);
    double sign = r.w < 0 ? -1.0 : 1.0; /* the shorter arc: r or -r, whichever has w >= 0 */
    double w = sign * r.w, sv = sqrt(r.x * r.x + r.y * r.y + r.z * r.z);
    double angle = 2.0 * half_angle(sv, w);
    vec3 d = {o->target_p.x - o->shown_p.x, o->target_p.y - o->shown_p.y,
              o->target_p.z - o->shown_p.z};
    double dist = sqrt(d.x * d.x + d.y * d.y + d.z * d.z);

    /* NaN too: never leave an object stuck on garbage */
    bool turned = !(angle > c->settle_rad), moved = !(dist > c->settle_m);
    if (turned && moved) {
        show_target(s, o, tick, false);
        return false;
    }
    if (!(fs.f > 0))
        return true;
    double fq = turned ? 1.0 : capped(fs.f, angle, fs.cap_rad);
    double fp = moved ? 1.0 : capped(fs.f, dist, fs.cap_m);
    if ((1.0 - fq) * angle <= c->settle_rad && (1.0 - fp) * dist <= c->settle_m) {
        show_target(s, o, tick, false);
        return false;
    }
    quat q = o->target;
    vec3 omega = {0, 0, 0};
    if (fq < 1.0) {
        double sn, cs, step = fq * angle;
        half_sincos(0.5 * step, &sn, &cs);
        double k = sign * sn / sv;
        q = mul(o->shown, (quat){cs, r.x * k, r.y * k, r.z * k});
        double n = 1.0 / sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
        q = (quat){q.w * n, q.x * n, q.y * n, q.z * n};
        double a = sign * step / (sv * fs.dt);
        omega = rotate(o->shown, (vec3){r.x * a, r.y * a, r.z * a});
    }
    vec3 p = fp < 1.0
                 ? (vec3){o->shown_p.x + fp * d.x, o->shown_p.y + fp * d.y, o->shown_p.z + fp * d.z}
                 : o->target_p;
    vec3 vel = {(p.x - o->shown_p.x) / fs.dt, (p.y - o->shown_p.y) / fs.dt,
                (p.z - o->shown_p.z) / fs.dt};
    show(s, o, q, p, tick, false);
    set_velocity(s, o, omega, vel, tick);
    return true;
}

/* The bucket of smooth_delays for a delay of d seconds. */
static unsigned delay_bucket(double d)
{
    unsigned b = 0;
    for (double edge = 0.005; b < SMOOTH_DELAY_BUCKETS - 1 && !(d <= edge); edge *= 2)
        b++;
    return b;
}

/* Interp: the history's pose at render time; moving while later render times can differ. */
static bool step_interp(const struct smooth_config *c, struct store *s, struct store_object *o,
                        double now, uint64_t tick, struct smooth_delays *delays)
{
    double rt = smooth_render_time(c, o, now);
    if (delays != NULL)
        delays->count[delay_bucket(now - rt)]++;
    quat q;
    vec3 p, omega, vel;

    if (o->history == NULL || !interp_sample(o->history, rt, c->max_extrapolate_s, &q, &p)) {
        show_target(s, o, tick, false);
        return false;
    }
    show(s, o, q, p, tick, false);
    interp_velocity(o->history, rt, c->max_extrapolate_s, &omega, &vel);
    set_velocity(s, o, omega, vel, tick);
    return interp_in_motion(o->history, rt, c->max_extrapolate_s);
}

static bool step(const struct smooth_config *c, struct store *s, struct store_object *o, double now,
                 const struct follow_step *fs, double dt, uint64_t tick,
                 struct smooth_delays *delays)
{
    bool moving;

    if (o->mode == MSG_MODE_INTERP) {
        moving = step_interp(c, s, o, now, tick, delays);
    } else if (o->mode == MSG_MODE_SNAP) {
        show_target(s, o, tick, false);
        moving = false;
    } else if (o->history != NULL && o->history->own.tau == MSG_SETTING_VALUE) {
        moving = step_follow(c, s, o, follow_step_for(c, o->history->own.tau_s, dt), tick);
    } else {
        moving = step_follow(c, s, o, *fs, tick);
    }
    if (!moving)
        store_set_moving(s, o, false);
    return moving;
}

bool smooth_step(const struct smooth_config *c, struct store *s, struct store_object *o, double now,
                 double dt, uint64_t tick)
{
    struct follow_step fs = follow_step_for(c, c->tau_s, dt);
    return step(c, s, o, now, &fs, dt, tick, NULL);
}

uint32_t smooth_tick(const struct smooth_config *c, struct store *s, double now, double dt,
                     uint64_t tick, struct smooth_delays *delays)
{
    struct follow_step fs = follow_step_for(c, c->tau_s, dt);
    uint32_t changed = 0;
    struct store_object *next;

    if (delays != NULL)
        *delays = (struct smooth_delays){{0}};
    for (struct store_object *o = store_moving_first(s); o != NULL; o = next) {
        next = store_moving_next(s, o);
        step(c, s, o, now, &fs, dt, tick, delays);
        changed += o->shown_tick == tick;
    }
    return changed;
}
