/* daemon/interp.c: the interp ring (see interp.h for the rules).
 *
 * The ring is a sorted array rather than a circular buffer: with INTERP_CAP samples an insert
 * or an eviction moves at most 7 samples (under 300 bytes), and sampling needs no index
 * arithmetic. Late samples usually belong near the newest end, so searches start there. */
#include "interp.h"

#include <math.h>
#include <string.h>

void interp_reset(struct interp_ring *r)
{
    r->n = 0;
    r->floor = -INFINITY;
}

void interp_restart(struct interp_ring *r, double t, quat q)
{
    interp_reset(r);
    if (interp_add(r, t, q) == INTERP_ADDED)
        r->floor = t;
}

enum interp_add_result interp_add(struct interp_ring *r, double t, quat q)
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
    if (r->n == INTERP_CAP) {
        if (i == 0)
            return INTERP_TOO_OLD;
        /* Drop the oldest: everything before the insert point moves down one. */
        memmove(&r->s[0], &r->s[1], (size_t)(i - 1) * sizeof r->s[0]);
        i--;
    } else {
        memmove(&r->s[i + 1], &r->s[i], (size_t)(r->n - i) * sizeof r->s[0]);
        r->n++;
    }
    r->s[i].t = t;
    r->s[i].q = q;
    return INTERP_ADDED;
}

static bool extrapolates(const struct interp_ring *r, double max_extrapolate_s)
{
    return r->n >= 2 && isfinite(max_extrapolate_s) && max_extrapolate_s > 0;
}

/* The newest sample carried on for e seconds along the world-frame angular velocity of the
 * last two samples (the rotation from the second newest to the newest, over their interval). */
static quat extrapolate(const struct interp_ring *r, double e)
{
    const struct interp_sample *a = &r->s[r->n - 2], *b = &r->s[r->n - 1];
    vec3 rv = quat_to_rotvec(quat_mul(b->q, quat_conj(a->q)));
    vec3 omega = vec3_scale(rv, 1.0 / (b->t - a->t));
    return quat_integrate(b->q, omega, e);
}

bool interp_sample(const struct interp_ring *r, double rt, double max_extrapolate_s, quat *out)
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

bool interp_in_motion(const struct interp_ring *r, double rt, double max_extrapolate_s)
{
    if (r->n < 2)
        return false; /* one sample is shown unchanged at every render time */
    double end = r->s[r->n - 1].t;
    if (extrapolates(r, max_extrapolate_s))
        end += max_extrapolate_s;
    return rt < end;
}

uint32_t interp_count(const struct interp_ring *r)
{
    return r->n;
}

double interp_newest_t(const struct interp_ring *r)
{
    return r->n ? r->s[r->n - 1].t : NAN;
}
