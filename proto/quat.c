/* quat.c: the quaternion core of orientd (see quat.h for the conventions and every contract).
 *
 * Design notes:
 * - Angles come from atan2 of a sine-like and a cosine-like quantity wherever possible (axis-angle,
 *   rotation vectors, Euler angles, the angle between rotations): acos and asin lose half the
 *   digits near their ends, atan2 is accurate everywhere and needs no clamping or normalization.
 * - Norms scale by the largest component only when the plain sum of squares would overflow or
 *   underflow, so the common case (unit quaternions) costs one sqrt.
 * - Euler angles follow Bernardes and Viollet, "Quaternion to Euler angles conversion: a direct,
 *   general and computationally efficient method" (PLoS ONE, 2022), the method scipy adopted in
 *   1.11: one code path for all 24 sequences, straight from the quaternion.
 */
#include "quat.h"

#include <math.h>
#include <stddef.h>

static const double QUAT_PI_2 = QUAT_PI / 2;

/* Sums of squares within these bounds neither overflowed nor lost precision to underflow. */
static const double SUMSQ_MIN = 1e-290;
static const double SUMSQ_MAX = 1e290;

/* Below this |r| (radians) sin(|r|/2)/|r| comes from its Taylor series 1/2 - |r|^2/48: the next
 * term, |r|^4/3840, is below 1e-19 there, and there is no division by a vanishing |r|. */
static const double SERIES_MAX = 1e-4;

/* quat_look_rotation treats up as parallel to forward below this sine of the angle between. */
static const double LOOK_PARALLEL_SIN = 1e-12;

/* ---- Basic algebra ---- */

quat quat_identity(void)
{
    return (quat){1.0, 0.0, 0.0, 0.0};
}

quat quat_mul(quat a, quat b)
{
    return (quat){
        a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
        a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
        a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
        a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
    };
}

quat quat_conj(quat q)
{
    return (quat){q.w, -q.x, -q.y, -q.z};
}

double quat_dot(quat a, quat b)
{
    return a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
}

quat quat_add(quat a, quat b)
{
    return (quat){a.w + b.w, a.x + b.x, a.y + b.y, a.z + b.z};
}

quat quat_sub(quat a, quat b)
{
    return (quat){a.w - b.w, a.x - b.x, a.y - b.y, a.z - b.z};
}

quat quat_scale(quat q, double s)
{
    return (quat){s * q.w, s * q.x, s * q.y, s * q.z};
}

quat quat_neg(quat q)
{
    return (quat){-q.w, -q.x, -q.y, -q.z};
}

bool quat_is_finite(quat q)
{
    return isfinite(q.w) && isfinite(q.x) && isfinite(q.y) && isfinite(q.z);
}

static double quat_max_abs(quat q)
{
    return fmax(fmax(fabs(q.w), fabs(q.x)), fmax(fabs(q.y), fabs(q.z)));
}

/* A quaternion that stands for a direction: finite and not (numerically) zero. */
static bool quat_usable(quat q)
{
    return quat_is_finite(q) && quat_max_abs(q) >= QUAT_NORM_MIN;
}

/* q divided by its largest |component| (which must be > 0): by division, not by multiplying with
 * the reciprocal, which overflows for subnormal components. */
static quat quat_unit_max(quat q)
{
    double m = quat_max_abs(q);
    return (quat){q.w / m, q.x / m, q.y / m, q.z / m};
}

double quat_norm(quat q)
{
    double n2 = quat_dot(q, q);
    if ((n2 >= SUMSQ_MIN && n2 <= SUMSQ_MAX) || !quat_is_finite(q)) {
        return sqrt(n2); /* also Inf for Inf, NaN for NaN input */
    }
    double m = quat_max_abs(q);
    if (m == 0.0) {
        return 0.0;
    }
    quat p = quat_unit_max(q);
    return m * sqrt(quat_dot(p, p));
}

bool quat_normalize(quat q, quat *out)
{
    if (!quat_usable(q)) {
        *out = quat_identity();
        return false;
    }
    double n2 = quat_dot(q, q);
    if (n2 < SUMSQ_MIN || n2 > SUMSQ_MAX) {
        q = quat_unit_max(q); /* now the largest component is +-1 */
        n2 = quat_dot(q, q);
    }
    *out = quat_scale(q, 1.0 / sqrt(n2));
    return true;
}

quat quat_inverse(quat q)
{
    if (!quat_usable(q)) {
        return quat_identity();
    }
    double n2 = quat_dot(q, q);
    if (n2 >= SUMSQ_MIN && n2 <= SUMSQ_MAX) {
        return quat_scale(quat_conj(q), 1.0 / n2);
    }
    double m = quat_max_abs(q);
    quat p = quat_unit_max(q);
    return quat_scale(quat_conj(p), 1.0 / (quat_dot(p, p) * m));
}

quat quat_canonical(quat q)
{
    double lead = q.w;
    if (lead == 0.0) {
        lead = q.x != 0.0 ? q.x : (q.y != 0.0 ? q.y : q.z);
    }
    return lead < 0.0 ? quat_neg(q) : q;
}

/* ---- vec3 helpers ---- */

vec3 vec3_add(vec3 a, vec3 b)
{
    return (vec3){a.x + b.x, a.y + b.y, a.z + b.z};
}

vec3 vec3_sub(vec3 a, vec3 b)
{
    return (vec3){a.x - b.x, a.y - b.y, a.z - b.z};
}

vec3 vec3_scale(vec3 v, double s)
{
    return (vec3){s * v.x, s * v.y, s * v.z};
}

double vec3_dot(vec3 a, vec3 b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

vec3 vec3_cross(vec3 a, vec3 b)
{
    return (vec3){a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

static bool vec3_is_finite(vec3 v)
{
    return isfinite(v.x) && isfinite(v.y) && isfinite(v.z);
}

static double vec3_max_abs(vec3 v)
{
    return fmax(fabs(v.x), fmax(fabs(v.y), fabs(v.z)));
}

/* v divided by its largest |component| (which must be > 0), by division as in quat_unit_max. */
static vec3 vec3_unit_max(vec3 v)
{
    double m = vec3_max_abs(v);
    return (vec3){v.x / m, v.y / m, v.z / m};
}

double vec3_norm(vec3 v)
{
    double n2 = vec3_dot(v, v);
    if ((n2 >= SUMSQ_MIN && n2 <= SUMSQ_MAX) || !vec3_is_finite(v)) {
        return sqrt(n2);
    }
    double m = vec3_max_abs(v);
    if (m == 0.0) {
        return 0.0;
    }
    vec3 p = vec3_unit_max(v);
    return m * sqrt(vec3_dot(p, p));
}

bool vec3_normalize(vec3 v, vec3 *out)
{
    if (!vec3_is_finite(v) || vec3_max_abs(v) == 0.0) {
        *out = (vec3){0.0, 0.0, 0.0};
        return false;
    }
    vec3 p = vec3_unit_max(v); /* largest component +-1: no overflow, no underflow below */
    *out = vec3_scale(p, 1.0 / sqrt(vec3_dot(p, p)));
    return true;
}

static vec3 quat_vec(quat q)
{
    return (vec3){q.x, q.y, q.z};
}

static quat quat_from_parts(double w, vec3 v)
{
    return (quat){w, v.x, v.y, v.z};
}

/* ---- Rotating vectors ---- */

vec3 quat_rotate(quat q, vec3 v)
{
    vec3 u = quat_vec(q);
    vec3 t = vec3_scale(vec3_cross(u, v), 2.0);
    return vec3_add(vec3_add(v, vec3_scale(t, q.w)), vec3_cross(u, t));
}

vec3 quat_mat3_mul_vec(mat3 m, vec3 v)
{
    return (vec3){
        m.m[0][0] * v.x + m.m[0][1] * v.y + m.m[0][2] * v.z,
        m.m[1][0] * v.x + m.m[1][1] * v.y + m.m[1][2] * v.z,
        m.m[2][0] * v.x + m.m[2][1] * v.y + m.m[2][2] * v.z,
    };
}

/* ---- Axis-angle, rotation vector, exponential and logarithm ---- */

quat quat_from_axis_angle(vec3 axis, double angle)
{
    vec3 n;
    if (!isfinite(angle) || !vec3_normalize(axis, &n)) {
        return quat_identity();
    }
    return quat_from_parts(cos(0.5 * angle), vec3_scale(n, sin(0.5 * angle)));
}

/* The rotation angle in [0, pi] and the unit axis of a usable q, taken in its w >= 0 form. */
static double quat_axis_angle_of(quat q, vec3 *axis)
{
    if (q.w < 0.0) {
        q = quat_neg(q);
    }
    vec3 v = quat_vec(q);
    double angle = 2.0 * atan2(vec3_norm(v), q.w);
    /* The axis by normalizing, never as v * (1/|v|): near angle 0 |v| can be subnormal and its
     * reciprocal overflows. An angle that underflowed to 0 gets the documented axis +X. */
    if (!(angle > 0.0) || !vec3_normalize(v, axis)) {
        *axis = (vec3){1.0, 0.0, 0.0};
        return 0.0;
    }
    return angle;
}

void quat_to_axis_angle(quat q, vec3 *axis, double *angle)
{
    vec3 n = {1.0, 0.0, 0.0};
    double a = 0.0;
    if (quat_usable(q)) {
        a = quat_axis_angle_of(q, &n);
    }
    if (axis != NULL) {
        *axis = n;
    }
    if (angle != NULL) {
        *angle = a;
    }
}

quat quat_from_rotvec(vec3 r)
{
    double theta = vec3_norm(r);
    if (!isfinite(theta)) {
        return quat_identity();
    }
    double k = theta < SERIES_MAX ? 0.5 - theta * theta / 48.0 : sin(0.5 * theta) / theta;
    return quat_from_parts(cos(0.5 * theta), vec3_scale(r, k));
}

vec3 quat_to_rotvec(quat q)
{
    if (!quat_usable(q)) {
        return (vec3){0.0, 0.0, 0.0};
    }
    vec3 axis;
    double angle = quat_axis_angle_of(q, &axis);
    return vec3_scale(axis, angle);
}

static quat quat_all_nan(void)
{
    double nan = (double)NAN;
    return (quat){nan, nan, nan, nan};
}

/* s * c, except that a zero c stays zero even when s overflowed to Inf. */
static double scale_keep_zero(double s, double c)
{
    return c == 0.0 ? 0.0 : s * c;
}

quat quat_exp(quat q)
{
    if (!quat_is_finite(q)) {
        bool log_of_zero =
            q.w == -(double)INFINITY && isfinite(q.x) && isfinite(q.y) && isfinite(q.z);
        return log_of_zero ? (quat){0.0, 0.0, 0.0, 0.0} : quat_all_nan();
    }
    vec3 v = quat_vec(q);
    double s = vec3_norm(v);
    double sinc = s < SERIES_MAX ? 1.0 - s * s / 6.0 : sin(s) / s;
    double e = exp(q.w);
    double k = e * sinc;
    return (quat){scale_keep_zero(e, cos(s)), scale_keep_zero(k, v.x), scale_keep_zero(k, v.y),
                  scale_keep_zero(k, v.z)};
}

quat quat_log(quat q)
{
    if (!quat_is_finite(q)) {
        return quat_all_nan();
    }
    double n = quat_norm(q);
    if (n == 0.0) {
        return (quat){-(double)INFINITY, 0.0, 0.0, 0.0};
    }
    vec3 v = quat_vec(q), axis;
    if (!vec3_normalize(v, &axis)) {
        return (quat){log(n), q.w < 0.0 ? QUAT_PI : 0.0, 0.0, 0.0};
    }
    /* The angle times the unit axis, never v * (angle/|v|): for a subnormal |v| and w <= 0 the
     * angle is not small and the quotient overflows. */
    return quat_from_parts(log(n), vec3_scale(axis, atan2(vec3_norm(v), q.w)));
}

/* ---- Matrices ---- */

static bool mat3_is_finite(const mat3 *m)
{
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++) {
            if (!isfinite(m->m[r][c])) {
                return false;
            }
        }
    }
    return true;
}

quat quat_from_mat3(mat3 mat)
{
    if (!mat3_is_finite(&mat)) {
        return quat_identity();
    }
    double(*m)[3] = mat.m;
    double trace = m[0][0] + m[1][1] + m[2][2];
    quat q;
    /* The pivot (4 times the square of the largest component) is at least 1, see Shepperd 1978:
     * dividing by it never amplifies rounding. */
    if (trace >= m[0][0] && trace >= m[1][1] && trace >= m[2][2]) {
        double r = sqrt(1.0 + trace);
        double f = 0.5 / r;
        q = (quat){0.5 * r, (m[2][1] - m[1][2]) * f, (m[0][2] - m[2][0]) * f,
                   (m[1][0] - m[0][1]) * f};
    } else if (m[0][0] >= m[1][1] && m[0][0] >= m[2][2]) {
        double r = sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]);
        double f = 0.5 / r;
        q = (quat){(m[2][1] - m[1][2]) * f, 0.5 * r, (m[0][1] + m[1][0]) * f,
                   (m[0][2] + m[2][0]) * f};
    } else if (m[1][1] >= m[2][2]) {
        double r = sqrt(1.0 - m[0][0] + m[1][1] - m[2][2]);
        double f = 0.5 / r;
        q = (quat){(m[0][2] - m[2][0]) * f, (m[0][1] + m[1][0]) * f, 0.5 * r,
                   (m[1][2] + m[2][1]) * f};
    } else {
        double r = sqrt(1.0 - m[0][0] - m[1][1] + m[2][2]);
        double f = 0.5 / r;
        q = (quat){(m[1][0] - m[0][1]) * f, (m[0][2] + m[2][0]) * f, (m[1][2] + m[2][1]) * f,
                   0.5 * r};
    }
    quat out;
    quat_normalize(q, &out); /* cannot fail for finite input: the pivot component is >= 1/2 */
    return quat_canonical(out);
}

mat3 quat_to_mat3(quat q)
{
    mat3 r = {{{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}}};
    if (!quat_usable(q)) {
        return r;
    }
    double n2 = quat_dot(q, q);
    if (n2 < SUMSQ_MIN || n2 > SUMSQ_MAX) {
        quat_normalize(q, &q);
        n2 = quat_dot(q, q);
    }
    double s = 2.0 / n2; /* 2/|q|^2: the rotation of q's normalized form */
    double xx = q.x * q.x, yy = q.y * q.y, zz = q.z * q.z;
    double xy = q.x * q.y, xz = q.x * q.z, yz = q.y * q.z;
    double wx = q.w * q.x, wy = q.w * q.y, wz = q.w * q.z;
    r.m[0][0] = 1.0 - s * (yy + zz);
    r.m[0][1] = s * (xy - wz);
    r.m[0][2] = s * (xz + wy);
    r.m[1][0] = s * (xy + wz);
    r.m[1][1] = 1.0 - s * (xx + zz);
    r.m[1][2] = s * (yz - wx);
    r.m[2][0] = s * (xz - wy);
    r.m[2][1] = s * (yz + wx);
    r.m[2][2] = 1.0 - s * (xx + yy);
    return r;
}

mat4 quat_to_mat4(quat q)
{
    mat3 r = quat_to_mat3(q);
    mat4 m = {{{0.0}}};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            m.m[i][j] = r.m[i][j];
        }
    }
    m.m[3][3] = 1.0;
    return m;
}

/* ---- Euler angles ---- */

/* A parsed sequence: axis indices (0 = x, 1 = y, 2 = z) in the order given, and its kind. */
typedef struct {
    int axis[3];
    bool intrinsic;
} euler_seq;

static bool euler_parse(const char *seq, euler_seq *out)
{
    if (seq == NULL) {
        return false;
    }
    bool upper = seq[0] >= 'X' && seq[0] <= 'Z';
    char base = upper ? 'X' : 'x';
    for (int i = 0; i < 3; i++) {
        if (seq[i] < base || seq[i] > base + 2) {
            return false; /* also catches a string shorter than 3 (its NUL) and mixed case */
        }
        out->axis[i] = seq[i] - base;
    }
    if (seq[3] != '\0' || out->axis[0] == out->axis[1] || out->axis[1] == out->axis[2]) {
        return false;
    }
    out->intrinsic = upper;
    return true;
}

bool quat_euler_seq_valid(const char *seq)
{
    euler_seq s;
    return euler_parse(seq, &s);
}

static quat quat_elementary(int axis, double angle)
{
    double c[3] = {0.0, 0.0, 0.0};
    c[axis] = sin(0.5 * angle);
    return (quat){cos(0.5 * angle), c[0], c[1], c[2]};
}

bool quat_from_euler(const char *seq, vec3 angles, quat *out)
{
    euler_seq s;
    bool ok = out != NULL && euler_parse(seq, &s) && vec3_is_finite(angles);
    if (!ok) {
        if (out != NULL) {
            *out = quat_identity();
        }
        return false;
    }
    quat e0 = quat_elementary(s.axis[0], angles.x);
    quat e1 = quat_elementary(s.axis[1], angles.y);
    quat e2 = quat_elementary(s.axis[2], angles.z);
    /* Intrinsic: each rotation about the axes as already rotated, i.e. applied on the right. */
    *out = s.intrinsic ? quat_mul(quat_mul(e0, e1), e2) : quat_mul(e2, quat_mul(e1, e0));
    return true;
}

static double quat_component(quat q, int axis)
{
    return axis == 0 ? q.x : (axis == 1 ? q.y : q.z);
}

/* Into (-pi, pi] from (-2pi, 2pi]. */
static double wrap_angle(double a)
{
    if (a <= -QUAT_PI) {
        return a + 2.0 * QUAT_PI;
    }
    if (a > QUAT_PI) {
        return a - 2.0 * QUAT_PI;
    }
    return a;
}

/* Extrinsic angles (t[0] about i first, t[1] about j, t[2] about k last) of q, Bernardes and
 * Viollet's method. At gimbal lock only the sum or difference of the outer angles is defined; the
 * one named by zero_first (t[0], else t[2]) is set to 0. Returns whether it was gimbal lock. */
static bool euler_extrinsic(quat q, int i, int j, int k, bool zero_first, double t[3])
{
    bool proper = i == k;
    if (proper) {
        k = 3 - i - j;
    }
    double sign = (i - j) * (j - k) * (k - i) > 0 ? 1.0 : -1.0; /* +1 even, -1 odd permutation */
    double qi = quat_component(q, i), qj = quat_component(q, j), qk = quat_component(q, k) * sign;
    double a, b, c, d;
    if (proper) {
        a = q.w, b = qi, c = qj, d = qk;
    } else { /* rotate the frame by pi/2 about j so the Tait-Bryan case becomes a proper one */
        a = q.w - qj, b = qi + qk, c = qj + q.w, d = qk - qi;
    }
    t[1] = 2.0 * atan2(hypot(c, d), hypot(a, b));
    double half_sum = atan2(b, a);
    double half_diff = atan2(d, c);
    bool lock_zero = t[1] <= QUAT_GIMBAL_EPS;
    bool lock_pi = t[1] >= QUAT_PI - QUAT_GIMBAL_EPS;
    if (!lock_zero && !lock_pi) {
        t[0] = half_sum - half_diff;
        t[2] = half_sum + half_diff;
    } else if (lock_zero) { /* t[0] + t[2] = 2 half_sum */
        t[0] = zero_first ? 0.0 : 2.0 * half_sum;
        t[2] = zero_first ? 2.0 * half_sum : 0.0;
    } else { /* t[2] - t[0] = 2 half_diff */
        t[0] = zero_first ? 0.0 : -2.0 * half_diff;
        t[2] = zero_first ? 2.0 * half_diff : 0.0;
    }
    if (!proper) {
        t[2] *= sign;
        t[1] -= QUAT_PI_2;
    }
    t[0] = wrap_angle(t[0]);
    t[2] = wrap_angle(t[2]);
    return lock_zero || lock_pi;
}

bool quat_to_euler(const char *seq, quat q, vec3 *angles, bool *gimbal_lock)
{
    euler_seq s;
    if (gimbal_lock != NULL) {
        *gimbal_lock = false;
    }
    if (angles == NULL) {
        return false;
    }
    *angles = (vec3){0.0, 0.0, 0.0};
    if (!euler_parse(seq, &s) || !quat_usable(q)) {
        return false;
    }
    double t[3];
    bool lock;
    if (s.intrinsic) {
        /* Intrinsic ABC (a, b, c) is extrinsic cba (c, b, a); its third angle is the first there.
         */
        lock = euler_extrinsic(q, s.axis[2], s.axis[1], s.axis[0], true, t);
        *angles = (vec3){t[2], t[1], t[0]};
    } else {
        lock = euler_extrinsic(q, s.axis[0], s.axis[1], s.axis[2], false, t);
        *angles = (vec3){t[0], t[1], t[2]};
    }
    if (gimbal_lock != NULL) {
        *gimbal_lock = lock;
    }
    return true;
}

/* ---- Interpolation and distance ---- */

quat quat_lerp(quat a, quat b, double t)
{
    return quat_add(quat_scale(a, 1.0 - t), quat_scale(b, t));
}

/* Interpolation refuses what quat_normalize refuses: a zero or non-finite endpoint is not an
 * orientation, and blending it with a good one would silently return the good one. */
static bool interp_usable(quat a, quat b, double t)
{
    /* Fast path for the (unit) input of the daemon's tick: |q|^2 in [1/4, 4] is finite and has a
     * component of at least 1/4; NaN fails the comparison and takes the full check. */
    double na = quat_dot(a, a), nb = quat_dot(b, b);
    bool a_ok = (na >= 0.25 && na <= 4.0) || quat_usable(a);
    bool b_ok = (nb >= 0.25 && nb <= 4.0) || quat_usable(b);
    return a_ok && b_ok && t - t == 0.0; /* t - t is NaN for Inf and NaN t */
}

/* nlerp of checked input; slerp's tiny-angle fall-back, which has checked it already. */
static quat nlerp_checked(quat a, quat b, double t)
{
    if (quat_dot(a, b) < 0.0) {
        b = quat_neg(b);
    }
    quat out;
    /* For unit a, b on one hemisphere |blend| >= 1/sqrt(2): only a huge t (overflow) fails. */
    quat_normalize(quat_lerp(a, b, t), &out);
    return out;
}

quat quat_nlerp(quat a, quat b, double t)
{
    return interp_usable(a, b, t) ? nlerp_checked(a, b, t) : quat_identity();
}

quat quat_slerp(quat a, quat b, double t)
{
    if (!interp_usable(a, b, t)) {
        return quat_identity();
    }
    double d = quat_dot(a, b);
    if (d < 0.0) { /* the two-arcs problem: b and -b are one rotation, take the nearer */
        b = quat_neg(b);
        d = -d;
    }
    if (t == 0.0) {
        return a;
    }
    if (t == 1.0) {
        return b;
    }
    if (d > 1.0) {
        d = 1.0; /* rounding can push d past 1, outside acos's domain (d >= 0 here) */
    }
    double theta = acos(d);
    if (!(theta >= QUAT_SLERP_MIN_ANGLE)) {
        return nlerp_checked(a, b, t);
    }
    double s = sin(theta);
    quat r = quat_add(quat_scale(a, sin((1.0 - t) * theta) / s), quat_scale(b, sin(t * theta) / s));
    quat out;
    quat_normalize(r, &out);
    return out;
}

double quat_angle(quat a, quat b)
{
    /* Normalized first: atan2 does not care about scale, but the product of two non-unit inputs
     * overflows (two 1e200s) or underflows into subnormals (two 1e-150s). */
    if (!quat_normalize(a, &a) || !quat_normalize(b, &b)) {
        return (double)NAN;
    }
    quat r = quat_mul(quat_conj(a), b);
    return 2.0 * atan2(vec3_norm(quat_vec(r)), fabs(r.w));
}

bool quat_equal_rot(quat a, quat b, double eps_rad)
{
    return quat_angle(a, b) <= eps_rad; /* NaN compares false */
}

/* ---- Construction from directions, integration ---- */

quat quat_from_to(vec3 from, vec3 to)
{
    vec3 f, t;
    if (!vec3_normalize(from, &f) || !vec3_normalize(to, &t)) {
        return quat_identity();
    }
    /* The axis is f x t computed as f x (f + t): near antiparallel, f + t is exact (Sterbenz) and
     * small, so the cross product keeps full relative precision where f x t would not; the angle
     * comes from atan2, never from 1 + f.t, which cancels there. */
    vec3 c = vec3_cross(f, vec3_add(f, t));
    double sin_t = vec3_norm(c);
    double cos_t = vec3_dot(f, t);
    /* The axis by normalizing, never by dividing by sin_t: that is subnormal when from and to are
     * within ~1e-308 of (anti)parallel and its reciprocal overflows. A subnormal c also has few
     * digits in its direction; a half turn about an axis tilted by e from the plane normal to f
     * misses -f by 2e, so the axis is projected back onto that plane. */
    vec3 axis;
    if (vec3_normalize(c, &axis) &&
        vec3_normalize(vec3_sub(axis, vec3_scale(f, vec3_dot(axis, f))), &axis)) {
        double half = 0.5 * atan2(sin_t, cos_t);
        return quat_from_parts(cos(half), vec3_scale(axis, sin(half)));
    }
    if (cos_t > 0.0) {
        return quat_identity(); /* parallel */
    }
    /* Exactly antiparallel: any axis perpendicular to f works; cross f with the basis axis of its
     * smallest component, which is far from parallel to f. */
    vec3 e = {0.0, 0.0, 1.0};
    double ax = fabs(f.x), ay = fabs(f.y), az = fabs(f.z);
    if (ax <= ay && ax <= az) {
        e = (vec3){1.0, 0.0, 0.0};
    } else if (ay <= az) {
        e = (vec3){0.0, 1.0, 0.0};
    }
    vec3 p;
    vec3_normalize(vec3_cross(f, e), &p);
    return quat_from_parts(0.0, p);
}

quat quat_look_rotation(vec3 forward, vec3 up)
{
    vec3 z, u;
    if (!vec3_normalize(forward, &z)) {
        return quat_identity();
    }
    bool up_ok = vec3_normalize(up, &u);
    vec3 x = vec3_cross(u, z);
    double s = vec3_norm(x);
    if (!up_ok || !(s > LOOK_PARALLEL_SIN)) {
        return quat_canonical(quat_from_to((vec3){0.0, 0.0, 1.0}, z));
    }
    /* Gram-Schmidt against z: when up is nearly parallel to forward the cross product has few
     * correct digits in its direction, but the frame must still be orthonormal. */
    x = vec3_scale(x, 1.0 / s);
    vec3_normalize(vec3_sub(x, vec3_scale(z, vec3_dot(x, z))), &x);
    vec3 y = vec3_cross(z, x);
    mat3 m = {{{x.x, y.x, z.x}, {x.y, y.y, z.y}, {x.z, y.z, z.z}}}; /* columns: local axes */
    return quat_from_mat3(m);
}

quat quat_integrate(quat q, vec3 omega_world, double dt)
{
    quat p;
    if (!quat_normalize(q, &p)) {
        return p; /* identity */
    }
    vec3 r = vec3_scale(omega_world, dt);
    if (!vec3_is_finite(r)) {
        return p;
    }
    quat out;
    quat_normalize(quat_mul(quat_from_rotvec(r), p), &out);
    return out;
}
