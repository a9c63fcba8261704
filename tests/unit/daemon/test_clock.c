/* tests/unit/daemon/test_clock.c: a sender's clock offset (daemon/clock.h): the least-delayed
 * datagram sets it, a mapped time is never after its arrival and a repeated t maps to the same
 * time, old minima are forgotten, and the window refuses times a forger would send while a run
 * of agreeing ones restarts the estimate. */
#include "testutil.h"

#include "clock.h"

static void without_a_clock_estimate_the_arrival_time_is_used(void **state)
{
    (void)state;
    struct clock_offset clk, *s = &clk;
    clock_init(s);
    assert_true(clock_map(s, 123.0, 50.0) == 50.0);
    clock_observe(s, NAN, 50.0); /* ignored */
    clock_observe(s, 1.0, INFINITY);
    assert_true(clock_map(s, 123.0, 50.0) == 50.0);
    clock_observe(s, 10.0, 50.0);
    assert_true(clock_map(s, NAN, 50.0) == 50.0);
}

/* arrival - t rounds, so t + (arrival - t) can land one ulp after arrival; the mapping must still
 * give a repeated sender time the same daemon time, or interp's duplicate check misses it. */
static void a_repeated_sender_time_maps_to_the_same_daemon_time(void **state)
{
    (void)state;
    struct rng r = {20261214};
    int found = 0;
    for (int k = 0; k < 400000 && found < 100; k++) {
        /* a sender clock far from the daemon's: near clocks subtract exactly (Sterbenz) */
        double arrival = 1000.0 + 1e3 * rng_unit(&r);
        double t = 1e6 * rng_unit(&r);
        if (t + (arrival - t) <= arrival) {
            continue; /* only the pairs that round upwards are of interest */
        }
        found++;
        struct clock_offset clk, *s = &clk;
        clock_init(s);
        clock_observe(s, t, arrival);
        double first = clock_map(s, t, arrival);
        clock_observe(s, t, arrival + 0.01);
        double again = clock_map(s, t, arrival + 0.01);
        assert_true(first <= arrival);
        assert_true(first == again);
    }
    assert_true(found == 100);
}

static void the_least_delayed_datagram_sets_the_offset(void **state)
{
    (void)state;
    struct clock_offset clk, *s = &clk;
    clock_init(s);
    /* Sender clock = daemon clock - 1000; network delay 5, 2, 9 ms. */
    clock_observe(s, 0.000, 1000.005);
    clock_observe(s, 0.100, 1000.102);
    clock_observe(s, 0.200, 1000.209);
    assert_true(fabs(clock_map(s, 0.200, 1000.209) - 1000.202) < 1e-9);
    /* A sample is never placed after its arrival. */
    assert_true(clock_map(s, 0.5, 1000.3) <= 1000.3);
}

static void the_offset_window_forgets_old_minima(void **state)
{
    (void)state;
    struct clock_offset clk, *s = &clk;
    clock_init(s);
    clock_observe(s, 0.0, 100.0); /* offset 100 at second 100 */
    /* The sender's clock jumps back by 50 s: offset 150 from now on. */
    for (int i = 1; i <= 10; i++) {
        double arrival = 100.0 + i;
        clock_observe(s, arrival - 150.0, arrival);
        double mapped = clock_map(s, arrival - 150.0, arrival);
        if (i < CLOCK_SLOTS)
            assert_true(fabs(mapped - (arrival - 50.0)) < 1e-9); /* old minimum still held */
        else
            assert_true(fabs(mapped - arrival) < 1e-9); /* forgotten: the new offset rules */
    }
}

/* A t that claims its datagram beat the fastest one by more than CLOCK_AHEAD_S is not
 * learnt from: one forged datagram cannot move the offset. */
static void a_time_far_ahead_of_the_clock_is_refused(void **state)
{
    (void)state;
    struct clock_offset clk, *s = &clk;
    clock_init(s);
    assert_true(clock_observe(s, 0.0, 100.0)); /* offset 100 */
    assert_false(clock_observe(s, 1e300, 100.1));
    assert_false(clock_observe(s, 0.2, 100.1));                    /* 0.1 s ahead */
    assert_true(clock_observe(s, 0.1 + CLOCK_AHEAD_S / 2, 100.1)); /* drift */
    assert_true(fabs(clock_map(s, 0.5, 100.6) - (100.5 - CLOCK_AHEAD_S / 2)) <
                1e-9);                          /* the new, smaller offset: 99.975 */
    assert_true(clock_observe(s, 0.3, 100.4));  /* 0.15 s late: a slow datagram, fine */
    assert_false(clock_observe(s, 0.3, 102.0)); /* 1.65 s late: a clock that went back? */
}

/* A forged first datagram (or a clock that jumped) is outvoted: CLOCK_RESYNC refused
 * times that agree restart the estimate. */
static void refused_times_that_agree_restart_the_clock(void **state)
{
    (void)state;
    struct clock_offset clk, *s = &clk;
    clock_init(s);
    assert_true(clock_observe(s, 1e12, 100.0)); /* the forgery came first */
    for (int i = 1; i < CLOCK_RESYNC; i++)
        assert_false(clock_observe(s, 0.01 * i, 100.0 + 0.01 * i + 0.002 * (i % 2)));
    assert_true(clock_observe(s, 0.04, 100.04)); /* the fourth that agrees */
    assert_true(fabs(clock_map(s, 0.05, 100.05) - 100.05) < 1e-9);
    /* Refused times that do not agree with each other restart nothing. */
    assert_false(clock_observe(s, 10.0, 100.06));
    assert_false(clock_observe(s, 20.0, 100.07));
    assert_false(clock_observe(s, 30.0, 100.08));
    assert_false(clock_observe(s, 40.0, 100.09));
    assert_true(fabs(clock_map(s, 0.1, 100.1) - 100.1) < 1e-9);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(without_a_clock_estimate_the_arrival_time_is_used),
        cmocka_unit_test(a_repeated_sender_time_maps_to_the_same_daemon_time),
        cmocka_unit_test(the_least_delayed_datagram_sets_the_offset),
        cmocka_unit_test(the_offset_window_forgets_old_minima),
        cmocka_unit_test(a_time_far_ahead_of_the_clock_is_refused),
        cmocka_unit_test(refused_times_that_agree_restart_the_clock),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
