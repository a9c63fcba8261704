/* test_quat_euler.c: Euler angles of proto/quat.c for all 24 sequences (12 axis orders, intrinsic
 * upper-case and extrinsic lower-case, scipy's conventions): composition of elementary rotations,
 * round trips on thousands of seeded rotations, ranges, and inputs exactly at and within 1e-9 of
 * gimbal lock, where rotations are compared (quat_angle), never angle triples. */

#include <math.h>
#include <string.h>

#include "quat_testutil.h"

static const char *const SEQS[24] = {
    "XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ",
    "xyz", "xzy", "yxz", "yzx", "zxy", "zyx", "xyx", "xzx", "yxy", "yzy", "zxz", "zyz",
};

static bool is_proper(const char *seq)
{
    return seq[0] == seq[2];
}

/* The middle angle's range for seq, whose ends are the gimbal locks. */
static void middle_range(const char *seq, double *lo, double *hi)
{
    *lo = is_proper(seq) ? 0.0 : -PI / 2;
    *hi = is_proper(seq) ? PI : PI / 2;
}

static vec3 basis(char c)
{
    int i = (c | 0x20) - 'x';
    return (vec3){i == 0, i == 1, i == 2};
}

/* An independent construction: elementary rotations by axis-angle, composed as scipy does. */
static quat euler_reference(const char *seq, vec3 a)
{
    quat e0 = quat_from_axis_angle(basis(seq[0]), a.x);
    quat e1 = quat_from_axis_angle(basis(seq[1]), a.y);
    quat e2 = quat_from_axis_angle(basis(seq[2]), a.z);
    bool intrinsic = seq[0] >= 'X' && seq[0] <= 'Z';
    return intrinsic ? quat_mul(quat_mul(e0, e1), e2) : quat_mul(quat_mul(e2, e1), e0);
}

/* Angles in seq order, as many as asked for, the middle one within [lo, hi]. */
static vec3 rnd_angles(uint64_t *s, double lo, double hi)
{
    return (vec3){rnd_range(s, -PI, PI), rnd_range(s, lo, hi), rnd_range(s, -PI, PI)};
}

static double wrapped_diff(double a, double b) /* a - b modulo 2 pi, in [-pi, pi] */
{
    return remainder(a - b, 2 * PI);
}

static void assert_in_ranges(const char *seq, vec3 e)
{
    double lo, hi;
    middle_range(seq, &lo, &hi);
    assert_true(e.y >= lo && e.y <= hi);
    assert_true(e.x > -PI && e.x <= PI);
    assert_true(e.z > -PI && e.z <= PI);
}

static void the_24_sequences_are_valid_and_others_are_not(void **state)
{
    (void)state;
    for (int i = 0; i < 24; i++) {
        assert_true(quat_euler_seq_valid(SEQS[i]));
    }
    const char *bad[] = {"",    "X",  "XY",   "XYZW", "XXY", "XYY", "XyZ", "xYz",   "XYz", "xxy",
                         "ABC", "xy", "zyx ", " zyx", "WXY", "XYW", "123", "XZ\0X", "Xyz", "XYZ\n"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        quat q = {7, 7, 7, 7};
        vec3 e = {7, 7, 7};
        bool lock = true;
        assert_false(quat_euler_seq_valid(bad[i]));
        assert_false(quat_from_euler(bad[i], (vec3){0.1, 0.2, 0.3}, &q));
        assert_true(q.w == 1 && q.x == 0 && q.y == 0 && q.z == 0);
        assert_false(quat_to_euler(bad[i], quat_identity(), &e, &lock));
        assert_true(e.x == 0 && e.y == 0 && e.z == 0 && !lock);
    }
    assert_false(quat_euler_seq_valid(NULL));
    assert_false(quat_from_euler(NULL, (vec3){0, 0, 0}, &(quat){0, 0, 0, 0}));
    assert_false(quat_to_euler(NULL, quat_identity(), &(vec3){0, 0, 0}, NULL));
}

static void from_euler_composes_elementary_rotations_like_scipy(void **state)
{
    (void)state;
    uint64_t s = 101;
    for (int i = 0; i < 24; i++) {
        for (int n = 0; n < 500; n++) {
            vec3 a = rnd_vec(&s, 4.0); /* any angles, also outside the canonical ranges */
            quat q;
            assert_true(quat_from_euler(SEQS[i], a, &q));
            assert_quat_near(q, euler_reference(SEQS[i], a), 1e-15);
            assert_near(quat_norm(q), 1.0, 1e-15);
        }
    }
    /* intrinsic XYZ: first about X, then about the new Y, then the newest Z */
    quat q;
    assert_true(quat_from_euler("XYZ", (vec3){PI / 2, PI / 2, 0}, &q));
    assert_vec_near(quat_rotate(q, (vec3){0, 0, 1}), ((vec3){1, 0, 0}), 1e-15);
    /* extrinsic xyz: the same angles about the fixed axes */
    assert_true(quat_from_euler("xyz", (vec3){PI / 2, PI / 2, 0}, &q));
    assert_vec_near(quat_rotate(q, (vec3){0, 0, 1}), ((vec3){0, -1, 0}), 1e-15);
}

static void intrinsic_abc_is_extrinsic_cba_with_the_angles_reversed(void **state)
{
    (void)state;
    uint64_t s = 102;
    for (int i = 0; i < 12; i++) {
        char rev[4] = {(char)(SEQS[i][2] | 0x20), (char)(SEQS[i][1] | 0x20),
                       (char)(SEQS[i][0] | 0x20), '\0'};
        for (int n = 0; n < 500; n++) {
            vec3 a = rnd_vec(&s, PI), e1, e2;
            quat p, q;
            assert_true(quat_from_euler(SEQS[i], a, &p));
            assert_true(quat_from_euler(rev, (vec3){a.z, a.y, a.x}, &q));
            assert_quat_near(p, q, 1e-15);
            assert_true(quat_to_euler(SEQS[i], p, &e1, NULL));
            assert_true(quat_to_euler(rev, p, &e2, NULL));
            assert_near(wrapped_diff(e1.x, e2.z), 0.0, 1e-12);
            assert_near(e1.y, e2.y, 1e-12);
            assert_near(wrapped_diff(e1.z, e2.x), 0.0, 1e-12);
        }
    }
}

static void random_rotations_round_trip_through_every_sequence(void **state)
{
    (void)state;
    uint64_t s = 103;
    double worst = 0.0;
    for (int i = 0; i < 24; i++) {
        for (int n = 0; n < 2000; n++) {
            quat q = rnd_quat(&s), back;
            if (n % 3 == 0) {
                q = quat_scale(q, rnd_range(&s, 0.01, 100.0)); /* need not be unit */
            }
            vec3 e;
            bool lock = true;
            assert_true(quat_to_euler(SEQS[i], q, &e, &lock));
            assert_false(lock); /* a random rotation is (almost surely) far from the lock */
            assert_in_ranges(SEQS[i], e);
            assert_true(quat_from_euler(SEQS[i], e, &back));
            double err = quat_angle(q, back);
            worst = err > worst ? err : worst;
            assert_near(err, 0.0, 1e-13);
            /* q and -q give the same angles */
            vec3 f;
            assert_true(quat_to_euler(SEQS[i], quat_neg(q), &f, NULL));
            assert_near(wrapped_diff(e.x, f.x), 0.0, 1e-13);
            assert_near(e.y, f.y, 1e-13);
            assert_near(wrapped_diff(e.z, f.z), 0.0, 1e-13);
        }
    }
    print_message("worst rotation error of 48000 Euler round trips: %.3g rad\n", worst);
}

static void angles_in_range_and_away_from_lock_come_back_unchanged(void **state)
{
    (void)state;
    uint64_t s = 104;
    for (int i = 0; i < 24; i++) {
        double lo, hi;
        middle_range(SEQS[i], &lo, &hi);
        for (int n = 0; n < 2000; n++) {
            vec3 a = rnd_angles(&s, lo + 1e-3, hi - 1e-3), e;
            quat q;
            bool lock = true;
            assert_true(quat_from_euler(SEQS[i], a, &q));
            assert_true(quat_to_euler(SEQS[i], q, &e, &lock));
            assert_false(lock);
            /* the outer angles' conditioning is 1/sin(distance to lock), here at most 1000 */
            assert_near(wrapped_diff(e.x, a.x), 0.0, 1e-11);
            assert_near(e.y, a.y, 1e-12);
            assert_near(wrapped_diff(e.z, a.z), 0.0, 1e-11);
        }
    }
}

static void exactly_at_gimbal_lock_the_third_angle_is_zero_and_the_rotation_kept(void **state)
{
    (void)state;
    uint64_t s = 105;
    double worst = 0.0;
    for (int i = 0; i < 24; i++) {
        double lo, hi;
        middle_range(SEQS[i], &lo, &hi);
        for (int n = 0; n < 1000; n++) {
            double mid = n % 2 ? lo : hi;
            vec3 a = rnd_angles(&s, mid, mid), e;
            quat q, back;
            bool lock = false;
            assert_true(quat_from_euler(SEQS[i], a, &q));
            assert_true(quat_to_euler(SEQS[i], q, &e, &lock));
            assert_true(lock);
            assert_true(e.z == 0.0);
            assert_near(e.y, mid, 1e-15);
            assert_in_ranges(SEQS[i], e);
            assert_true(quat_from_euler(SEQS[i], e, &back));
            double err = quat_angle(q, back);
            worst = err > worst ? err : worst;
            assert_near(err, 0.0, 1e-13);
        }
    }
    print_message("worst rotation error exactly at gimbal lock: %.3g rad\n", worst);
}

static void within_1e_9_of_gimbal_lock_the_angles_still_give_the_rotation(void **state)
{
    (void)state;
    uint64_t s = 106;
    double worst = 0.0;
    int locks = 0;
    for (int i = 0; i < 24; i++) {
        double lo, hi;
        middle_range(SEQS[i], &lo, &hi);
        for (int n = 0; n < 2000; n++) {
            double off = rnd_range(&s, 0.0, 1e-9);
            if (n % 4 == 0) {
                off = rnd_range(&s, 0.0, 2.0 * QUAT_GIMBAL_EPS); /* both sides of the flag */
            }
            double mid = n % 2 ? lo + off : hi - off;
            vec3 a = rnd_angles(&s, mid, mid), e;
            quat q, back;
            bool lock = false;
            assert_true(quat_from_euler(SEQS[i], a, &q));
            assert_true(quat_to_euler(SEQS[i], q, &e, &lock));
            assert_in_ranges(SEQS[i], e);
            if (lock) {
                assert_true(e.z == 0.0);
                locks++;
            }
            assert_true(quat_from_euler(SEQS[i], e, &back));
            double err = quat_angle(q, back);
            worst = err > worst ? err : worst;
            /* setting the third angle to 0 at the flag moves it by at most ~2 QUAT_GIMBAL_EPS */
            assert_near(err, 0.0, 2.5 * QUAT_GIMBAL_EPS);
            /* a middle angle beyond the flag's threshold is never called gimbal lock */
            if (off > 1.01 * QUAT_GIMBAL_EPS) {
                assert_false(lock);
            }
        }
    }
    assert_true(locks > 0);
    print_message("worst rotation error within 1e-9 of gimbal lock: %.3g rad (%d flagged)\n", worst,
                  locks);
}

static void yaw_pitch_roll_matches_known_values(void **state)
{
    (void)state;
    /* intrinsic ZYX (yaw, pitch, roll) = extrinsic xyz (roll, pitch, yaw) */
    vec3 e;
    bool lock;
    quat q = quat_mul(quat_from_axis_angle((vec3){0, 0, 1}, 0.3),
                      quat_mul(quat_from_axis_angle((vec3){0, 1, 0}, -0.2),
                               quat_from_axis_angle((vec3){1, 0, 0}, 0.1)));
    assert_true(quat_to_euler("ZYX", q, &e, &lock));
    assert_false(lock);
    assert_vec_near(e, ((vec3){0.3, -0.2, 0.1}), 1e-15);
    assert_true(quat_to_euler("xyz", q, &e, &lock));
    assert_vec_near(e, ((vec3){0.1, -0.2, 0.3}), 1e-15);
    /* identity: all zero; proper sequences are at their lock (middle 0) there */
    assert_true(quat_to_euler("XYZ", quat_identity(), &e, &lock));
    assert_false(lock);
    assert_vec_near(e, ((vec3){0, 0, 0}), 0.0);
    assert_true(quat_to_euler("ZXZ", quat_identity(), &e, &lock));
    assert_true(lock);
    assert_vec_near(e, ((vec3){0, 0, 0}), 0.0);
    /* a half turn about X in XYZ: the first angle is pi (not -pi) */
    assert_true(quat_to_euler("XYZ", quat_from_axis_angle((vec3){1, 0, 0}, PI), &e, &lock));
    assert_vec_near(e, ((vec3){PI, 0, 0}), 1e-15);
}

static void outer_angles_of_minus_pi_are_reported_as_pi(void **state)
{
    (void)state;
    /* a turn about -X seen as zxz: the outer angles land exactly on the +-pi boundary; the range
     * is (-pi, pi], whatever the sign of the zero components */
    quat qs[] = {{0.8, -0.6, 0.0, 0.0}, {0.8, -0.6, -0.0, -0.0}, {-0.8, 0.6, 0.0, -0.0}};
    for (size_t i = 0; i < sizeof qs / sizeof qs[0]; i++) {
        vec3 e;
        quat back;
        assert_true(quat_to_euler("zxz", qs[i], &e, NULL));
        assert_true(e.x == PI && e.z == PI);
        assert_near(e.y, 2.0 * atan2(0.6, 0.8), 1e-15);
        assert_true(quat_from_euler("zxz", e, &back));
        assert_near(quat_angle(back, qs[i]), 0.0, 1e-15);
    }
}

static void degenerate_euler_inputs_give_false_and_documented_outputs(void **state)
{
    (void)state;
    quat q = {7, 7, 7, 7};
    assert_false(quat_from_euler("XYZ", (vec3){NAN, 0, 0}, &q));
    assert_true(q.w == 1 && q.x == 0 && q.y == 0 && q.z == 0);
    assert_false(quat_from_euler("zyz", (vec3){0, 0, INFINITY}, &q));
    assert_false(quat_from_euler("XYZ", (vec3){0, 0, 0}, NULL));
    quat bad[] = {{0, 0, 0, 0}, {1e-200, 0, 0, 0}, {NAN, 0, 0, 0}, {0, 0, INFINITY, 0}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        vec3 e = {7, 7, 7};
        bool lock = true;
        assert_false(quat_to_euler("ZYX", bad[i], &e, &lock));
        assert_true(e.x == 0 && e.y == 0 && e.z == 0 && !lock);
    }
    bool lock = true;
    assert_false(quat_to_euler("ZYX", quat_identity(), NULL, &lock));
    assert_false(lock);
    vec3 e;
    assert_true(quat_to_euler("ZYX", quat_identity(), &e, NULL)); /* gimbal_lock may be NULL */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_24_sequences_are_valid_and_others_are_not),
        cmocka_unit_test(from_euler_composes_elementary_rotations_like_scipy),
        cmocka_unit_test(intrinsic_abc_is_extrinsic_cba_with_the_angles_reversed),
        cmocka_unit_test(random_rotations_round_trip_through_every_sequence),
        cmocka_unit_test(angles_in_range_and_away_from_lock_come_back_unchanged),
        cmocka_unit_test(exactly_at_gimbal_lock_the_third_angle_is_zero_and_the_rotation_kept),
        cmocka_unit_test(within_1e_9_of_gimbal_lock_the_angles_still_give_the_rotation),
        cmocka_unit_test(yaw_pitch_roll_matches_known_values),
        cmocka_unit_test(outer_angles_of_minus_pi_are_reported_as_pi),
        cmocka_unit_test(degenerate_euler_inputs_give_false_and_documented_outputs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
