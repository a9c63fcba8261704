/* daemon/clock.h: a sender's clock, as the daemon sees it: the offset that maps the sender time
 * `t` of its updates onto the daemon clock, so that interp interpolates on when a sample was
 * taken rather than when it arrived. Owns struct clock_offset, one per source address (source.h)
 * and one per authenticated key (auth.h), so that datagrams forged with an address cannot move
 * an authenticated sender's clock.
 *
 * The offset is the smallest arrival - t seen over the last CLOCK_SLOTS seconds (per-second
 * minima in a ring of slots): the least-delayed datagram shows it best, so network jitter does
 * not shake the mapping, and a sender's clock that jumps back is followed within CLOCK_SLOTS
 * seconds. A mapped time is never after its arrival (a sample cannot come from the future).
 *
 * The window: once there is an offset, a t that claims its datagram arrived more than
 * CLOCK_AHEAD_S faster than the fastest so far (no honest datagram beats the fastest by more
 * than clock drift), or CLOCK_BEHIND_S slower (a clock that went back, or a datagram that waited
 * over a second), is refused: not learnt from, though it still maps (clamped to its arrival).
 * CLOCK_RESYNC refused times in a row that agree with each other within CLOCK_BEHIND_S are the
 * sender's new clock: the estimate restarts from them. So one forged t moves a sender's offset
 * by at most 50 ms, for at most CLOCK_SLOTS seconds.
 *
 * Time is the daemon clock in seconds, passed in. No allocation, no I/O. */
#ifndef ORIENTD_CLOCK_H
#define ORIENTD_CLOCK_H

#include <stdbool.h>
#include <stdint.h>

#define CLOCK_SLOTS    4
#define CLOCK_AHEAD_S  0.05
#define CLOCK_BEHIND_S 1.0
#define CLOCK_RESYNC   4

struct clock_offset {
    double min[CLOCK_SLOTS];  /* min of arrival - t per second slot */
    int64_t sec[CLOCK_SLOTS]; /* which second each slot holds; INT64_MIN empty */
    double jump_offset;       /* the smallest arrival - t of a run of refused times */
    uint32_t jump_run;        /* refused times in a row that agree with each other */
};

/* No estimate yet: every t maps to its arrival until one is observed. */
void clock_init(struct clock_offset *c);

/* Records one datagram carrying sender time sender_t that arrived at daemon time arrival, unless
 * the window above refuses it (a run of CLOCK_RESYNC that agree restarts the estimate from the
 * last of them). True if it was recorded; false if refused, and for non-finite values (ignored). */
bool clock_observe(struct clock_offset *c, double sender_t, double arrival);

/* sender_t on the daemon clock: sender_t + the offset estimate for arrival, and never after
 * arrival. Without an estimate in the window, or for non-finite sender_t, returns arrival. Call
 * clock_observe first. */
double clock_map(const struct clock_offset *c, double sender_t, double arrival);

#endif /* ORIENTD_CLOCK_H */
