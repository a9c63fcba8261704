/* tests/unit/daemon/test_interp.c: the interp history (daemon/interp.h): ordering, duplicates, a
 * full window, sampling between, on, before and past the samples, and the extrapolation cap. */
#include "testutil.h"

#include "interp.h"

/* Orientation-only samples: the position stays at the origin (positions have tests of their own).
 */
static const vec3 ORIGIN = {0, 0, 0};

static void fill(struct interp_history *r, const double *t, int n)
{
    interp_reset(r);
    for (int i = 0; i < n; i++)
        assert_int_equal(interp_add(r, t[i], quat_z(t[i]), ORIGIN), INTERP_ADDED);
}

static void assert_sorted(const struct interp_history *r)
{
    for (uint32_t i = 1; i < r->n; i++)
        assert_true(r->s[i - 1].t < r->s[i].t);
}

static void an_empty_ring_gives_nothing(void **state)
{
    (void)state;
    struct interp_history r;
    quat q = {2, 2, 2, 2};
    interp_reset(&r);
    assert_int_equal(interp_count(&r), 0);
    assert_false(interp_sample(&r, 1.0, 0, &q, NULL));
    assert_true(q.w == 2); /* untouched */
    assert_false(interp_in_motion(&r, 1.0, 1.0));
    assert_true(isnan(interp_newest_t(&r)));
}

static void samples_in_order_are_kept_in_order(void **state)
{
    (void)state;
    struct interp_history r;
    const double t[] = {1, 2, 3};
    fill(&r, t, 3);
    assert_int_equal(interp_count(&r), 3);
    assert_sorted(&r);
    assert_true(interp_newest_t(&r) == 3);
}

static void a_late_sample_is_inserted_where_it_belongs(void **state)
{
    (void)state;
    struct interp_history r;
    const double t[] = {1, 3, 4};
    fill(&r, t, 3);
    assert_int_equal(interp_add(&r, 2, quat_z(2), ORIGIN), INTERP_ADDED);
    assert_int_equal(interp_add(&r, 0.5, quat_z(0.5), ORIGIN), INTERP_ADDED);
    assert_int_equal(interp_count(&r), 5);
    assert_sorted(&r);
    assert_true(r.s[0].t == 0.5 && r.s[2].t == 2);
    assert_rot_near(r.s[2].q, quat_z(2), 1e-15); /* the sample travels with its time */
}

static void a_sample_at_a_time_already_held_is_dropped(void **state)
{
    (void)state;
    struct interp_history r;
    const double t[] = {1, 2, 3};
    fill(&r, t, 3);
    assert_int_equal(interp_add(&r, 2, quat_z(-1), ORIGIN), INTERP_DUPLICATE);
    assert_int_equal(interp_add(&r, 3, quat_z(-1), ORIGIN), INTERP_DUPLICATE);
    assert_int_equal(interp_add(&r, 1, quat_z(-1), ORIGIN), INTERP_DUPLICATE);
    assert_int_equal(interp_count(&r), 3);
    assert_rot_near(r.s[1].q, quat_z(2), 1e-15); /* the first one stays */
}

static void a_full_ring_gives_up_its_oldest_sample(void **state)
{
    (void)state;
    struct interp_history r;
    interp_reset(&r);
    for (int i = 0; i < INTERP_CAP + 3; i++)
        assert_int_equal(interp_add(&r, i, quat_z(i), ORIGIN), INTERP_ADDED);
    assert_int_equal(interp_count(&r), INTERP_CAP);
    assert_true(r.s[0].t == 3);
    assert_true(interp_newest_t(&r) == INTERP_CAP + 2);
    assert_sorted(&r);
}

static void a_full_ring_drops_a_sample_older_than_all_it_holds(void **state)
{
    (void)state;
    struct interp_history r;
    interp_reset(&r);
    for (int i = 0; i < INTERP_CAP; i++)
        interp_add(&r, 10 + i, quat_z(i), ORIGIN);
    assert_int_equal(interp_add(&r, 9.5, quat_identity(), ORIGIN), INTERP_TOO_OLD);
    assert_int_equal(interp_count(&r), INTERP_CAP);
    assert_true(r.s[0].t == 10);
}

static void a_full_ring_takes_a_late_sample_inside_its_window(void **state)
{
    (void)state;
    struct interp_history r;
    interp_reset(&r);
    for (int i = 0; i < INTERP_CAP; i++)
        interp_add(&r, 10 + i, quat_z(i), ORIGIN);
    assert_int_equal(interp_add(&r, 12.5, quat_identity(), ORIGIN), INTERP_ADDED);
    assert_int_equal(interp_count(&r), INTERP_CAP);
    assert_true(r.s[0].t == 11); /* the oldest gave way */
    assert_true(r.s[2].t == 12.5);
    assert_sorted(&r);
}

static void a_full_ring_keeps_its_oldest_sample_while_the_render_time_needs_it(void **state)
{
    (void)state;
    struct interp_history r;
    interp_reset(&r);
    const double t[INTERP_CAP] = {0, 0.001, 0.002, 0.010, 0.011, 0.020, 0.030, 0.040};
    for (int i = 0; i < INTERP_CAP; i++)
        interp_add_rendering(&r, t[i], quat_z(t[i]), ORIGIN, -1.0);
    assert_int_equal(interp_add_rendering(&r, 0.050, quat_z(0.05), ORIGIN, -1.0), INTERP_ADDED);
    assert_int_equal(interp_count(&r), INTERP_CAP);
    assert_true(r.s[0].t == 0);     /* still brackets the render time */
    assert_true(r.s[1].t == 0.002); /* 0.001 sat in the closest pair: it went */
    assert_true(interp_newest_t(&r) == 0.050);
    assert_sorted(&r);
    /* Once the render time passes the second sample, the oldest gives way instead. */
    assert_int_equal(interp_add_rendering(&r, 0.060, quat_z(0.06), ORIGIN, 0.005), INTERP_ADDED);
    assert_true(r.s[0].t == 0.002);
    assert_true(r.s[1].t == 0.010);
}

static void a_fast_sender_is_thinned_so_the_ring_still_spans_the_delay(void **state)
{
    (void)state;
    struct interp_history r;
    const double delay = 0.1;
    interp_reset(&r);
    for (int i = 0; i < 3000; i++) { /* 1 kHz for 3 s */
        double t = i * 0.001, rt = t - delay;
        assert_int_equal(interp_add_rendering(&r, t, quat_z(t), ORIGIN, rt), INTERP_ADDED);
        assert_sorted(&r);
        if (t < delay + 0.01)
            continue;
        assert_true(r.s[0].t <= rt); /* the render time is bracketed ... */
        assert_true(interp_newest_t(&r) == t);
        for (uint32_t k = 1; k < r.n; k++)
            assert_true(r.s[k].t - r.s[k - 1].t < 0.05); /* ... and the gaps stay small */
        quat q;
        assert_true(interp_sample(&r, rt, 0, &q, NULL));
        assert_rot_near(q, quat_z(rt), 1e-12); /* coaxial constant speed: slerp is exact */
    }
}

static void a_non_finite_time_is_refused(void **state)
{
    (void)state;
    struct interp_history r;
    interp_reset(&r);
    assert_int_equal(interp_add(&r, NAN, quat_identity(), ORIGIN), INTERP_BAD);
    assert_int_equal(interp_add(&r, INFINITY, quat_identity(), ORIGIN), INTERP_BAD);
    assert_int_equal(interp_add(&r, -INFINITY, quat_identity(), ORIGIN), INTERP_BAD);
    assert_int_equal(interp_count(&r), 0);
}

static void a_restart_keeps_one_sample_and_drops_older_ones_from_then_on(void **state)
{
    (void)state;
    struct interp_history r;
    const double t[] = {1, 2, 3};
    fill(&r, t, 3);
    interp_restart(&r, 5, quat_z(5), ORIGIN);
    assert_int_equal(interp_count(&r), 1);
    assert_true(interp_newest_t(&r) == 5);
    assert_int_equal(interp_add(&r, 4.9, quat_z(4.9), ORIGIN), INTERP_TOO_OLD); /* from before it */
    assert_int_equal(interp_add(&r, 5, quat_z(0), ORIGIN), INTERP_DUPLICATE);
    assert_int_equal(interp_add(&r, 5.1, quat_z(5.1), ORIGIN), INTERP_ADDED);
    assert_int_equal(interp_count(&r), 2);
    interp_reset(&r); /* a reset clears the floor */
    assert_int_equal(interp_add(&r, 1, quat_z(1), ORIGIN), INTERP_ADDED);
}

static void a_restart_at_a_non_finite_time_leaves_an_empty_ring_without_floor(void **state)
{
    (void)state;
    struct interp_history r;
    const double t[] = {1, 2};
    fill(&r, t, 2);
    interp_restart(&r, NAN, quat_identity(), ORIGIN);
    assert_int_equal(interp_count(&r), 0);
    assert_int_equal(interp_add(&r, -100, quat_identity(), ORIGIN), INTERP_ADDED);
}

static void before_the_oldest_sample_the_oldest_is_shown(void **state)
{
    (void)state;
    struct interp_history r;
    const double t[] = {1, 2};
    quat q;
    fill(&r, t, 2);
    assert_true(interp_sample(&r, -100, 0, &q, NULL));
    assert_true(same_components(q, r.s[0].q));
    assert_true(interp_sample(&r, 1, 0, &q, NULL));
    assert_true(same_components(q, r.s[0].q));
}

static void exactly_on_a_sample_that_sample_is_shown(void **state)
{
    (void)state;
    struct interp_history r;
    const double t[] = {1, 2, 3};
    quat q;
    fill(&r, t, 3);
    for (int i = 0; i < 3; i++) {
        assert_true(interp_sample(&r, t[i], 0, &q, NULL));
        assert_true(same_components(q, r.s[i].q));
    }
}

static void between_two_samples_the_bracketing_pair_is_slerped(void **state)
{
    (void)state;
    struct interp_history r;
    struct rng g = {0x1e7};
    quat q, a = rng_quat(&g), b = rng_quat(&g), c = rng_quat(&g);
    interp_reset(&r);
    interp_add(&r, 1.0, a, ORIGIN);
    interp_add(&r, 2.0, b, ORIGIN);
    interp_add(&r, 4.0, c, ORIGIN);
    assert_true(interp_sample(&r, 1.25, 0, &q, NULL));
    assert_rot_near(q, quat_slerp(a, b, 0.25), 1e-12);
    assert_true(interp_sample(&r, 3.0, 0, &q, NULL));
    assert_rot_near(q, quat_slerp(b, c, 0.5), 1e-12);
    /* Constant angular speed between samples. */
    assert_true(interp_sample(&r, 2.5, 0, &q, NULL));
    assert_true(fabs(quat_angle(b, q) - 0.25 * quat_angle(b, c)) < 1e-12);
}

static void interpolation_takes_the_shorter_arc(void **state)
{
    (void)state;
    struct interp_history r;
    quat q, a = quat_z(0.1), b = quat_neg(quat_z(0.3)); /* b stored in the other hemisphere */
    interp_reset(&r);
    interp_add(&r, 0, a, ORIGIN);
    interp_add(&r, 1, b, ORIGIN);
    assert_true(interp_sample(&r, 0.5, 0, &q, NULL));
    assert_rot_near(q, quat_z(0.2), 1e-12);
}

static void past_the_newest_sample_it_holds_without_extrapolation(void **state)
{
    (void)state;
    struct interp_history r;
    const double t[] = {1, 2};
    quat q;
    fill(&r, t, 2);
    assert_true(interp_sample(&r, 50, 0, &q, NULL));
    assert_true(same_components(q, r.s[1].q));
    assert_true(interp_sample(&r, 50, -1, &q, NULL)); /* negative cap: off */
    assert_true(same_components(q, r.s[1].q));
    assert_true(interp_sample(&r, 50, NAN, &q, NULL));
    assert_true(same_components(q, r.s[1].q));
    assert_true(interp_sample(&r, NAN, 0, &q, NULL)); /* garbage render time: hold */
    assert_true(same_components(q, r.s[1].q));
}

static void extrapolation_follows_the_last_angular_velocity(void **state)
{
    (void)state;
    struct interp_history r;
    quat q;
    /* A spin about z at 0.5 rad/s, then about x from t = 2 on: only the last pair counts. */
    interp_reset(&r);
    interp_add(&r, 0.0, quat_identity(), ORIGIN);
    interp_add(&r, 1.0, quat_z(0.5), ORIGIN);
    interp_add(&r, 2.0, quat_mul(quat_from_axis_angle((vec3){1, 0, 0}, 0.2), quat_z(0.5)), ORIGIN);
    assert_true(interp_sample(&r, 2.5, 1.0, &q, NULL));
    quat want = quat_mul(quat_from_axis_angle((vec3){1, 0, 0}, 0.3), quat_z(0.5));
    assert_rot_near(q, want, 1e-12);
}

static void extrapolation_stops_at_its_cap(void **state)
{
    (void)state;
    struct interp_history r;
    quat q;
    interp_reset(&r);
    interp_add(&r, 0.0, quat_identity(), ORIGIN);
    interp_add(&r, 1.0, quat_z(0.5), ORIGIN);
    assert_true(interp_sample(&r, 1.2, 0.25, &q, NULL));
    assert_rot_near(q, quat_z(0.6), 1e-12);
    assert_true(interp_sample(&r, 1.25, 0.25, &q, NULL));
    assert_rot_near(q, quat_z(0.625), 1e-12);
    assert_true(interp_sample(&r, 100.0, 0.25, &q, NULL)); /* far past: held at the cap */
    assert_rot_near(q, quat_z(0.625), 1e-12);
}

static void one_sample_is_held_even_with_extrapolation(void **state)
{
    (void)state;
    struct interp_history r;
    quat q;
    interp_reset(&r);
    interp_add(&r, 1.0, quat_z(1), ORIGIN);
    assert_true(interp_sample(&r, 5, 10, &q, NULL));
    assert_rot_near(q, quat_z(1), 0);
    assert_false(interp_in_motion(&r, 0, 10));
}

static void it_is_in_motion_until_the_render_time_passes_the_end(void **state)
{
    (void)state;
    struct interp_history r;
    const double t[] = {1, 2};
    fill(&r, t, 2);
    assert_true(interp_in_motion(&r, 0, 0)); /* before the oldest: it will move */
    assert_true(interp_in_motion(&r, 1.5, 0));
    assert_false(interp_in_motion(&r, 2, 0));
    assert_true(interp_in_motion(&r, 2, 0.5)); /* extrapolating */
    assert_true(interp_in_motion(&r, 2.49, 0.5));
    assert_false(interp_in_motion(&r, 2.5, 0.5));
    assert_false(interp_in_motion(&r, NAN, 0.5));
}

/* Whatever order samples arrive in, the history holds the newest INTERP_CAP of them, sorted. */
static void random_arrival_orders_give_the_same_ring(void **state)
{
    (void)state;
    struct rng g = {0xa11};
    for (int round = 0; round < 500; round++) {
        double t[INTERP_CAP];
        struct interp_history r;
        interp_reset(&r);
        for (int i = 0; i < INTERP_CAP; i++)
            t[i] = i * 0.01 + round;
        for (int i = INTERP_CAP - 1; i > 0; i--) { /* Fisher-Yates shuffle */
            uint32_t j = rng_below(&g, (uint32_t)i + 1);
            double tmp = t[i];
            t[i] = t[j];
            t[j] = tmp;
        }
        for (int i = 0; i < INTERP_CAP; i++)
            assert_int_equal(interp_add(&r, t[i], quat_z(t[i]), ORIGIN), INTERP_ADDED);
        assert_int_equal(interp_count(&r), INTERP_CAP);
        for (int i = 0; i < INTERP_CAP; i++) {
            assert_true(r.s[i].t == i * 0.01 + round);
            assert_rot_near(r.s[i].q, quat_z(r.s[i].t), 1e-15);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(an_empty_ring_gives_nothing),
        cmocka_unit_test(samples_in_order_are_kept_in_order),
        cmocka_unit_test(a_late_sample_is_inserted_where_it_belongs),
        cmocka_unit_test(a_sample_at_a_time_already_held_is_dropped),
        cmocka_unit_test(a_full_ring_gives_up_its_oldest_sample),
        cmocka_unit_test(a_full_ring_drops_a_sample_older_than_all_it_holds),
        cmocka_unit_test(a_full_ring_takes_a_late_sample_inside_its_window),
        cmocka_unit_test(a_full_ring_keeps_its_oldest_sample_while_the_render_time_needs_it),
        cmocka_unit_test(a_fast_sender_is_thinned_so_the_ring_still_spans_the_delay),
        cmocka_unit_test(a_non_finite_time_is_refused),
        cmocka_unit_test(a_restart_keeps_one_sample_and_drops_older_ones_from_then_on),
        cmocka_unit_test(a_restart_at_a_non_finite_time_leaves_an_empty_ring_without_floor),
        cmocka_unit_test(before_the_oldest_sample_the_oldest_is_shown),
        cmocka_unit_test(exactly_on_a_sample_that_sample_is_shown),
        cmocka_unit_test(between_two_samples_the_bracketing_pair_is_slerped),
        cmocka_unit_test(interpolation_takes_the_shorter_arc),
        cmocka_unit_test(past_the_newest_sample_it_holds_without_extrapolation),
        cmocka_unit_test(extrapolation_follows_the_last_angular_velocity),
        cmocka_unit_test(extrapolation_stops_at_its_cap),
        cmocka_unit_test(one_sample_is_held_even_with_extrapolation),
        cmocka_unit_test(it_is_in_motion_until_the_render_time_passes_the_end),
        cmocka_unit_test(random_arrival_orders_give_the_same_ring),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
