/* tests/unit/daemon/test_delay.c: interp's render clock and adaptive delay (daemon/delay.h), with
 * time passed in: the estimator's interval and spread on clean, jittery, reordered and paused
 * inputs; the clock's approach (the 5% bound, the 0.5 s tail, independent of how often it is
 * advanced); and a step change in jitter followed within the documented time without a jump. */
#include "testutil.h"

#include "../quat_testutil.h" /* assert_near */

#include "delay.h"

#define TICK (1.0 / 60)

/* A sender of `hz` samples a second from t0 for `seconds`, each sample time jittered by up to
 * +-jitter and arriving up to `late` after it (uniform, seeded); fed to k in arrival order
 * (samples that overtake others arrive first, as on a network). Returns the time of the last
 * arrival. */
static double feed(struct delay_clock *k, struct rng *r, double t0, double seconds, double hz,
                   double jitter, double late)
{
    enum { MAX = 4096 };
    static double t[MAX], a[MAX];
    int n = 0;
    for (; n < MAX && n < seconds * hz; n++) {
        t[n] = t0 + n / hz + jitter * (2 * rng_unit(r) - 1);
        a[n] = t[n] + late * rng_unit(r);
    }
    for (int i = 1; i < n; i++) { /* insertion sort by arrival: n is small */
        double ti = t[i], ai = a[i];
        int j = i;
        for (; j > 0 && a[j - 1] > ai; j--) {
            t[j] = t[j - 1];
            a[j] = a[j - 1];
        }
        t[j] = ti;
        a[j] = ai;
    }
    for (int i = 0; i < n; i++)
        delay_observe(k, t[i], a[i]);
    return n ? a[n - 1] : t0;
}

static void the_defaults_are_those_documented(void **state)
{
    (void)state;
    struct delay_params p;
    delay_params_default(&p);
    assert_true(p.k == 1 && p.c == 1 && p.margin_s == 0.002);
    assert_true(p.min_s == 0.005 && p.max_s == 0.5);
}

static void a_clean_sender_gives_its_interval_and_no_spread(void **state)
{
    (void)state;
    struct delay_clock k;
    struct delay_params p;
    struct rng r = {1};
    delay_params_default(&p);
    delay_start(&k, 0.1, 0);
    assert_true(isnan(delay_goal(&k, &p)) && isnan(delay_interval(&k)) && isnan(delay_spread(&k)));
    delay_observe(&k, 0.0, 0.0);
    assert_true(isnan(delay_goal(&k, &p))); /* one sample: no interval yet */
    feed(&k, &r, 1 / 30.0, 10, 30, 0, 0);
    assert_near(delay_interval(&k), 1 / 30.0, 1e-12);
    assert_near(delay_spread(&k), 0, 1e-12);
    assert_near(delay_goal(&k, &p), 1 / 30.0 + 0.002, 1e-12);
    p.k = 2;
    p.margin_s = 0;
    assert_near(delay_goal(&k, &p), 2 / 30.0, 1e-12);
    p.max_s = 0.05;
    assert_true(delay_goal(&k, &p) == 0.05); /* the ceiling */
    p.k = 0;
    assert_true(delay_goal(&k, &p) == p.min_s); /* the floor */
}

/* Lateness uniform in 0..20 ms: W -> 10 ms and V -> 5 ms, so the spread is about 20 ms. */
static void network_lateness_is_the_spread(void **state)
{
    (void)state;
    struct delay_clock k;
    struct rng r = {18};
    delay_start(&k, 0.1, 0);
    feed(&k, &r, 0, 30, 30, 0, 0.020);
    assert_near(delay_interval(&k), 1 / 30.0, 1e-3);
    assert_near(delay_spread(&k), 0.020, 0.006);
}

/* The input: 30 Hz +- 8 ms, 0..20 ms late. The goal must cover the longest wait seen (a
 * long interval and a late sample together: no still frames) and stay under 75 ms. */
static void the_goal_covers_a_jittery_sender(void **state)
{
    (void)state;
    struct delay_clock k;
    struct delay_params p;
    struct rng r = {30};
    delay_params_default(&p);
    delay_start(&k, 0.1, 0);
    feed(&k, &r, 0, 30, 30, 0.008, 0.020);
    double g = delay_goal(&k, &p);
    assert_true(g > 0.050 && g < 0.075);
}

/* Reordered samples (not newer than the newest), a repeat and garbage do not move the estimate; a
 * pause over DELAY_GAP_MAX_S is not an interval. */
static void only_the_newest_samples_count(void **state)
{
    (void)state;
    struct delay_clock k;
    delay_start(&k, 0.1, 0);
    for (int i = 0; i < 50; i++)
        delay_observe(&k, i * 0.01, i * 0.01);
    double interval = delay_interval(&k), spread = delay_spread(&k);
    delay_observe(&k, 0.2, 0.6);      /* older than the newest: reordered */
    delay_observe(&k, 0.49, 0.7);     /* a repeat of the newest */
    delay_observe(&k, NAN, 0.7);      /* garbage */
    delay_observe(&k, INFINITY, 0.7); /* garbage */
    delay_observe(&k, 0.5, NAN);      /* garbage */
    assert_true(delay_interval(&k) == interval && delay_spread(&k) == spread);
    delay_observe(&k, 5.0, 5.0); /* after a pause of 4.5 s */
    assert_true(delay_interval(&k) == interval && delay_spread(&k) == spread);
    delay_observe(&k, 5.01, 5.01); /* and on from there */
    assert_near(delay_interval(&k), 0.01, 1e-12);
}

/* From 100 ms toward 20 ms: 5% of elapsed time down to the knee (25 ms off), then the 0.5 s
 * exponential; 1 ms off after (80 - 25) / 50 + 0.5 ln 25 = 2.71 s. */
static void the_clock_moves_at_most_five_percent(void **state)
{
    (void)state;
    struct delay_clock k;
    delay_start(&k, 0.100, 10.0);
    assert_true(delay_advance(&k, 0.020, 10.5) == 0.100 - 0.025);
    assert_near(delay_current(&k), 0.075, 1e-15);
    double t = 10.5, d = 0.075;
    while (t < 14.0) {
        t += TICK;
        double next = delay_advance(&k, 0.020, t);
        assert_true(next <= d && d - next <= DELAY_RATE_MAX * TICK + 1e-15);
        d = next;
        if (t < 10.0 + 1.1 + 0.5 * log(25.0) - 0.05)
            assert_true(d - 0.020 > 0.001);
    }
    assert_near(d, 0.020, 1e-4);
    /* up, the same way */
    delay_start(&k, 0.010, 0);
    assert_near(delay_advance(&k, 0.110, 1.0), 0.060, 1e-15);
}

/* The closed form: the same delay at the same time whether advanced at 1000 Hz, at 20 Hz or once;
 * a goal reached is held exactly (a fixed delay costs one comparison a tick). */
static void the_clock_does_not_depend_on_the_tick_rate(void **state)
{
    (void)state;
    struct delay_clock fast, slow, once;
    delay_start(&fast, 0.2, 0);
    delay_start(&slow, 0.2, 0);
    delay_start(&once, 0.2, 0);
    for (int i = 1; i <= 3000; i++)
        delay_advance(&fast, 0.05, i / 1000.0);
    for (int i = 1; i <= 60; i++)
        delay_advance(&slow, 0.05, i / 20.0);
    delay_advance(&once, 0.05, 3.0);
    assert_near(delay_current(&fast), delay_current(&once), 1e-12);
    assert_near(delay_current(&slow), delay_current(&once), 1e-12);
    delay_advance(&once, 0.05, 60.0);
    assert_true(delay_current(&once) == 0.05);
    assert_true(delay_advance(&once, 0.05, 61.0) == 0.05);
    /* a goal not yet known, or time going back, leaves it */
    assert_true(delay_advance(&once, NAN, 62.0) == 0.05);
    assert_true(delay_advance(&once, 0.3, 1.0) == 0.05);
}

/* The jitter steps up from 0..5 ms to 0..40 ms late at 10 s: the goal rises within a second
 * (the estimator's gain of 1/8 at 30 Hz), and the delay follows within the clock's documented time
 * for that change, (change - 25 ms) / 5% + 0.5 ln(25 ms / 1 ms) s, plus that second; all the
 * while the render time now - delay only moves forward, at 0.95 to 1.05 times real time. */
static void a_step_in_jitter_converges_without_a_jump(void **state)
{
    (void)state;
    enum { N = 600 }; /* 20 s at 30 Hz */
    double t[N], a[N];
    struct rng r = {7};
    for (int i = 0; i < N; i++) {
        t[i] = i / 30.0;
        a[i] = t[i] + (t[i] < 10.0 ? 0.005 : 0.040) * rng_unit(&r);
    }
    struct delay_clock k;
    struct delay_params p;
    delay_params_default(&p);
    delay_start(&k, 0.1, 0);
    double rt = -INFINITY, before = 0, after = 0, reached = -1;
    for (int step = 1; step <= 60 * 20; step++) {
        double now = step * TICK;
        for (int i = 0; i < N; i++) { /* what arrived during this tick, in arrival order */
            if (a[i] > now - TICK && a[i] <= now)
                delay_observe(&k, t[i], a[i]);
        }
        double goal = delay_goal(&k, &p), d = delay_advance(&k, goal, now);
        if (rt > -INFINITY) {
            assert_true(now - d - rt >= TICK * (1 - DELAY_RATE_MAX) - 1e-12);
            assert_true(now - d - rt <= TICK * (1 + DELAY_RATE_MAX) + 1e-12);
        }
        rt = now - d;
        if (now < 10.0)
            before = goal;
        else
            after = goal;
        if (now > 10.0 && reached < 0 && fabs(d - goal) < 0.001 && after - before > 0.02)
            reached = now;
    }
    double change = after - before;
    assert_true(change > 0.020); /* the jitter was seen */
    double bound = fmax(change - 0.025, 0) / DELAY_RATE_MAX + 0.5 * log(25.0) + 1.0;
    assert_true(reached > 10.0 && reached - 10.0 <= bound);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_defaults_are_those_documented),
        cmocka_unit_test(a_clean_sender_gives_its_interval_and_no_spread),
        cmocka_unit_test(network_lateness_is_the_spread),
        cmocka_unit_test(the_goal_covers_a_jittery_sender),
        cmocka_unit_test(only_the_newest_samples_count),
        cmocka_unit_test(the_clock_moves_at_most_five_percent),
        cmocka_unit_test(the_clock_does_not_depend_on_the_tick_rate),
        cmocka_unit_test(a_step_in_jitter_converges_without_a_jump),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
