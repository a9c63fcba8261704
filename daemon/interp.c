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

void interp_restart(struct interp_history *r, double t, quat q)
{
    interp_reset(r);
    if (interp_add(r, t, q) == INTERP_ADDED)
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

enum interp_add_result interp_add_rendering(struct interp_history *r, double t, quat q, double rt)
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
        r->s[i] = (struct interp_sample){t, q};
        r->n++;
        return INTERP_ADDED;
    }
    if (i == 0)
        return INTERP_TOO_OLD; /* older than every sample of a full history */
    struct interp_sample v[INTERP_CAP + 1];
    memcpy(v, r->s, i * sizeof v[0]);
    v[i] = (struct interp_sample){t, q};
    memcpy(&v[i + 1], &r->s[i], (INTERP_CAP - i) * sizeof v[0]);
    uint32_t drop = victim(v, i, rt);
    memcpy(r->s, v, drop * sizeof v[0]);
    memcpy(&r->s[drop], &v[drop + 1], (INTERP_CAP - drop) * sizeof v[0]);
    return INTERP_ADDED;
}

enum interp_add_result interp_add(struct interp_history *r, double t, quat q)
{
    return interp_add_rendering(r, t, q, INFINITY);
}

static bool extrapolates(const struct interp_history *r, double max_extrapolate_s)
{
    return r->n >= 2 && isfinite(max_extrapolate_s) && max_extrapolate_s > 0;
}

/* The newest sample carried on for e seconds along the world-frame angular velocity of the
 * last two samples (the rotation from the second newest to the newest, over their interval). */
static quat extrapolate(const struct interp_history *r, double e)
{
    const struct interp_sample *a = &r->s[r->n - 2], *b = &r->s[r->n - 1];
    vec3 rv = quat_to_rotvec(quat_mul(b->q, quat_conj(a->q)));
    vec3 omega = vec3_scale(rv, 1.0 / (b->t - a->t));
    return quat_integrate(b->q, omega, e);
}

bool interp_sample(const struct interp_history *r, double rt, double max_extrapolate_s, quat *out)
{
    if (r->n == 0)
        return false;
    const struct interp_sample *newest = &r->s[r->n - 1];
    if (!(rt < newest->t)) { /* past the newest, or NaN: hold or extrapolate */
        double e = rt - newest->t;
        if (!extrapolates(r, max_extrapolate_s) || !(e > 0))
            *out = newest->q;
        else
            *out = extrapolate(r, e < max_extrapolate_s ? e : max_extrapolate_s);
        return true;
    }
    if (rt <= r->s[0].t) {
        *out = r->s[0].q;
        return true;
    }
    uint32_t i = r->n - 1; /* find s[i-1].t <= rt < s[i].t */
    while (r->s[i - 1].t > rt)
        i--;
    const struct interp_sample *a = &r->s[i - 1], *b = &r->s[i];
    if (rt == a->t)
        *out = a->q;
    else
        *out = quat_slerp(a->q, b->q, (rt - a->t) / (b->t - a->t));
    return true;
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
