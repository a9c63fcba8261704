/* test_quat_slerp.c: interpolation and distance in proto/quat.c: lerp, nlerp and slerp (endpoints,
 * the shorter arc, constant angular speed, tiny angles, antipodal inputs), quat_angle and
 * quat_equal_rot, on thousands of seeded random rotations, and their degenerate inputs. */

#include <math.h>

#include "quat_testutil.h"

static void lerp_is_the_plain_formula(void **state)
{
    (void)state;
    quat a = {1, 2, 3, 4}, b = {-1, 0, 1, 2};
    assert_quat_exact(quat_lerp(a, b, 0.0), a);
    assert_quat_exact(quat_lerp(a, b, 1.0), b);
    assert_quat_exact(quat_lerp(a, b, 0.5), ((quat){0, 1, 2, 3}));
    assert_quat_exact(quat_lerp(a, b, 2.0), ((quat){-3, -2, -1, 0})); /* extrapolates */
    /* no shortest arc, no normalization */
    quat u = {1, 0, 0, 0}, v = {-1, 0, 0, 0};
    assert_quat_exact(quat_lerp(u, v, 0.5), ((quat){0, 0, 0, 0}));
}

static void nlerp_is_unit_and_takes_the_shorter_arc(void **state)
{
    (void)state;
    uint64_t s = 201;
    for (int n = 0; n < N_RANDOM; n++) {
        quat a = rnd_quat(&s), b = rnd_quat(&s);
        double t = rnd_unit(&s);
        quat r = quat_nlerp(a, b, t);
        assert_near(quat_norm(r), 1.0, 4e-16);
        assert_quat_near(quat_nlerp(a, quat_neg(b), t), r, 1e-15); /* b and -b alike */
        double ab = quat_angle(a, b);
        /* on the shorter arc: the two partial angles add up to the whole */
        assert_near(quat_angle(a, r) + quat_angle(r, b), ab, 1e-13);
        assert_near(quat_angle(quat_nlerp(a, b, 0.0), a), 0.0, 1e-15);
        assert_near(quat_angle(quat_nlerp(a, b, 1.0), b), 0.0, 1e-15);
    }
}

static void slerp_is_exact_at_both_ends(void **state)
{
    (void)state;
    uint64_t s = 202;
    for (int n = 0; n < N_RANDOM; n++) {
        quat a = rnd_quat(&s), b = rnd_quat(&s);
        assert_quat_exact(quat_slerp(a, b, 0.0), a);
        quat end = quat_dot(a, b) < 0.0 ? quat_neg(b) : b; /* b, on a's hemisphere */
        assert_quat_exact(quat_slerp(a, b, 1.0), end);
    }
}

static void slerp_takes_the_shorter_arc(void **state)
{
    (void)state;
    uint64_t s = 203;
    for (int n = 0; n < N_RANDOM; n++) {
        quat a = rnd_quat(&s), b = rnd_quat(&s);
        double t = rnd_unit(&s);
        quat r = quat_slerp(a, b, t);
        assert_quat_near(quat_slerp(a, quat_neg(b), t), r, 1e-15);
        assert_near(quat_angle(a, r) + quat_angle(r, b), quat_angle(a, b), 1e-13);
        assert_true(quat_dot(a, r) >= 0.0); /* never the long way round through -a */
    }
    /* two orientations 0.2 rad apart stored on opposite hemispheres: halfway is 0.1 from each */
    quat a = quat_from_axis_angle((vec3){0, 0, 1}, 0.1);
    quat b = quat_neg(quat_from_axis_angle((vec3){0, 0, 1}, 0.3));
    quat mid = quat_slerp(a, b, 0.5);
    assert_near(quat_angle(mid, quat_from_axis_angle((vec3){0, 0, 1}, 0.2)), 0.0, 1e-15);
}

static void slerp_moves_at_constant_angular_speed(void **state)
{
    (void)state;
    uint64_t s = 204;
    double worst = 0.0;
    for (int n = 0; n < N_RANDOM; n++) {
        quat a = rnd_quat(&s), b = rnd_quat(&s);
        if (n % 5 == 0) { /* also small steps, as the daemon's smoothing takes them */
            b = quat_mul(a, quat_from_rotvec(rnd_vec(&s, 1e-3)));
        }
        double ab = quat_angle(a, b);
        for (int k = 0; k <= 10; k++) {
            double t = k / 10.0;
            quat r = quat_slerp(a, b, t);
            assert_near(quat_norm(r), 1.0, 4e-16);
            double err = fabs(quat_angle(a, r) - t * ab);
            worst = err > worst ? err : worst;
            assert_near(quat_angle(a, r), t * ab, 1e-12);
            assert_near(quat_angle(r, b), (1.0 - t) * ab, 1e-12);
        }
    }
    print_message("worst |angle(slerp(a,b,t),a) - t angle(a,b)|: %.3g rad\n", worst);
}

static void slerp_matches_the_exponential_form(void **state)
{
    (void)state;
    uint64_t s = 205;
    for (int n = 0; n < N_RANDOM; n++) {
        quat a = rnd_quat(&s), b = rnd_quat(&s);
        double t = rnd_range(&s, -0.5, 1.5); /* also extrapolation */
        /* slerp(a, b, t) = a exp(t log(a^-1 b)) on the shorter arc */
        vec3 r = quat_to_rotvec(quat_mul(quat_conj(a), b));
        quat expect = quat_mul(a, quat_from_rotvec(vec3_scale(r, t)));
        assert_near(quat_angle(quat_slerp(a, b, t), expect), 0.0, 1e-13);
    }
}

static void slerp_of_tiny_angles_stays_accurate(void **state)
{
    (void)state;
    uint64_t s = 206;
    double steps[] = {1e-15,
                      1e-12,
                      1e-9,
                      0.5 * QUAT_SLERP_MIN_ANGLE,
                      QUAT_SLERP_MIN_ANGLE,
                      2.0 * QUAT_SLERP_MIN_ANGLE,
                      1e-5};
    for (size_t i = 0; i < sizeof steps / sizeof steps[0]; i++) {
        for (int n = 0; n < 1000; n++) {
            quat a = rnd_quat(&s);
            quat b = quat_mul(a, quat_from_axis_angle(rnd_dir(&s), steps[i]));
            double ab = quat_angle(a, b);
            double t = rnd_unit(&s);
            quat r = quat_slerp(a, b, t);
            assert_near(quat_norm(r), 1.0, 4e-16);
            /* relative to the step: the nlerp fall-back is invisible at these sizes */
            assert_near(quat_angle(a, r), t * ab, 1e-15 + 1e-6 * ab);
            assert_near(quat_angle(r, b), (1.0 - t) * ab, 1e-15 + 1e-6 * ab);
        }
    }
    quat a = rnd_quat(&s);
    assert_quat_near(quat_slerp(a, a, 0.3), a, 4e-16); /* identical inputs */
}

static void slerp_of_antipodal_inputs_stays_put(void **state)
{
    (void)state;
    uint64_t s = 207;
    for (int n = 0; n < 1000; n++) {
        quat a = rnd_quat(&s);
        double t = rnd_unit(&s);
        /* -a is the same orientation: no motion at all, not a turn through 2 pi */
        assert_near(quat_angle(quat_slerp(a, quat_neg(a), t), a), 0.0, 1e-15);
        assert_near(quat_angle(quat_nlerp(a, quat_neg(a), t), a), 0.0, 1e-15);
    }
    /* half a turn apart (dot = 0): both arcs are as long; still unit, at half the angle */
    quat a = quat_identity(), b = {0, 1, 0, 0};
    quat r = quat_slerp(a, b, 0.5);
    assert_near(quat_norm(r), 1.0, 4e-16);
    assert_near(quat_angle(a, r), PI / 2, 1e-15);
}

static void slerp_and_nlerp_of_degenerate_input_give_the_identity(void **state)
{
    (void)state;
    /* the partner is not the identity, so a result that merely follows it is caught */
    quat good = quat_from_axis_angle((vec3){1, 2, 3}, 0.7);
    quat other = quat_from_axis_angle((vec3){-2, 0, 1}, 2.5);
    quat bad[] = {{0, 0, 0, 0},        {1e-160, 0, -1e-170, 0} /* below QUAT_NORM_MIN */,
                  {4.9e-324, 0, 0, 0}, {NAN, 0, 0, 0},
                  {0, INFINITY, 0, 0}, {0.5, 0.5, -INFINITY, NAN}};
    double ts[] = {0.0, 0.25, 0.5, 0.75, 1.0, -0.5, 1.5}; /* both ends included */
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        for (size_t j = 0; j < sizeof ts / sizeof ts[0]; j++) {
            assert_identity(quat_slerp(bad[i], good, ts[j]));
            assert_identity(quat_slerp(good, bad[i], ts[j]));
            assert_identity(quat_slerp(bad[i], bad[i], ts[j]));
            assert_identity(quat_nlerp(bad[i], good, ts[j]));
            assert_identity(quat_nlerp(good, bad[i], ts[j]));
            assert_identity(quat_nlerp(bad[i], bad[i], ts[j]));
        }
    }
    double bad_t[] = {NAN, INFINITY, -INFINITY};
    for (size_t j = 0; j < sizeof bad_t / sizeof bad_t[0]; j++) {
        assert_identity(quat_slerp(good, other, bad_t[j]));
        assert_identity(quat_slerp(good, good, bad_t[j])); /* the nlerp branch too */
        assert_identity(quat_nlerp(good, other, bad_t[j]));
        assert_identity(quat_nlerp(good, good, bad_t[j]));
    }
}

static void angle_is_accurate_from_zero_to_pi(void **state)
{
    (void)state;
    uint64_t s = 208;
    double angles[] = {0.0, 1e-300, 1e-15, 1e-10, 1e-5, 0.5, 2.0, PI - 1e-10, PI};
    for (size_t i = 0; i < sizeof angles / sizeof angles[0]; i++) {
        for (int n = 0; n < 1000; n++) {
            quat a = rnd_quat(&s);
            quat b = quat_mul(a, quat_from_axis_angle(rnd_dir(&s), angles[i]));
            /* acos(|dot|) would lose half the digits near 0; atan2 keeps them */
            double tol = 1e-15 + 1e-14 * angles[i];
            assert_near(quat_angle(a, b), angles[i], angles[i] < 1e-5 ? 1e-15 : tol);
            assert_near(quat_angle(b, a), angles[i], angles[i] < 1e-5 ? 1e-15 : tol);
            assert_near(quat_angle(quat_neg(a), b), quat_angle(a, b), 0.0);
            assert_near(quat_angle(quat_scale(a, 7.0), quat_scale(b, 0.01)), quat_angle(a, b),
                        1e-15);
        }
    }
    /* beyond pi the other way round is shorter */
    quat z = quat_from_axis_angle((vec3){0, 0, 1}, 1.5 * PI);
    assert_near(quat_angle(quat_identity(), z), 0.5 * PI, 1e-15);
}

static void angle_and_equal_rot_take_any_magnitude(void **state)
{
    (void)state;
    /* the product of two 1e200 quaternions overflows; their normalized forms are 2 pi / 3 apart */
    quat a = {1e200, 1e200, 0, 0}, b = {1e200, 0, 1e200, 0};
    assert_near(quat_angle(a, b), 2.0 * PI / 3.0, 1e-15);
    assert_true(quat_equal_rot(a, quat_scale(a, 1e-300), 1e-15));
    assert_false(quat_equal_rot(a, b, 2.0));
    uint64_t s = 210;
    for (int n = 0; n < N_RANDOM; n++) {
        quat p = rnd_quat(&s), q = rnd_quat(&s);
        if (n % 2 == 0) { /* also near each other, where the angle is most sensitive */
            q = quat_mul(p, quat_from_rotvec(rnd_vec(&s, 1e-6)));
        }
        double ab = quat_angle(p, q);
        /* from just above QUAT_NORM_MIN (the largest component of a unit quaternion is >= 1/2) to
         * near DBL_MAX, independently for each */
        double kp = pow(10.0, rnd_range(&s, -149.5, 307.5));
        double kq = pow(10.0, rnd_range(&s, -149.5, 307.5));
        quat sp = quat_scale(p, kp), sq = quat_scale(q, kq);
        assert_near(quat_angle(sp, sq), ab, 1e-15);
        assert_near(quat_angle(sq, sp), ab, 1e-15);
        assert_true(quat_equal_rot(sp, quat_neg(sq), ab + 1e-15));
        assert_false(quat_equal_rot(sp, sq, ab - 1e-15 - 1e-9 * ab));
    }
}

static void angle_of_degenerate_input_is_nan_and_never_equal(void **state)
{
    (void)state;
    quat bad[] = {{0, 0, 0, 0}, {1e-200, 0, 0, 0}, {NAN, 0, 0, 0}, {0, 0, -INFINITY, 0}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_true(isnan(quat_angle(bad[i], quat_identity())));
        assert_true(isnan(quat_angle(quat_identity(), bad[i])));
        assert_false(quat_equal_rot(bad[i], quat_identity(), 10.0));
        assert_false(quat_equal_rot(bad[i], bad[i], 10.0));
    }
}

static void equal_rot_compares_rotations_within_a_tolerance(void **state)
{
    (void)state;
    uint64_t s = 209;
    for (int n = 0; n < N_RANDOM; n++) {
        quat a = rnd_quat(&s);
        quat b = quat_mul(a, quat_from_axis_angle(rnd_dir(&s), 1e-6));
        assert_true(quat_equal_rot(a, a, 1e-15));
        assert_true(quat_equal_rot(a, quat_neg(a), 1e-15));
        assert_true(quat_equal_rot(a, b, 1.1e-6));
        assert_true(quat_equal_rot(quat_neg(b), a, 1.1e-6));
        assert_false(quat_equal_rot(a, b, 0.9e-6));
    }
    assert_false(quat_equal_rot(quat_identity(), quat_identity(), NAN));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(lerp_is_the_plain_formula),
        cmocka_unit_test(nlerp_is_unit_and_takes_the_shorter_arc),
        cmocka_unit_test(slerp_is_exact_at_both_ends),
        cmocka_unit_test(slerp_takes_the_shorter_arc),
        cmocka_unit_test(slerp_moves_at_constant_angular_speed),
        cmocka_unit_test(slerp_matches_the_exponential_form),
        cmocka_unit_test(slerp_of_tiny_angles_stays_accurate),
        cmocka_unit_test(slerp_of_antipodal_inputs_stays_put),
        cmocka_unit_test(slerp_and_nlerp_of_degenerate_input_give_the_identity),
        cmocka_unit_test(angle_is_accurate_from_zero_to_pi),
        cmocka_unit_test(angle_and_equal_rot_take_any_magnitude),
        cmocka_unit_test(angle_of_degenerate_input_is_nan_and_never_equal),
        cmocka_unit_test(equal_rot_compares_rotations_within_a_tolerance),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
