/* test_quat.c: identities of proto/quat.c on thousands of seeded random rotations (algebra,
 * rotating vectors, matrices, axis-angle, rotation vectors, exp/log, from_to, look_rotation,
 * integration) and every degenerate input with its documented result. Euler angles, slerp and the
 * scipy reference table have their own executables (test_quat_euler, _slerp, _reference). */

#include <math.h>
#include <stdio.h>

#include "quat_testutil.h"

static const quat Q_ZERO = {0.0, 0.0, 0.0, 0.0};

/* The degenerate quaternions every normalizing function must survive. */
static quat degenerate_quat(int i)
{
    switch (i) {
    case 0:
        return Q_ZERO;
    case 1:
        return (quat){1e-160, -1e-170, 0.0, 1e-200}; /* below QUAT_NORM_MIN */
    case 2:
        return (quat){NAN, 0.0, 0.0, 0.0};
    case 3:
        return (quat){0.5, INFINITY, 0.5, 0.5};
    case 4:
        return (quat){0.5, 0.5, -INFINITY, NAN};
    default:
        return (quat){4.9e-324, 0.0, 0.0, 0.0}; /* the smallest subnormal */
    }
}
enum { N_DEGENERATE_QUAT = 6 };

static vec3 vec_full_rotate(quat q, vec3 v) /* q v q* by two full Hamilton products */
{
    quat p = quat_mul(quat_mul(q, (quat){0.0, v.x, v.y, v.z}), quat_conj(q));
    return (vec3){p.x, p.y, p.z};
}

static double det3(mat3 m)
{
    const double(*a)[3] = (const double(*)[3])m.m;
    return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
           a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
           a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
}

/* ---- algebra ---- */

static void identity_is_the_neutral_element_of_mul(void **state)
{
    (void)state;
    uint64_t s = 1;
    assert_quat_exact(quat_identity(), ((quat){1.0, 0.0, 0.0, 0.0}));
    for (int n = 0; n < N_RANDOM; n++) {
        quat q = rnd_quat(&s);
        assert_quat_near(quat_mul(quat_identity(), q), q, 0.0);
        assert_quat_near(quat_mul(q, quat_identity()), q, 0.0);
    }
}

static void hamilton_product_follows_ij_equals_k(void **state)
{
    (void)state;
    quat i = {0, 1, 0, 0}, j = {0, 0, 1, 0}, k = {0, 0, 0, 1};
    assert_quat_exact(quat_mul(i, j), k);
    assert_quat_exact(quat_mul(j, k), i);
    assert_quat_exact(quat_mul(k, i), j);
    assert_quat_exact(quat_mul(j, i), quat_neg(k));
    assert_quat_exact(quat_mul(i, i), ((quat){-1, 0, 0, 0}));
    assert_quat_exact(quat_mul(quat_mul(i, j), k), ((quat){-1, 0, 0, 0})); /* ijk = -1 */
}

static void mul_rotates_by_b_first_then_by_a(void **state)
{
    (void)state;
    uint64_t s = 2;
    for (int n = 0; n < N_RANDOM; n++) {
        quat a = rnd_quat(&s), b = rnd_quat(&s);
        vec3 v = rnd_vec(&s, 3.0);
        assert_vec_near(quat_rotate(quat_mul(a, b), v), quat_rotate(a, quat_rotate(b, v)), 1e-14);
    }
    /* a quarter turn about Z then one about X: X goes to Y (by Z), Y goes to Z (by X) */
    quat rz = quat_from_axis_angle((vec3){0, 0, 1}, PI / 2);
    quat rx = quat_from_axis_angle((vec3){1, 0, 0}, PI / 2);
    assert_vec_near(quat_rotate(quat_mul(rx, rz), (vec3){1, 0, 0}), ((vec3){0, 0, 1}), 1e-15);
}

static void mul_is_associative(void **state)
{
    (void)state;
    uint64_t s = 3;
    for (int n = 0; n < N_RANDOM; n++) {
        quat a = rnd_quat(&s), b = rnd_quat(&s), c = rnd_quat(&s);
        assert_quat_near(quat_mul(quat_mul(a, b), c), quat_mul(a, quat_mul(b, c)), 1e-15);
    }
}

static void q_and_minus_q_rotate_alike(void **state)
{
    (void)state;
    uint64_t s = 4;
    for (int n = 0; n < N_RANDOM; n++) {
        quat q = rnd_quat(&s);
        vec3 v = rnd_vec(&s, 2.0);
        assert_vec_near(quat_rotate(q, v), quat_rotate(quat_neg(q), v), 1e-15);
        mat3 a = quat_to_mat3(q), b = quat_to_mat3(quat_neg(q));
        for (int r = 0; r < 3; r++) {
            for (int c = 0; c < 3; c++) {
                assert_near(a.m[r][c], b.m[r][c], 1e-15);
            }
        }
        assert_near(quat_angle(q, quat_neg(q)), 0.0, 1e-15);
    }
}

static void conj_and_inverse_undo_the_rotation(void **state)
{
    (void)state;
    uint64_t s = 5;
    assert_quat_exact(quat_conj((quat){1, 2, 3, 4}), ((quat){1, -2, -3, -4}));
    for (int n = 0; n < N_RANDOM; n++) {
        quat q = rnd_quat(&s);
        assert_quat_near(quat_mul(q, quat_conj(q)), quat_identity(), 1e-15);
        quat big = quat_scale(q, rnd_range(&s, 0.01, 100.0)); /* inverse handles any norm */
        assert_quat_near(quat_mul(big, quat_inverse(big)), quat_identity(), 1e-14);
        assert_quat_near(quat_mul(quat_inverse(big), big), quat_identity(), 1e-14);
    }
    quat huge = quat_scale((quat){0.5, 0.5, 0.5, 0.5}, 1e300); /* |q|^2 overflows */
    assert_quat_near(quat_scale(quat_inverse(huge), 1e300), ((quat){0.5, -0.5, -0.5, -0.5}), 1e-15);
    quat small = quat_scale((quat){0.5, 0.5, 0.5, 0.5}, 1e-140); /* |q|^2 near underflow */
    assert_quat_near(quat_scale(quat_inverse(small), 1e-140), ((quat){0.5, -0.5, -0.5, -0.5}),
                     1e-15);
}

static void inverse_of_degenerate_input_is_the_identity(void **state)
{
    (void)state;
    for (int i = 0; i < N_DEGENERATE_QUAT; i++) {
        assert_identity(quat_inverse(degenerate_quat(i)));
    }
}

static void dot_and_norm_are_the_euclidean_ones(void **state)
{
    (void)state;
    quat q = {1, 2, 3, 4};
    assert_near(quat_dot(q, (quat){-1, 0.5, 2, -0.25}), -1 + 1 + 6 - 1, 0.0);
    assert_near(quat_norm(q), sqrt(30.0), 0.0);
    assert_near(quat_norm(Q_ZERO), 0.0, 0.0);
    /* no overflow or underflow in the squares */
    assert_near(quat_norm(quat_scale(q, 1e200)) / 1e200, sqrt(30.0), 1e-14);
    assert_near(quat_norm(quat_scale(q, 1e-200)) / 1e-200, sqrt(30.0), 1e-14);
    assert_near(quat_norm((quat){4.9e-324, 0, 0, 0}), 4.9e-324, 0.0);
    assert_true(isinf(quat_norm((quat){1, INFINITY, 0, 0})));
    assert_true(isnan(quat_norm((quat){1, NAN, 0, 0})));
}

static void normalize_gives_a_unit_quaternion_of_the_same_direction(void **state)
{
    (void)state;
    uint64_t s = 6;
    for (int n = 0; n < N_RANDOM; n++) {
        quat q = rnd_quat(&s), out;
        double k = pow(10.0, rnd_range(&s, -140.0, 300.0));
        assert_true(quat_normalize(quat_scale(q, k), &out));
        assert_near(quat_norm(out), 1.0, 4e-16);
        assert_quat_near(out, q, 1e-15);
    }
}

static void normalize_rejects_zero_tiny_and_non_finite_with_the_identity(void **state)
{
    (void)state;
    for (int i = 0; i < N_DEGENERATE_QUAT; i++) {
        quat out = {7, 7, 7, 7};
        assert_false(quat_normalize(degenerate_quat(i), &out));
        assert_identity(out);
    }
    quat out;
    assert_true(quat_normalize((quat){0, 0, QUAT_NORM_MIN, 0}, &out)); /* the limit itself is ok */
    assert_quat_exact(out, ((quat){0, 0, 1, 0}));
    assert_false(quat_normalize((quat){0, 0, QUAT_NORM_MIN / 2, 0}, &out));
}

static void component_wise_helpers_do_plain_arithmetic(void **state)
{
    (void)state;
    quat a = {1, 2, 3, 4}, b = {0.5, -1, 2, -3};
    assert_quat_exact(quat_add(a, b), ((quat){1.5, 1, 5, 1}));
    assert_quat_exact(quat_sub(a, b), ((quat){0.5, 3, 1, 7}));
    assert_quat_exact(quat_scale(a, -2), ((quat){-2, -4, -6, -8}));
    assert_quat_exact(quat_neg(a), ((quat){-1, -2, -3, -4}));
    assert_true(quat_is_finite(a));
    assert_false(quat_is_finite((quat){1, 2, NAN, 4}));
    assert_false(quat_is_finite((quat){1, 2, 3, -INFINITY}));
    assert_true(isnan(quat_add(a, (quat){NAN, 0, 0, 0}).w)); /* NaN propagates */
}

static void canonical_makes_w_non_negative_and_q_minus_q_identical(void **state)
{
    (void)state;
    uint64_t s = 7;
    for (int n = 0; n < N_RANDOM; n++) {
        quat q = rnd_quat(&s);
        quat c = quat_canonical(q);
        assert_true(c.w >= 0.0);
        assert_quat_exact(c, quat_canonical(quat_neg(q)));
        assert_true(c.w == q.w ? c.x == q.x : c.x == -q.x);
    }
    /* w == 0: the first non-zero vector component decides */
    assert_quat_exact(quat_canonical((quat){0, -1, 2, 3}), ((quat){0, 1, -2, -3}));
    assert_quat_exact(quat_canonical((quat){0, 0, -2, 3}), ((quat){0, 0, 2, -3}));
    assert_quat_exact(quat_canonical((quat){0, 0, 0, -1}), ((quat){0, 0, 0, 1}));
    assert_quat_exact(quat_canonical((quat){0, 0, 0, 1}), ((quat){0, 0, 0, 1}));
}

static void vec3_helpers_are_right_handed_and_overflow_free(void **state)
{
    (void)state;
    vec3 x = {1, 0, 0}, y = {0, 1, 0}, z = {0, 0, 1}, out;
    assert_vec_near(vec3_cross(x, y), z, 0.0);
    assert_vec_near(vec3_cross(y, z), x, 0.0);
    assert_vec_near(vec3_cross(z, x), y, 0.0);
    assert_vec_near(vec3_add((vec3){1, 2, 3}, (vec3){1, 1, -1}), ((vec3){2, 3, 2}), 0.0);
    assert_vec_near(vec3_sub((vec3){1, 2, 3}, (vec3){1, 1, -1}), ((vec3){0, 1, 4}), 0.0);
    assert_vec_near(vec3_scale((vec3){1, 2, 3}, 0.5), ((vec3){0.5, 1, 1.5}), 0.0);
    assert_near(vec3_dot((vec3){1, 2, 3}, (vec3){4, -5, 6}), 12.0, 0.0);
    assert_near(vec3_norm((vec3){3, 4, 12}), 13.0, 0.0);
    assert_near(vec3_norm((vec3){3e300, 4e300, 12e300}) / 1e300, 13.0, 1e-14);
    assert_near(vec3_norm((vec3){3e-300, 4e-300, 12e-300}) / 1e-300, 13.0, 1e-14);
    assert_true(vec3_normalize((vec3){0, 4.9e-324, 0}, &out)); /* subnormal is still a direction */
    assert_vec_near(out, y, 0.0);
    assert_true(vec3_normalize((vec3){3e300, 4e300, 0}, &out));
    assert_vec_near(out, ((vec3){0.6, 0.8, 0}), 1e-15);
    vec3 bad[] = {{0, 0, 0}, {NAN, 1, 1}, {1, INFINITY, 1}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        out = (vec3){7, 7, 7};
        assert_false(vec3_normalize(bad[i], &out));
        assert_vec_near(out, ((vec3){0, 0, 0}), 0.0);
    }
}

/* ---- rotating vectors and matrices ---- */

static void rotate_matches_the_matrix_and_the_full_product(void **state)
{
    (void)state;
    uint64_t s = 8;
    for (int n = 0; n < N_RANDOM; n++) {
        quat q = rnd_quat(&s);
        vec3 v = rnd_vec(&s, 5.0);
        vec3 r = quat_rotate(q, v);
        assert_vec_near(r, quat_mat3_mul_vec(quat_to_mat3(q), v), 1e-14);
        assert_vec_near(r, vec_full_rotate(q, v), 1e-14);
        assert_near(vec3_norm(r), vec3_norm(v), 1e-14);
    }
    quat z90 = quat_from_axis_angle((vec3){0, 0, 2}, PI / 2); /* right-hand rule: X to Y */
    assert_vec_near(quat_rotate(z90, (vec3){1, 0, 0}), ((vec3){0, 1, 0}), 1e-15);
}

static void mat3_mul_vec_is_row_major_on_column_vectors(void **state)
{
    (void)state;
    mat3 m = {{{1, 2, 3}, {4, 5, 6}, {7, 8, 10}}};
    assert_vec_near(quat_mat3_mul_vec(m, (vec3){1, 0, 0}), ((vec3){1, 4, 7}), 0.0);
    assert_vec_near(quat_mat3_mul_vec(m, (vec3){1, -1, 2}), ((vec3){5, 11, 19}), 0.0);
}

static void to_mat3_is_a_proper_rotation_even_for_non_unit_q(void **state)
{
    (void)state;
    uint64_t s = 9;
    for (int n = 0; n < N_RANDOM; n++) {
        quat q = rnd_quat(&s);
        mat3 m = quat_to_mat3(q);
        double k = pow(10.0, rnd_range(&s, -140.0, 300.0)); /* 2/|q|^2 scaling, not 2/|q| */
        mat3 mk = quat_to_mat3(quat_scale(q, k));
        for (int r = 0; r < 3; r++) {
            for (int c = 0; c < 3; c++) {
                assert_near(mk.m[r][c], m.m[r][c], 1e-14);
                double dot = 0.0; /* columns orthonormal: M^T M = I */
                for (int i = 0; i < 3; i++) {
                    dot += m.m[i][r] * m.m[i][c];
                }
                assert_near(dot, r == c ? 1.0 : 0.0, 1e-14);
            }
        }
        assert_near(det3(m), 1.0, 1e-14);
    }
}

static void to_mat3_of_degenerate_input_is_the_identity_matrix(void **state)
{
    (void)state;
    for (int i = 0; i < N_DEGENERATE_QUAT; i++) {
        mat3 m = quat_to_mat3(degenerate_quat(i));
        mat4 h = quat_to_mat4(degenerate_quat(i));
        for (int r = 0; r < 4; r++) {
            for (int c = 0; c < 4; c++) {
                if (r < 3 && c < 3) {
                    assert_true(m.m[r][c] == (r == c ? 1.0 : 0.0));
                }
                assert_true(h.m[r][c] == (r == c ? 1.0 : 0.0));
            }
        }
    }
}

static void to_mat4_embeds_the_rotation_without_translation(void **state)
{
    (void)state;
    uint64_t s = 10;
    for (int n = 0; n < 100; n++) {
        quat q = quat_scale(rnd_quat(&s), 3.0);
        mat3 m = quat_to_mat3(q);
        mat4 h = quat_to_mat4(q);
        for (int r = 0; r < 4; r++) {
            for (int c = 0; c < 4; c++) {
                double expect = (r < 3 && c < 3) ? m.m[r][c] : (r == c ? 1.0 : 0.0);
                assert_true(h.m[r][c] == expect);
            }
        }
    }
}

static void mat3_round_trip_gives_back_the_rotation(void **state)
{
    (void)state;
    uint64_t s = 11;
    for (int n = 0; n < N_RANDOM; n++) {
        quat q = rnd_quat(&s);
        quat back = quat_from_mat3(quat_to_mat3(q));
        assert_true(back.w >= 0.0);
        assert_near(quat_norm(back), 1.0, 1e-15);
        assert_quat_near(back, quat_canonical(q), 1e-15);
    }
}

static void from_mat3_is_accurate_on_every_shepperd_pivot(void **state)
{
    (void)state;
    /* half turns put the largest component in x, y, z (trace = -1); near-half turns nearly */
    vec3 axes[] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 2, -3}, {-3, 1, 0.5}};
    double angles[] = {PI, PI - 1e-9, PI - 1e-4, 2.0, 1e-9, 0.0};
    for (size_t i = 0; i < sizeof axes / sizeof axes[0]; i++) {
        for (size_t j = 0; j < sizeof angles / sizeof angles[0]; j++) {
            quat q = quat_from_axis_angle(axes[i], angles[j]);
            quat back = quat_from_mat3(quat_to_mat3(q));
            assert_near(quat_angle(back, q), 0.0, 1e-15);
            assert_quat_near(back, quat_canonical(q), 1e-15);
        }
    }
    mat3 flip_x = {{{1, 0, 0}, {0, -1, 0}, {0, 0, -1}}};
    assert_quat_exact(quat_from_mat3(flip_x), ((quat){0, 1, 0, 0}));
}

static void from_mat3_of_non_finite_input_is_the_identity(void **state)
{
    (void)state;
    mat3 m = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++) {
            mat3 bad = m;
            bad.m[r][c] = (r + c) % 2 ? NAN : -INFINITY;
            assert_identity(quat_from_mat3(bad));
        }
    }
    /* not a rotation (zero matrix, a scaled one): still a finite unit quaternion */
    mat3 zero = {{{0}}};
    quat q = quat_from_mat3(zero);
    assert_true(quat_is_finite(q));
    assert_near(quat_norm(q), 1.0, 1e-15);
    mat3 scaled = {{{5, 0, 0}, {0, 5, 0}, {0, 0, 5}}};
    assert_quat_near(quat_from_mat3(scaled), quat_identity(), 1e-15);
}

/* ---- axis-angle and rotation vectors ---- */

static void axis_angle_round_trip_is_canonical_in_zero_to_pi(void **state)
{
    (void)state;
    uint64_t s = 12;
    for (int n = 0; n < N_RANDOM; n++) {
        vec3 axis = rnd_dir(&s);
        double angle = rnd_range(&s, 1e-6, PI);
        double k = rnd_range(&s, 0.1, 10.0); /* axis need not be unit */
        quat q = quat_from_axis_angle(vec3_scale(axis, k), angle);
        assert_near(quat_norm(q), 1.0, 1e-15);
        vec3 a;
        double t;
        quat_to_axis_angle(q, &a, &t);
        assert_near(t, angle, 1e-14);
        assert_vec_near(a, axis, 1e-9); /* axis conditioning is 1/sin(angle/2) at small angles */
        /* beyond pi the canonical form is 2 pi - angle about -axis */
        quat_to_axis_angle(quat_from_axis_angle(axis, 2 * PI - angle), &a, &t);
        assert_near(t, angle, 1e-13);
        assert_vec_near(a, vec3_scale(axis, -1.0), 1e-8);
        /* -q is the same rotation */
        quat_to_axis_angle(quat_neg(q), &a, &t);
        assert_near(t, angle, 1e-14);
    }
}

static void axis_angle_is_accurate_near_zero_and_near_pi(void **state)
{
    (void)state;
    vec3 axis = {0.48, -0.6, 0.64}, a;
    double t;
    double angles[] = {1e-12, 1e-300, PI - 1e-12, PI};
    for (size_t i = 0; i < sizeof angles / sizeof angles[0]; i++) {
        quat_to_axis_angle(quat_from_axis_angle(axis, angles[i]), &a, &t);
        assert_near(t, angles[i], 1e-15 * angles[i] + 1e-300);
        assert_vec_near(a, axis, 1e-15);
    }
    /* acos(w) would give 2 acos(1 - 5e-25) = 0 here; atan2 keeps the 1e-12 */
    quat tiny = {1.0, 5e-13, 0, 0};
    quat_to_axis_angle(tiny, &a, &t);
    assert_near(t, 1e-12, 1e-27);
    assert_vec_near(a, ((vec3){1, 0, 0}), 0.0);
}

/* |v| of a vector with subnormal components, computed exactly scaled into the normal range
 * (ldexp by a power of two is exact there), independently of vec3_norm. */
static double subnormal_norm(vec3 v, vec3 *dir)
{
    vec3 u = {ldexp(v.x, 1000), ldexp(v.y, 1000), ldexp(v.z, 1000)};
    double n = sqrt(u.x * u.x + u.y * u.y + u.z * u.z);
    *dir = (vec3){u.x / n, u.y / n, u.z / n};
    return ldexp(n, -1000);
}

static void axis_angle_and_rotvec_of_subnormal_vector_parts_are_finite(void **state)
{
    (void)state;
    /* near angle 0 the vector part can be subnormal: 1/|v| overflows, yet the axis is v/|v| */
    vec3 vs[] = {{1e-310, 0, 0},      {0, -4.9e-324, 0},
                 {3e-320, 4e-320, 0}, {1e-310, -1e-310, 1e-310},
                 {0, 0, 2.2e-308},    {-1e-315, 5e-324, 0}};
    double ws[] = {1.0, -1.0, 0.5, 1e-140}; /* angles stay above the smallest subnormal */
    for (size_t i = 0; i < sizeof vs / sizeof vs[0]; i++) {
        for (size_t j = 0; j < sizeof ws / sizeof ws[0]; j++) {
            quat q = {ws[j], vs[i].x, vs[i].y, vs[i].z};
            vec3 dir, a = {7, 7, 7};
            double t = 7;
            /* the w >= 0 form: -q for w < 0, so the axis flips with it */
            double sign = ws[j] < 0 ? -1.0 : 1.0;
            double angle = 2.0 * subnormal_norm(vs[i], &dir) / fabs(ws[j]);
            quat_to_axis_angle(q, &a, &t);
            assert_true(isfinite(a.x) && isfinite(a.y) && isfinite(a.z));
            assert_near(vec3_norm(a), 1.0, 4e-16);
            assert_vec_near(a, vec3_scale(dir, sign), 1e-15);
            assert_near(t, angle, 1e-15 * angle);
            vec3 r = quat_to_rotvec(q);
            assert_true(isfinite(r.x) && isfinite(r.y) && isfinite(r.z));
            assert_vec_near(r, vec3_scale(dir, sign * angle), 1e-15 * angle + 1e-323);
        }
    }
    /* when the angle itself underflows to 0, the documented axis for angle 0: +X */
    vec3 a;
    double t = 7;
    quat_to_axis_angle((quat){1e300, 0, 4.9e-324, 0}, &a, &t);
    assert_near(t, 0.0, 0.0);
    assert_vec_near(a, ((vec3){1, 0, 0}), 0.0);
    assert_vec_near(quat_to_rotvec((quat){1e300, 0, 4.9e-324, 0}), ((vec3){0, 0, 0}), 0.0);
}

static void axis_angle_degenerate_inputs_give_identity_and_plus_x(void **state)
{
    (void)state;
    vec3 bad_axes[] = {{0, 0, 0}, {NAN, 0, 0}, {0, INFINITY, 0}};
    for (size_t i = 0; i < sizeof bad_axes / sizeof bad_axes[0]; i++) {
        assert_identity(quat_from_axis_angle(bad_axes[i], 1.0));
    }
    assert_identity(quat_from_axis_angle((vec3){1, 0, 0}, NAN));
    assert_identity(quat_from_axis_angle((vec3){1, 0, 0}, INFINITY));
    for (int i = 0; i < N_DEGENERATE_QUAT + 1; i++) {
        quat q = i < N_DEGENERATE_QUAT ? degenerate_quat(i) : quat_identity();
        vec3 a = {7, 7, 7};
        double t = 7;
        quat_to_axis_angle(q, &a, &t);
        assert_vec_near(a, ((vec3){1, 0, 0}), 0.0);
        assert_near(t, 0.0, 0.0);
    }
    /* either output may be NULL */
    double t = 0;
    vec3 a;
    quat_to_axis_angle(quat_from_axis_angle((vec3){0, 1, 0}, 1.0), NULL, &t);
    assert_near(t, 1.0, 1e-15);
    quat_to_axis_angle(quat_from_axis_angle((vec3){0, 1, 0}, 1.0), &a, NULL);
    assert_vec_near(a, ((vec3){0, 1, 0}), 1e-15);
    quat_to_axis_angle(quat_identity(), NULL, NULL);
}

static void rotvec_round_trip_keeps_the_norm_in_zero_to_pi(void **state)
{
    (void)state;
    uint64_t s = 13;
    for (int n = 0; n < N_RANDOM; n++) {
        vec3 dir = rnd_dir(&s);
        double mag = n % 10 == 0 ? rnd_range(&s, 0.0, 2e-4) : rnd_range(&s, 0.0, PI - 1e-6);
        vec3 r = vec3_scale(dir, mag);
        quat q = quat_from_rotvec(r);
        assert_near(quat_norm(q), 1.0, 1e-15);
        assert_quat_near(q, quat_from_axis_angle(dir, mag), 1e-15);
        assert_vec_near(quat_to_rotvec(q), r, 1e-14);
        assert_vec_near(quat_to_rotvec(quat_neg(q)), r, 1e-14);
        assert_vec_near(quat_to_rotvec(quat_scale(q, 5.0)), r, 1e-14); /* need not be unit */
        /* beyond pi the logarithm wraps to the shorter way round */
        vec3 back = quat_to_rotvec(quat_from_rotvec(vec3_scale(dir, 2 * PI - mag)));
        assert_vec_near(back, vec3_scale(dir, -mag), 1e-13);
    }
    vec3 r = quat_to_rotvec(quat_from_axis_angle((vec3){0, 0, 1}, PI)); /* exactly pi */
    assert_near(vec3_norm(r), PI, 1e-15);
    assert_near(fabs(r.z), PI, 1e-15);
}

static void rotvec_series_branch_meets_the_direct_formula(void **state)
{
    (void)state;
    /* just below and above the switch to the Taylor series the results agree */
    vec3 dir = {0.6, 0.0, -0.8};
    double mags[] = {0.99e-4, 1e-4, 1.01e-4, 1e-9, 1e-200, 0.0};
    for (size_t i = 0; i < sizeof mags / sizeof mags[0]; i++) {
        quat q = quat_from_rotvec(vec3_scale(dir, mags[i]));
        double h = 0.5 * mags[i];
        assert_near(q.w, cos(h), 1e-17);
        assert_near(q.x, 0.6 * sin(h), 4e-16 * h + 1e-320);
        assert_near(q.z, -0.8 * sin(h), 4e-16 * h + 1e-320);
    }
    assert_identity(quat_from_rotvec((vec3){0, 0, 0}));
    assert_identity(quat_from_rotvec((vec3){NAN, 0, 0}));
    assert_identity(quat_from_rotvec((vec3){0, -INFINITY, 0}));
    for (int i = 0; i < N_DEGENERATE_QUAT; i++) {
        assert_vec_near(quat_to_rotvec(degenerate_quat(i)), ((vec3){0, 0, 0}), 0.0);
    }
}

/* ---- exp and log ---- */

static void exp_and_log_invert_each_other(void **state)
{
    (void)state;
    uint64_t s = 14;
    for (int n = 0; n < N_RANDOM; n++) {
        /* any non-zero quaternion: exp(log q) = q */
        quat q = quat_scale(rnd_quat(&s), rnd_range(&s, 0.01, 50.0));
        quat back = quat_exp(quat_log(q));
        assert_quat_near(back, q, 1e-13 * quat_norm(q));
        /* log(exp p) = p while the vector part is shorter than pi */
        vec3 v = vec3_scale(rnd_dir(&s), rnd_range(&s, 0.0, PI - 1e-3));
        quat p = {rnd_range(&s, -5.0, 5.0), v.x, v.y, v.z};
        assert_quat_near(quat_log(quat_exp(p)), p, 1e-13);
    }
}

static void exp_of_a_pure_quaternion_is_the_rotation_by_twice_its_length(void **state)
{
    (void)state;
    uint64_t s = 15;
    for (int n = 0; n < N_RANDOM; n++) {
        vec3 r = rnd_vec(&s, 3.0);
        quat half = {0.0, r.x / 2, r.y / 2, r.z / 2};
        assert_quat_near(quat_exp(half), quat_from_rotvec(r), 1e-15);
        quat l = quat_log(quat_from_rotvec(r)); /* log of a unit quaternion is pure */
        assert_near(l.w, 0.0, 1e-15);
    }
    assert_quat_near(quat_exp((quat){0, PI / 2, 0, 0}), ((quat){0, 1, 0, 0}), 1e-16);
    assert_quat_near(quat_exp((quat){1, 1e-9, 0, 0}),
                     ((quat){exp(1) * cos(1e-9), exp(1) * 1e-9, 0, 0}), 1e-15);
}

static void exp_and_log_handle_zero_vector_parts_and_bad_input(void **state)
{
    (void)state;
    assert_quat_near(quat_exp((quat){2, 0, 0, 0}), ((quat){exp(2), 0, 0, 0}), 1e-15);
    assert_quat_exact(quat_exp(Q_ZERO), quat_identity());
    assert_quat_near(quat_log((quat){3, 0, 0, 0}), ((quat){log(3), 0, 0, 0}), 1e-16);
    assert_quat_near(quat_log((quat){-3, 0, 0, 0}), ((quat){log(3), PI, 0, 0}), 1e-15);
    assert_quat_near(quat_exp(quat_log((quat){-3, 0, 0, 0})), ((quat){-3, 0, 0, 0}), 1e-15);
    quat l0 = quat_log(Q_ZERO);
    assert_true(isinf(l0.w) && l0.w < 0 && l0.x == 0 && l0.y == 0 && l0.z == 0);
    assert_quat_exact(quat_exp(l0), Q_ZERO); /* e^-Inf = 0: the round trip holds */
    assert_quat_exact(quat_exp((quat){-INFINITY, 1, 2, 3}), Q_ZERO);
    /* overflow follows exp(); zero components stay zero instead of becoming Inf * 0 = NaN */
    quat big = quat_exp((quat){800, 0, 0, 0});
    assert_true(isinf(big.w) && big.x == 0 && big.y == 0 && big.z == 0);
    /* a tiny but non-zero quaternion still has a logarithm */
    quat t = quat_log((quat){1e-300, 1e-300, 0, 0});
    assert_near(t.w, log(sqrt(2.0) * 1e-300), 1e-12);
    assert_near(t.x, PI / 4, 1e-15);
    /* a subnormal vector part with w <= 0: the angle is not small, so angle/|v| would overflow */
    quat sub[] = {{-1, 1e-310, 0, 0}, {0, 1e-310, 0, 0}, {-2, 0, -4.9e-324, 0}};
    quat sub_log[] = {{0, PI, 0, 0}, {log(1e-310), PI / 2, 0, 0}, {log(2), 0, -PI, 0}};
    for (size_t i = 0; i < sizeof sub / sizeof sub[0]; i++) {
        quat g = quat_log(sub[i]);
        assert_true(quat_is_finite(g));
        assert_quat_near(g, sub_log[i], 1e-15 * fabs(sub_log[i].w) + 4e-16);
        /* relative, plus a few ulps of the subnormal |q| = 1e-310 */
        assert_quat_near(quat_exp(g), sub[i], 1e-15 * quat_norm(sub[i]) + 2e-323);
    }
    quat bad[] = {{NAN, 0, 0, 0}, {0, INFINITY, 0, 0}, {-INFINITY, NAN, 0, 0}, {INFINITY, 0, 0, 0}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        quat e = quat_exp(bad[i]), g = quat_log(bad[i]);
        assert_true(isnan(e.w) && isnan(e.x) && isnan(e.y) && isnan(e.z));
        assert_true(isnan(g.w) && isnan(g.x) && isnan(g.y) && isnan(g.z));
    }
}

/* ---- from_to, look_rotation, integrate ---- */

static void from_to_takes_the_shortest_rotation_between_directions(void **state)
{
    (void)state;
    uint64_t s = 16;
    for (int n = 0; n < N_RANDOM; n++) {
        vec3 f = rnd_dir(&s), t = rnd_dir(&s);
        quat q = quat_from_to(vec3_scale(f, rnd_range(&s, 0.1, 10)),
                              vec3_scale(t, rnd_range(&s, 0.1, 10)));
        assert_near(quat_norm(q), 1.0, 1e-15);
        assert_vec_near(quat_rotate(q, f), t, 4e-15);
        vec3 axis;
        double angle;
        quat_to_axis_angle(q, &axis, &angle);
        /* shortest: the angle between the directions, about an axis perpendicular to both */
        assert_near(angle, atan2(vec3_norm(vec3_cross(f, t)), vec3_dot(f, t)), 1e-14);
        assert_near(vec3_dot(axis, f), 0.0, 1e-14);
        assert_near(vec3_dot(axis, t), 0.0, 1e-14);
    }
}

static void from_to_handles_parallel_and_antiparallel_directions(void **state)
{
    (void)state;
    uint64_t s = 17;
    vec3 basis[] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {-1, 0, 0}, {0, 0, -2}, {1, 1, 1}};
    for (size_t i = 0; i < sizeof basis / sizeof basis[0]; i++) {
        vec3 f = basis[i], fn;
        vec3_normalize(f, &fn);
        assert_quat_near(quat_from_to(f, vec3_scale(f, 3.0)), quat_identity(), 1e-16);
        quat q = quat_from_to(f, vec3_scale(f, -0.5));
        assert_near(q.w, 0.0, 0.0); /* a half turn */
        assert_near(vec3_dot((vec3){q.x, q.y, q.z}, fn), 0.0, 1e-16);
        assert_vec_near(quat_rotate(q, fn), vec3_scale(fn, -1.0), 1e-15);
    }
    for (int n = 0; n < N_RANDOM; n++) {
        vec3 f = rnd_dir(&s);
        quat q = quat_from_to(f, vec3_scale(f, -1.0));
        assert_vec_near(quat_rotate(q, f), vec3_scale(f, -1.0), 4e-15);
        assert_near(quat_angle(q, quat_identity()), PI, 1e-15);
        /* nearly antiparallel: still accurate (no cancellation in 1 + f.t) */
        vec3 t = vec3_add(vec3_scale(f, -1.0), vec3_scale(vec3_cross(f, rnd_dir(&s)), 1e-9));
        vec3 tn;
        vec3_normalize(t, &tn);
        assert_vec_near(quat_rotate(quat_from_to(f, t), f), tn, 4e-15);
    }
    /* antiparallel but for a subnormal component: sin(angle) = 1e-310, whose reciprocal
     * overflows, must not be divided by; the result is a half turn about f x t = +Z */
    quat q = quat_from_to((vec3){1, 0, 0}, (vec3){-1, 1e-310, 0});
    assert_true(quat_is_finite(q));
    assert_near(quat_norm(q), 1.0, 1e-16);
    assert_quat_near(q, ((quat){0, 0, 0, 1}), 1e-16);
    q = quat_from_to((vec3){0, 0, 1}, (vec3){4.9e-324, 0, -1}); /* look_rotation's fall-back */
    assert_true(quat_is_finite(q));
    assert_quat_near(q, ((quat){0, 0, 1, 0}), 1e-16);
}

static void from_to_of_degenerate_directions_is_the_identity(void **state)
{
    (void)state;
    vec3 bad[] = {{0, 0, 0}, {NAN, 0, 0}, {0, 0, INFINITY}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_identity(quat_from_to(bad[i], (vec3){1, 0, 0}));
        assert_identity(quat_from_to((vec3){1, 0, 0}, bad[i]));
    }
    /* tiny but non-zero vectors are still directions */
    quat q = quat_from_to((vec3){1e-300, 0, 0}, (vec3){0, 1e-300, 0});
    assert_vec_near(quat_rotate(q, (vec3){1, 0, 0}), ((vec3){0, 1, 0}), 1e-15);
}

/* A component of random sign and magnitude 10^k, k uniform in [-320, 308] (subnormal to near
 * DBL_MAX), or exactly 0 one time in eight. */
static double rnd_extreme(uint64_t *s)
{
    if (rnd_unit(s) < 0.125) {
        return 0.0;
    }
    double m = pow(10.0, rnd_range(s, -320.0, 308.0));
    return rnd_unit(s) < 0.5 ? -m : m;
}

static vec3 rnd_extreme_vec(uint64_t *s)
{
    return (vec3){rnd_extreme(s), rnd_extreme(s), rnd_extreme(s)};
}

/* to is one of: unrelated; -from or +from (with its magnitude changed) off by a subnormal to
 * 1e-300 in one component, the cases where sin(angle) is too small to divide by. */
static vec3 rnd_extreme_partner(uint64_t *s, vec3 from, int kind)
{
    vec3 fn;
    if (kind == 0 || !vec3_normalize(from, &fn)) {
        return rnd_extreme_vec(s);
    }
    vec3 t = vec3_scale(fn, kind == 1 ? -1.0 : 1.0);
    double tiny = pow(10.0, rnd_range(s, -323.0, -300.0));
    double *c[] = {&t.x, &t.y, &t.z};
    *c[(int)(3.0 * rnd_unit(s))] += rnd_unit(s) < 0.5 ? -tiny : tiny;
    return vec3_scale(t, pow(10.0, rnd_range(s, -300.0, 300.0)));
}

static void from_to_and_look_rotation_stay_unit_at_extreme_magnitudes(void **state)
{
    (void)state;
    uint64_t s = 22;
    for (int n = 0; n < 3 * N_RANDOM; n++) {
        vec3 f = rnd_extreme_vec(&s);
        vec3 t = rnd_extreme_partner(&s, f, n % 3), fn, tn;
        quat q = quat_from_to(f, t);
        assert_true(quat_is_finite(q));
        assert_near(quat_norm(q), 1.0, 4e-16);
        if (vec3_normalize(f, &fn) && vec3_normalize(t, &tn)) {
            assert_vec_near(quat_rotate(q, fn), tn, 4e-15);
        }
        /* forward f with up t (nearly parallel in two cases of three), and with an unrelated up */
        vec3 ups[] = {t, rnd_extreme_vec(&s)};
        for (size_t i = 0; i < sizeof ups / sizeof ups[0]; i++) {
            quat l = quat_look_rotation(f, ups[i]);
            assert_true(quat_is_finite(l));
            assert_near(quat_norm(l), 1.0, 4e-16);
            assert_true(l.w >= 0.0);
            if (vec3_normalize(f, &fn)) {
                assert_vec_near(quat_rotate(l, (vec3){0, 0, 1}), fn, 1e-14);
            }
        }
    }
}

static void look_rotation_points_z_forward_and_y_up(void **state)
{
    (void)state;
    uint64_t s = 18;
    for (int n = 0; n < N_RANDOM; n++) {
        vec3 f = rnd_dir(&s), u = rnd_dir(&s);
        quat q = quat_look_rotation(vec3_scale(f, rnd_range(&s, 0.1, 10)), u);
        assert_true(q.w >= 0.0);
        assert_near(quat_norm(q), 1.0, 1e-15);
        assert_vec_near(quat_rotate(q, (vec3){0, 0, 1}), f, 1e-14);
        /* local +Y is up with its forward component removed: as close to up as possible */
        vec3 y_expect;
        vec3_normalize(vec3_sub(u, vec3_scale(f, vec3_dot(u, f))), &y_expect);
        assert_vec_near(quat_rotate(q, (vec3){0, 1, 0}), y_expect, 1e-13);
        vec3 x_expect;
        vec3_normalize(vec3_cross(u, f), &x_expect);
        assert_vec_near(quat_rotate(q, (vec3){1, 0, 0}), x_expect, 1e-13);
    }
    /* looking along +Z with +Y up is the identity; along -Z is a half turn about Y */
    assert_quat_near(quat_look_rotation((vec3){0, 0, 1}, (vec3){0, 1, 0}), quat_identity(), 0.0);
    assert_quat_near(quat_look_rotation((vec3){0, 0, -1}, (vec3){0, 1, 0}), ((quat){0, 0, 1, 0}),
                     1e-16);
}

static void look_rotation_falls_back_when_up_is_parallel_or_missing(void **state)
{
    (void)state;
    uint64_t s = 19;
    for (int n = 0; n < 1000; n++) {
        vec3 f = rnd_dir(&s);
        quat expect = quat_canonical(quat_from_to((vec3){0, 0, 1}, f));
        vec3 ups[] = {f, vec3_scale(f, -3.0), {0, 0, 0}, {NAN, 1, 0}, {INFINITY, 0, 0}};
        for (size_t i = 0; i < sizeof ups / sizeof ups[0]; i++) {
            quat q = quat_look_rotation(f, ups[i]);
            assert_quat_near(q, expect, 1e-15);
            /* as from_to's own tests: 1.55e-15 is the worst over 10^6 random directions */
            assert_vec_near(quat_rotate(q, (vec3){0, 0, 1}), f, 4e-15);
        }
        /* up 1e-9 rad off forward is not parallel: local +Y follows it, orthonormal frame */
        vec3 p = vec3_cross(f, rnd_dir(&s)), pn;
        vec3_normalize(p, &pn);
        quat q = quat_look_rotation(f, vec3_add(f, vec3_scale(pn, 1e-9)));
        assert_vec_near(quat_rotate(q, (vec3){0, 0, 1}), f, 1e-14);
        assert_vec_near(quat_rotate(q, (vec3){0, 1, 0}), pn, 1e-6);
    }
    vec3 bad[] = {{0, 0, 0}, {NAN, 0, 1}, {0, -INFINITY, 0}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_identity(quat_look_rotation(bad[i], (vec3){0, 1, 0}));
    }
}

static void integrate_takes_an_exact_step_in_the_world_frame(void **state)
{
    (void)state;
    uint64_t s = 20;
    for (int n = 0; n < 1000; n++) {
        quat q = rnd_quat(&s);
        vec3 w = rnd_vec(&s, 5.0); /* rad/s */
        double dt = rnd_range(&s, 0.0, 0.1);
        quat step = quat_integrate(q, w, dt);
        assert_quat_near(step, quat_mul(quat_from_rotvec(vec3_scale(w, dt)), q), 1e-15);
        /* constant omega: 100 steps are one step of 100 dt (exact, not first order) */
        quat p = q;
        for (int k = 0; k < 100; k++) {
            p = quat_integrate(p, w, dt / 100);
        }
        assert_near(quat_angle(p, step), 0.0, 1e-13);
    }
    /* world frame: spinning about world Z moves the body's forward about world Z */
    quat q = quat_from_axis_angle((vec3){1, 0, 0}, PI / 2); /* body +Z now points at world -Y */
    quat r = quat_integrate(q, (vec3){0, 0, PI}, 0.5);      /* quarter turn about world Z */
    assert_vec_near(quat_rotate(r, (vec3){0, 0, 1}), ((vec3){1, 0, 0}), 1e-15);
}

static void integrate_of_degenerate_input_is_documented(void **state)
{
    (void)state;
    quat q = quat_from_axis_angle((vec3){1, 2, 3}, 0.7);
    assert_quat_near(quat_integrate(q, (vec3){1, 2, 3}, 0.0), q, 1e-16);
    assert_quat_near(quat_integrate(quat_scale(q, 4.0), (vec3){0, 0, 0}, 1.0), q, 1e-16);
    assert_quat_near(quat_integrate(q, (vec3){NAN, 0, 0}, 0.1), q, 1e-16);
    assert_quat_near(quat_integrate(q, (vec3){1, 0, 0}, INFINITY), q, 1e-16);
    assert_quat_near(quat_integrate(q, (vec3){1e300, 0, 0}, 1e300), q, 1e-16); /* overflow */
    for (int i = 0; i < N_DEGENERATE_QUAT; i++) {
        assert_identity(quat_integrate(degenerate_quat(i), (vec3){1, 0, 0}, 0.1));
    }
}

static void norm_stays_unit_after_a_million_renormalized_compositions(void **state)
{
    (void)state;
    uint64_t s = 21;
    quat deltas[64];
    for (int i = 0; i < 64; i++) {
        deltas[i] = quat_from_rotvec(rnd_vec(&s, 0.05));
    }
    quat q = rnd_quat(&s);
    double worst = 0.0;
    for (int n = 0; n < 1000000; n++) {
        assert_true(quat_normalize(quat_mul(q, deltas[n & 63]), &q));
        double err = fabs(quat_norm(q) - 1.0);
        worst = err > worst ? err : worst;
    }
    assert_near(quat_norm(q), 1.0, 1e-12);
    assert_true(worst <= 1e-12);
    print_message("worst |norm - 1| over 10^6 renormalized compositions: %.3g\n", worst);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(identity_is_the_neutral_element_of_mul),
        cmocka_unit_test(hamilton_product_follows_ij_equals_k),
        cmocka_unit_test(mul_rotates_by_b_first_then_by_a),
        cmocka_unit_test(mul_is_associative),
        cmocka_unit_test(q_and_minus_q_rotate_alike),
        cmocka_unit_test(conj_and_inverse_undo_the_rotation),
        cmocka_unit_test(inverse_of_degenerate_input_is_the_identity),
        cmocka_unit_test(dot_and_norm_are_the_euclidean_ones),
        cmocka_unit_test(normalize_gives_a_unit_quaternion_of_the_same_direction),
        cmocka_unit_test(normalize_rejects_zero_tiny_and_non_finite_with_the_identity),
        cmocka_unit_test(component_wise_helpers_do_plain_arithmetic),
        cmocka_unit_test(canonical_makes_w_non_negative_and_q_minus_q_identical),
        cmocka_unit_test(vec3_helpers_are_right_handed_and_overflow_free),
        cmocka_unit_test(rotate_matches_the_matrix_and_the_full_product),
        cmocka_unit_test(mat3_mul_vec_is_row_major_on_column_vectors),
        cmocka_unit_test(to_mat3_is_a_proper_rotation_even_for_non_unit_q),
        cmocka_unit_test(to_mat3_of_degenerate_input_is_the_identity_matrix),
        cmocka_unit_test(to_mat4_embeds_the_rotation_without_translation),
        cmocka_unit_test(mat3_round_trip_gives_back_the_rotation),
        cmocka_unit_test(from_mat3_is_accurate_on_every_shepperd_pivot),
        cmocka_unit_test(from_mat3_of_non_finite_input_is_the_identity),
        cmocka_unit_test(axis_angle_round_trip_is_canonical_in_zero_to_pi),
        cmocka_unit_test(axis_angle_is_accurate_near_zero_and_near_pi),
        cmocka_unit_test(axis_angle_and_rotvec_of_subnormal_vector_parts_are_finite),
        cmocka_unit_test(axis_angle_degenerate_inputs_give_identity_and_plus_x),
        cmocka_unit_test(rotvec_round_trip_keeps_the_norm_in_zero_to_pi),
        cmocka_unit_test(rotvec_series_branch_meets_the_direct_formula),
        cmocka_unit_test(exp_and_log_invert_each_other),
        cmocka_unit_test(exp_of_a_pure_quaternion_is_the_rotation_by_twice_its_length),
        cmocka_unit_test(exp_and_log_handle_zero_vector_parts_and_bad_input),
        cmocka_unit_test(from_to_takes_the_shortest_rotation_between_directions),
        cmocka_unit_test(from_to_handles_parallel_and_antiparallel_directions),
        cmocka_unit_test(from_to_of_degenerate_directions_is_the_identity),
        cmocka_unit_test(from_to_and_look_rotation_stay_unit_at_extreme_magnitudes),
        cmocka_unit_test(look_rotation_points_z_forward_and_y_up),
        cmocka_unit_test(look_rotation_falls_back_when_up_is_parallel_or_missing),
        cmocka_unit_test(integrate_takes_an_exact_step_in_the_world_frame),
        cmocka_unit_test(integrate_of_degenerate_input_is_documented),
        cmocka_unit_test(norm_stays_unit_after_a_million_renormalized_compositions),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
