/* daemon/clock.c: a sender's clock offset, its window and its resync (see clock.h). */
#include "clock.h"

#include <math.h>

void clock_init(struct clock_offset *c)
{
    for (int i = 0; i < CLOCK_SLOTS; i++) {
        c->sec[i] = INT64_MIN;
        c->min[i] = INFINITY;
    }
    c->jump_offset = 0;
    c->jump_run = 0;
}

/* The one-second slot of daemon time `arrival`; false if it is beyond int64 seconds. */
static bool second_of(double arrival, int64_t *sec)
{
    double f = floor(arrival);
    if (!(f > -9.0e18 && f < 9.0e18))
        return false;
    *sec = (int64_t)f;
    return true;
}

static int slot_of(int64_t sec)
{
    return (int)(((sec % CLOCK_SLOTS) + CLOCK_SLOTS) % CLOCK_SLOTS);
}

/* The smallest arrival - t held for the seconds up to sec (INFINITY when there is none). */
static double window_min(const struct clock_offset *c, int64_t sec)
{
    double best = INFINITY;
    for (int i = 0; i < CLOCK_SLOTS; i++) {
        int64_t s = c->sec[i];
        if (s != INT64_MIN && s <= sec && s > sec - CLOCK_SLOTS && c->min[i] < best)
            best = c->min[i];
    }
    return best;
}

/* Whether d = arrival - t fits the estimate best; a run of CLOCK_RESYNC that do not but
 * agree with each other forgets the estimate (the sender's clock jumped) and fits. */
static bool fits(struct clock_offset *c, double d, double best)
{
    if (best == INFINITY || (d >= best - CLOCK_AHEAD_S && d <= best + CLOCK_BEHIND_S)) {
        c->jump_run = 0;
        return true;
    }
    if (c->jump_run > 0 && fabs(d - c->jump_offset) <= CLOCK_BEHIND_S) {
        c->jump_run++;
        c->jump_offset = fmin(c->jump_offset, d);
    } else {
        c->jump_run = 1;
        c->jump_offset = d;
    }
    if (c->jump_run < CLOCK_RESYNC)
        return false;
    for (int i = 0; i < CLOCK_SLOTS; i++) {
        c->sec[i] = INT64_MIN;
        c->min[i] = INFINITY;
    }
    c->jump_run = 0;
    return true;
}

bool clock_observe(struct clock_offset *c, double sender_t, double arrival)
{
    int64_t sec;
    double d = arrival - sender_t;

    if (!isfinite(d) || !second_of(arrival, &sec))
        return false;
    if (!fits(c, d, window_min(c, sec)))
        return false;
    /* arrival - t rounds, and t + d may land an ulp after arrival. Lowering d until it does not
     * (by the excess, or by one ulp of d where that is bigger; twice at most in practice) keeps
     * t + d <= arrival exactly; rounding is monotonic, so every later t mapped with this offset
     * lands at or before its arrival too, without the clamp in clock_map, and a
     * repeated t keeps mapping to the same time. */
    for (int k = 0; k < 4 && sender_t + d > arrival; k++)
        d = fmin(nextafter(d, -INFINITY), d - ((sender_t + d) - arrival));
    int i = slot_of(sec);
    if (c->sec[i] != sec) { /* a slot left over from an older second starts afresh */
        c->sec[i] = sec;
        c->min[i] = d;
    } else if (d < c->min[i]) {
        c->min[i] = d;
    }
    return true;
}

double clock_map(const struct clock_offset *c, double sender_t, double arrival)
{
    int64_t sec;

    if (!isfinite(sender_t) || !second_of(arrival, &sec))
        return arrival;
    double best = window_min(c, sec);
    if (best == INFINITY)
        return arrival;
    double mapped = sender_t + best;
    return mapped < arrival ? mapped : arrival;
}
