/* daemon/delay.c: the render clock and the delay estimator (see delay.h for the rules).
 *
 * The delay follows d' = clamp((goal - d) / DELAY_TC_S, -DELAY_RATE_MAX, DELAY_RATE_MAX). For a
 * goal held constant between calls its solution is a straight line at the bound until the error
 * is DELAY_RATE_MAX * DELAY_TC_S, then an exponential; delay_advance evaluates it in closed form,
 * so a tick rate of 20 Hz or 1000 Hz, or an object stepped only when it moves, reaches the same
 * delay at the same time. */
#include "delay.h"

#include <math.h>

/* The error below which the approach is exponential rather than at the rate bound. */
#define DELAY_KNEE (DELAY_RATE_MAX * DELAY_TC_S)
/* Closer than this (1 ns, far below a tick) the delay is the goal: a fixed goal is reached
 * exactly, and then costs one comparison per tick. */
#define DELAY_SNAP_S 1e-9

void delay_params_default(struct delay_params *p)
{
    p->k = 1.0;
    p->c = 1.0;
    p->margin_s = 0.002;
    p->min_s = 0.005;
    p->max_s = 0.5;
}

void delay_start(struct delay_clock *k, double delay_s, double now)
{
    k->delay = delay_s;
    k->at = now;
    k->newest = -INFINITY;
    k->interval = NAN;
    k->wait = 0;
    k->wait_dev = 0;
    k->intervals = 0;
}

void delay_observe(struct delay_clock *k, double t, double arrival)
{
    if (!isfinite(t) || !isfinite(arrival) || !(t > k->newest))
        return;
    double prev = k->newest, gap = t - prev;
    k->newest = t;
    if (!(gap <= DELAY_GAP_MAX_S)) /* the first sample, or one after a pause */
        return;
    if (k->intervals == 0) {
        k->interval = gap;
        k->wait = arrival - prev - gap;
        k->wait_dev = fabs(k->wait) / 2;
    } else {
        k->interval += (gap - k->interval) / 16;
        double w = arrival - prev - k->interval;
        k->wait_dev += (fabs(w - k->wait) - k->wait_dev) / 8; /* before W moves: RFC 6298 */
        k->wait += (w - k->wait) / 8;
    }
    k->intervals++;
}

double delay_spread(const struct delay_clock *k)
{
    if (k->intervals == 0)
        return NAN;
    return fmax(k->wait, 0) + 2 * k->wait_dev;
}

double delay_interval(const struct delay_clock *k)
{
    return k->intervals ? k->interval : NAN;
}

double delay_goal(const struct delay_clock *k, const struct delay_params *p)
{
    if (k->intervals == 0)
        return NAN;
    double g = p->k * k->interval + p->c * delay_spread(k) + p->margin_s;
    return fmin(fmax(g, p->min_s), p->max_s);
}

double delay_advance(struct delay_clock *k, double goal, double now)
{
    double dt = now - k->at;
    if (!(dt > 0) || !isfinite(goal)) {
        if (dt > 0)
            k->at = now;
        return k->delay;
    }
    k->at = now;
    double err = goal - k->delay, mag = fabs(err), dir = err < 0 ? -1.0 : 1.0;
    if (mag == 0)
        return k->delay;
    if (mag > DELAY_KNEE) { /* at the bound until the knee */
        double to_knee = (mag - DELAY_KNEE) / DELAY_RATE_MAX;
        if (dt <= to_knee) {
            k->delay += dir * DELAY_RATE_MAX * dt;
            return k->delay;
        }
        dt -= to_knee;
        mag = DELAY_KNEE;
    }
    mag *= exp(-dt / DELAY_TC_S);
    k->delay = mag < DELAY_SNAP_S ? goal : goal - dir * mag;
    return k->delay;
}

double delay_current(const struct delay_clock *k)
{
    return k->delay;
}
