/* bench/bench_clock.h: the one clock of the bench tools, header-only: CLOCK_MONOTONIC in
 * nanoseconds, which every figure of bench/ is timed with. */
#ifndef ORIENT_BENCH_CLOCK_H
#define ORIENT_BENCH_CLOCK_H

#include <stdint.h>
#include <time.h>

static inline uint64_t bench_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

#endif /* ORIENT_BENCH_CLOCK_H */
