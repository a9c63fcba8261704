/* daemon/tick.h: the fixed-rate tick and the broadcast of state frames. Owns the tick schedule
 * (absolute deadlines on uv_hrtime's clock, a timerfd, overruns), the per-tick work (smoothing of
 * moving objects, TTL expiry, subscription expiry) and the encoding and fan-out of one frame per
 * subscriber group.
 *
 * Each tick advances moving objects by the real elapsed time. A tick that starts more than half
 * a period late, or runs longer than a period, counts as an overrun; the schedule then restarts
 * from that tick's start (never a burst of catch-up ticks). A group frames every `every` ticks:
 * full on its first frame and every --keyframe-ms; otherwise a delta of the objects whose shown
 * orientation changed since its previous frame (the store's CHANGED list) and the names removed
 * since then. The frame is encoded once into the server's arena and sent to every member with
 * sendmmsg, never blocking; a member that joined since the previous frame gets a full frame of its
 * own instead of that delta (one more encoding, once per join). */
#ifndef ORIENTD_TICK_H
#define ORIENTD_TICK_H

struct server;

/* Starts the tick timer; the first tick is one period from now. 0 or a negative libuv error. */
int tick_start(struct server *s);

/* Runs one tick now (the timer's callback calls it; tests of the server may too). */
void tick_run(struct server *s);

#endif /* ORIENTD_TICK_H */
