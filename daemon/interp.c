/* daemon/interp.c: the interp history (see interp.h for the rules).
 *
 * The history is a sorted array rather than a circular buffer: with INTERP_CAP samples an insert
 * or an eviction moves at most 9 samples (360 bytes), and sampling needs no index arithmetic.
 * Late samples usually belong near the newest end, so searches start there. */
#include "interp.h"

#include <math.h>
#include <string.h>

void interp_reset(struct interp_history *r)
{
    r->n = 0;
    r->floor = -INFINITY;
}

void interp_forget(struct interp_history *r)
{
    interp_reset(r);
    r->clock = (struct delay_clock){0};
    r->own = (struct interp_own){MSG_SETTING_KEEP, MSG_SETTING_KEEP, 0, 0};
}

void interp_restart(struct interp_history *r, double t, quat q, vec3 p)
{
    interp_reset(r);
    if (interp_add(r, t, q, p) == INTERP_ADDED)
        r->floor = t;
}

/* Which of the INTERP_CAP + 1 samples v[] (the full history with the new one at index added) gives
 * way. The oldest, once the next one is at or before the render time rt: rendering at rt and
 * later never needs it again. Otherwise the history is too short for the delay (a fast sender), so
 * it thins out: the sample between the closest pair of neighbours goes, never the oldest (it
 * brackets rt), the newest or the one just added. */
static uint32_t victim(const struct interp_sample *v, uint32_t added, double rt)
{
    if (v[1].t <= rt)
        return 0;
    uint32_t best = 0;
    double best_gap = INFINITY;
    for (uint32_t k = 1; k < INTERP_CAP; k++) {
        double gap = v[k + 1].t - v[k - 1].t;
        if (k != added && gap < best_gap) {
            best = k;
            best_gap = gap;
        }
    }
    return best;
}

enum interp_add_result interp_add_rendering(struct interp_history *r, double t, quat q, vec3 p,
                                            double rt)
{
    uint32_t i = r->n;

    if (!isfinite(t))
        return INTERP_BAD;
    if (t < r->floor)
        return INTERP_TOO_OLD;
    while (i > 0 && r->s[i - 1].t > t)
        i--;
    if (i > 0 && r->s[i - 1].t == t)
        return INTERP_DUPLICATE;
    if (r->n < INTERP_CAP) {
        memmove(&r->s[i + 1], &r->s[i], (size_t)(r->n - i) * sizeof r->s[0]);
        r->s[i] = (struct interp_sample){t, q, p};
        r->n++;
        return INTERP_ADDED;
    }
    if (i == 0)
        return INTERP_TOO_OLD; /* older than every sample of a full history */
    struct interp_sample v[INTERP_CAP + 1];
    memcpy(v, r->s, i * sizeof v[0]);
    v[i] = (struct interp_sample){t, q, p};
    memcpy(&v[i + 1], &r->s[i], (INTERP_CAP - i) * sizeof v[0]);
    uint32_t drop = victim(v, i, rt);
    memcpy(r->s, v, drop * sizeof v[0]);
    memcpy(&r->s[drop], &v[drop + 1], (INTERP_CAP - drop) * sizeof v[0]);
    return INTERP_ADDED;
}

enum interp_add_result interp_add(struct interp_history *r, double t, quat q, vec3 p)
{
    return interp_add_rendering(r, t, q, p, INFINITY);
}

static bool extrapolates(const struct interp_history *r, double max_extrapolate_s)
{
    return r->n >= 2 && isfinite(max_extrapolate_s) && max_extrapolate_s > 0;
}

/* The velocity from sample a to sample b: the rotation from a to b in the samples' frame (the
 * shorter arc) over their interval, and the displacement over it. */
static void segment_velocity(const struct interp_sample *a, const struct interp_sample *b,
                             vec3 *omega, vec3 *vel)
{
    double dt = b->t - a->t;
    *omega = vec3_scale(quat_to_rotvec(quat_mul(b->q, quat_conj(a->q))), 1.0 / dt);
    *vel = vec3_scale(vec3_sub(b->p, a->p), 1.0 / dt);
}

/* Where rt falls: HOLD (one sample's pose, s[*i]), EXTRAPOLATE (the newest carried on for *e
 * seconds) or BETWEEN (s[*i - 1] <= rt < s[*i]). The history is not empty. */
enum place { HOLD, EXTRAPOLATE, BETWEEN };

static enum place place_of(const struct interp_history *r, double rt, double max_extrapolate_s,
                           uint32_t *i, double *e)
{
    const struct interp_sample *newest = &r->s[r->n - 1];
    *i = r->n - 1;
    if (!(rt < newest->t)) { /* past the newest, or NaN: hold or extrapolate */
        *e = rt - newest->t;
        if (!extrapolates(r, max_extrapolate_s) || !(*e > 0))
            return HOLD;
        if (*e > max_extrapolate_s)
            *e = max_extrapolate_s;
        return EXTRAPOLATE;
    }
    if (rt <= r->s[0].t) {
        *i = 0;
        return HOLD;
    }
    while (r->s[*i - 1].t > rt)
        (*i)--;
    if (rt == r->s[*i - 1].t) {
        (*i)--;
        return HOLD;
    }
    return BETWEEN;
}

bool interp_sample(const struct interp_history *r, double rt, double max_extrapolate_s, quat *q,
                   vec3 *p)
{
    if (r->n == 0)
        return false;
    uint32_t i;
    double e;
    vec3 pos;
    switch (place_of(r, rt, max_extrapolate_s, &i, &e)) {
    case HOLD:
        *q = r->s[i].q;
        pos = r->s[i].p;
        break;
    case EXTRAPOLATE: {
        vec3 omega, vel;
        segment_velocity(&r->s[i - 1], &r->s[i], &omega, &vel);
        *q = quat_integrate(r->s[i].q, omega, e);
        pos = vec3_add(r->s[i].p, vec3_scale(vel, e));
        break;
    }
    case BETWEEN:
    default: {
        const struct interp_sample *a = &r->s[i - 1], *b = &r->s[i];
        double f = (rt - a->t) / (b->t - a->t);
        *q = quat_slerp(a->q, b->q, f);
        pos = vec3_add(a->p, vec3_scale(vec3_sub(b->p, a->p), f));
        break;
    }
    }
    if (p != NULL)
        *p = pos;
    return true;
}

void interp_velocity(const struct interp_history *r, double rt, double max_extrapolate_s,
                     vec3 *omega, vec3 *vel)
{
    uint32_t i;
    double e;
    *omega = *vel = (vec3){0, 0, 0};
    if (r->n == 0)
        return;
    enum place at = place_of(r, rt, max_extrapolate_s, &i, &e);
    /* extrapolation stops at its cap: held there, the velocity is zero again */
    if (at == BETWEEN || (at == EXTRAPOLATE && rt - r->s[i].t < max_extrapolate_s))
        segment_velocity(&r->s[i - 1], &r->s[i], omega, vel);
}

void interp_transform(struct interp_history *r, quat q, vec3 p)
{
    for (uint32_t i = 0; i < r->n; i++) {
        r->s[i].q = quat_mul(q, r->s[i].q);
        r->s[i].p = vec3_add(quat_rotate(q, r->s[i].p), p);
    }
}

bool interp_in_motion(const struct interp_history *r, double rt, double max_extrapolate_s)
{
    if (r->n < 2)
        return false; /* one sample is shown unchanged at every render time */
    double end = r->s[r->n - 1].t;
    if (extrapolates(r, max_extrapolate_s))
        end += max_extrapolate_s;
    return rt < end;
}

uint32_t interp_count(const struct interp_history *r)
{
    return r->n;
}

double interp_newest_t(const struct interp_history *r)
{
    return r->n ? r->s[r->n - 1].t : NAN;
}
