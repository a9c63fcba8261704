/* daemon/delay.h: interp's render clock and its adaptive delay. Owns struct delay_clock (one per
 * interp object, kept with its history) and struct delay_params (--interp-auto-*).
 *
 * An interp object renders at now - d, d its delay. d moves toward a goal, never jumps: at most
 * DELAY_RATE_MAX seconds per second (the object's render time runs between 0.95 and 1.05 times
 * real time, so its motion slows or hastens by at most 5% and never reverses), and within
 * DELAY_RATE_MAX * DELAY_TC_S of the goal exponentially with time constant DELAY_TC_S. A 50 ms
 * change of goal is covered to within 1 ms in 2.1 s (0.5 s at the bound, 1.6 s of the tail). The
 * goal is a fixed delay, or, with auto, what the estimator below asks for.
 *
 * The estimator (auto), fed each sample that is newer than every sample before it:
 *   interval I: the mean time between consecutive newest samples (EWMA, gain 1/16), over gaps of
 *     0 < gap <= DELAY_GAP_MAX_S (a longer one is a pause, not an interval);
 *   wait w = arrival - previous newest time - I: how long past one mean interval after the
 *     previous sample this one came (its sender's jitter plus its network lateness);
 *   spread S = max(W, 0) + 2 V, W and V the mean and mean deviation of w (RFC 6298's estimator,
 *     gains 1/8 and 1/8);
 *   goal = k I + c S + margin, clamped to [min, max].
 * Sample times are the daemon clock: a sender's t mapped (clock.h), so the wait is its network
 * delay beyond the fastest datagram's; or the arrival, without t, so the wait is the jitter of the
 * inter-arrival times. The render time must not pass the newest sample before the next arrives:
 * at most I + w after it. Pure arithmetic: no allocation, no I/O; time is passed in (seconds). */
#ifndef ORIENTD_DELAY_H
#define ORIENTD_DELAY_H

#include <stdbool.h>
#include <stdint.h>

#define DELAY_RATE_MAX  0.05 /* s of delay per s: the render clock at 0.95..1.05 x real time */
#define DELAY_TC_S      0.5  /* s: the time constant of the approach near the goal */
#define DELAY_GAP_MAX_S 1.0  /* s: a longer gap between samples is not an interval */

/* The estimator's weights and bounds; read-only after startup (--interp-auto-k, -c, -margin-ms,
 * -min-ms, -max-ms). */
struct delay_params {
    double k;        /* intervals of delay, default 1 */
    double c;        /* spreads of delay, default 1 */
    double margin_s; /* added, default 0.002 */
    double min_s;    /* floor, default 0.005 */
    double max_s;    /* ceiling, default 0.5 */
};

/* Fills p with the defaults above. */
void delay_params_default(struct delay_params *p);

/* One object's render clock and estimator. Fields are private; read them with the functions. */
struct delay_clock {
    double delay;       /* s: the render time is now - delay */
    double at;          /* daemon clock of the last delay_advance */
    double newest;      /* the newest sample time seen; -inf: none */
    double interval;    /* I; NaN until one interval is measured */
    double wait;        /* W */
    double wait_dev;    /* V */
    uint32_t intervals; /* measured */
};

/* Starts the clock at delay_s (>= 0) at daemon time now, with no estimate. */
void delay_start(struct delay_clock *k, double delay_s, double now);

/* Feeds one sample of time t (daemon clock) that arrived at arrival. A sample not newer than the
 * newest is ignored (reordered: the newest already told its interval), as are non-finite ones. */
void delay_observe(struct delay_clock *k, double t, double arrival);

/* The estimator's goal for p; NaN until an interval is measured. */
double delay_goal(const struct delay_clock *k, const struct delay_params *p);

/* Moves the delay toward goal over the time since the last advance (the exact solution of the
 * rule above, so the result does not depend on how often it is called), and returns it. A goal
 * that is not finite, or a now before the last advance, leaves the delay as it is. */
double delay_advance(struct delay_clock *k, double goal, double now);

/* The delay as of the last advance (s). */
double delay_current(const struct delay_clock *k);

/* The estimator's interval and spread (s); NaN until measured. */
double delay_interval(const struct delay_clock *k);
double delay_spread(const struct delay_clock *k);

#endif /* ORIENTD_DELAY_H */
