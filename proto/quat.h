/* quat.h: the quaternion core of orientd: unit quaternions as orientations, and the conversions
 * between quaternions, rotation matrices, axis-angle, rotation vectors and Euler angles.
 *
 * Conventions (the same as scipy.spatial.transform.Rotation, except the storage order):
 * - Storage is scalar first: q = (w, x, y, z) = w + xi + yj + zk. scipy's as_quat() is (x, y, z,
 * w).
 * - Active rotations of column vectors in a right-handed frame: v' = q v q* = M v.
 * - quat_mul(a, b) is the Hamilton product; rotating by a*b rotates by b first, then by a
 *   (scipy: Rotation a * b). A delta in the world frame composes as delta * q, a local one q *
 * delta.
 * - Angles are in radians. q and -q are the same rotation; functions that return a canonical
 *   representative say so (w >= 0).
 *
 * Every function is pure: double precision, no allocation, no I/O, no global state, thread-safe.
 * Functions marked "assumes unit q" do no normalization (they sit on hot paths); every other
 * function accepts any quaternion and documents what it returns for zero, NaN and Inf input, where
 * "zero" includes any quaternion whose largest |component| is below QUAT_NORM_MIN.
 */
#ifndef ORIENT_QUAT_H
#define ORIENT_QUAT_H

#include <stdbool.h>

#ifdef __cplusplus
extern "C" {
#endif

/* pi, and the factor from degrees to radians: math.h defines M_PI only with XSI or GNU
 * extensions, which the strict C17 builds of orientd and its users need not ask for. */
#define QUAT_PI         3.14159265358979323846
#define QUAT_DEG_TO_RAD (QUAT_PI / 180.0)
#define QUAT_RAD_TO_DEG (180.0 / QUAT_PI)

/* A quaternion with its largest |component| below this is treated as zero by quat_normalize and
 * the functions that normalize: its direction is noise, not an orientation. */
#define QUAT_NORM_MIN 1e-150

/* quat_to_euler reports gimbal lock when the middle angle is within this many radians of its
 * singular value. Setting the third angle to 0 there moves the rotation by at most about twice
 * this, far below what any caller can see, while the flag still catches rotations built with
 * the middle angle at exactly +-pi/2 (or 0, pi) despite rounding. */
#define QUAT_GIMBAL_EPS 1e-10

/* Below this angle between its inputs (radians) quat_slerp uses normalized lerp: sin(angle) is
 * too small to divide by, and nlerp deviates from constant speed by under angle^3. */
#define QUAT_SLERP_MIN_ANGLE 1e-6

typedef struct {
    double w, x, y, z;
} quat;

typedef struct {
    double x, y, z;
} vec3;

typedef struct {
    double m[3][3]; /* row-major, acts on column vectors: v' = M v; m[row][col] */
} mat3;

typedef struct {
    double m[4][4]; /* homogeneous 4x4, rotation only: m[3][3] = 1, no translation */
} mat4;

/* ---- Basic algebra. Plain arithmetic: NaN and Inf propagate, nothing is normalized. ---- */

/* The identity rotation (1, 0, 0, 0). */
quat quat_identity(void);

/* Hamilton product a*b; rotating by a*b = rotating by b, then by a. */
quat quat_mul(quat a, quat b);

/* Conjugate (w, -x, -y, -z); the inverse rotation of a unit quaternion. */
quat quat_conj(quat q);

/* Inverse conj(q) / |q|^2, valid for any non-unit q; zero or non-finite q gives the identity. */
quat quat_inverse(quat q);

/* Four-component dot product; for unit quaternions cos(half the angle between them), signed. */
double quat_dot(quat a, quat b);

/* Euclidean norm sqrt(w^2 + x^2 + y^2 + z^2), computed without overflow or underflow. */
double quat_norm(quat q);

/* *out = q / |q| and true; false and *out = identity for zero, tiny (largest |component| below
 * QUAT_NORM_MIN) or non-finite input. out must not be NULL. */
bool quat_normalize(quat q, quat *out);

/* Component-wise sum a + b. */
quat quat_add(quat a, quat b);

/* Component-wise difference a - b. */
quat quat_sub(quat a, quat b);

/* Scalar multiple s * q. */
quat quat_scale(quat q, double s);

/* Negation -q: the same rotation, the other hemisphere. */
quat quat_neg(quat q);

/* The representative with w >= 0 (q or -q); when w == 0 the first non-zero of x, y, z is made
 * positive, so q and -q map to the same components. */
quat quat_canonical(quat q);

/* True when all four components are finite (no NaN, no Inf). */
bool quat_is_finite(quat q);

/* ---- vec3 helpers (plain arithmetic, NaN propagates) ---- */

vec3 vec3_add(vec3 a, vec3 b);     /* a + b */
vec3 vec3_sub(vec3 a, vec3 b);     /* a - b */
vec3 vec3_scale(vec3 v, double s); /* s * v */
double vec3_dot(vec3 a, vec3 b);   /* a . b */
vec3 vec3_cross(vec3 a, vec3 b);   /* a x b, right-handed */
double vec3_norm(vec3 v);          /* |v|, computed without overflow or underflow */
/* *out = v/|v| and true; false and *out = (0,0,0) if v is zero or non-finite. */
bool vec3_normalize(vec3 v, vec3 *out);

/* ---- Rotating vectors ---- */

/* q v q*, with the optimized formula v + w t + u x t, t = 2 u x v (u = (x,y,z)). Assumes unit q. */
vec3 quat_rotate(quat q, vec3 v);

/* M v for a 3x3 matrix (row-major, column vector). */
vec3 quat_mat3_mul_vec(mat3 m, vec3 v);

/* ---- Axis-angle, rotation vector, exponential and logarithm ---- */

/* Rotation by angle (radians, any real, right-hand rule) about axis; axis need not be unit.
 * Result (cos(angle/2), sin(angle/2) axis/|axis|). Zero or non-finite axis, or non-finite angle,
 * gives the identity. */
quat quat_from_axis_angle(vec3 axis, double angle);

/* Unit axis and angle in [0, pi] of q's rotation (canonical: w >= 0), angle = 2 atan2(|v|, |w|);
 * q need not be unit, v may be subnormal. Angle 0 (also one that underflows, and zero or
 * non-finite q) gives axis +X, angle 0; either pointer may be NULL. */
void quat_to_axis_angle(quat q, vec3 *axis, double *angle);

/* Exponential map: rotation by |r| radians about r/|r| (scipy from_rotvec). Zero r gives the
 * identity, non-finite r the identity. Exact and smooth near zero (series, no division). */
quat quat_from_rotvec(vec3 r);

/* Logarithm map: rotation vector r with |r| in [0, pi] (canonical: w >= 0); q need not be unit.
 * At exactly pi either of the two opposite vectors may come back. Zero/non-finite q: (0,0,0). */
vec3 quat_to_rotvec(quat q);

/* General quaternion exponential: e^w (cos|v|, sin(|v|) v/|v|) for any q; zero vector part gives
 * (e^w, 0, 0, 0). Overflows to Inf like exp() for w above ~709 (zero components stay 0); w = -Inf
 * with a finite vector part gives 0 (so exp(log 0) = 0); any other non-finite input: all NaN. */
quat quat_exp(quat q);

/* General quaternion logarithm: (ln|q|, atan2(|v|, w) v/|v|), the principal value (vector part of
 * length in [0, pi]); v may be subnormal. Zero vector part: (ln w, 0,0,0) if w > 0, (ln|w|, pi, 0,
 * 0) (axis +X) if w < 0; the zero quaternion gives (-Inf, 0, 0, 0); non-finite input: all NaN. */
quat quat_log(quat q);

/* ---- Matrices ---- */

/* Quaternion of a rotation matrix, Shepperd's method (pivot on the largest of the trace and the
 * diagonal, so no division by a small number). Result unit, w >= 0. A matrix that is not a rotation
 * gives some unit quaternion; any non-finite entry gives the identity. */
quat quat_from_mat3(mat3 m);

/* Rotation matrix of q's normalized form (scaled by 2/|q|^2, so q need not be unit); zero or
 * non-finite q gives the identity matrix. */
mat3 quat_to_mat3(quat q);

/* As quat_to_mat3, in the upper-left 3x3 of a homogeneous matrix: m[3][3] = 1, the rest 0. */
mat4 quat_to_mat4(quat q);

/* ---- Euler angles (scipy.spatial.transform.Rotation conventions) ---- */

/* True when seq is one of the 24 sequences: three letters from xyz, all upper-case (intrinsic,
 * rotating axes) or all lower-case (extrinsic, fixed axes), no two neighbours alike: Tait-Bryan
 * (XYZ XZY YXZ YZX ZXY ZYX) and proper (XYX XZX YXY YZY ZXZ ZYZ). NULL is false. */
bool quat_euler_seq_valid(const char *seq);

/* *out = the rotation of three elementary rotations, angles.x about seq[0], .y about seq[1], .z
 * about seq[2] (radians, in sequence order, NOT per axis): "XYZ" = Rx(a) Ry(b) Rz(c) and "xyz" =
 * Rz(c) Ry(b) Rx(a). Unknown seq, NULL out or non-finite angles: false (*out = identity if out). */
bool quat_from_euler(const char *seq, vec3 angles, quat *out);

/* Euler angles of q (need not be unit) in seq order: the middle angle in [-pi/2, pi/2] for
 * Tait-Bryan, [0, pi] for proper sequences, the others in (-pi, pi]. At gimbal lock (middle angle
 * within QUAT_GIMBAL_EPS of its limit) the third angle is 0, *gimbal_lock is true, and the angles
 * still give back q's rotation. Unknown seq, NULL angles, zero or non-finite q: false, angles 0.
 * gimbal_lock may be NULL. */
bool quat_to_euler(const char *seq, quat q, vec3 *angles, bool *gimbal_lock);

/* ---- Interpolation and distance ---- */

/* Plain (1-t) a + t b: no shortest arc, no normalization (t any real). */
quat quat_lerp(quat a, quat b, double t);

/* Normalized lerp along the shorter arc (b negated when dot(a, b) < 0); unit result, not constant
 * speed. Assumes unit a, b. Zero (as for quat_normalize) or non-finite a or b, or non-finite t:
 * the identity, whatever the other argument. */
quat quat_nlerp(quat a, quat b, double t);

/* Spherical linear interpolation along the shorter arc at constant angular speed, t in [0, 1]
 * (outside: extrapolation). Exactly a at t = 0 and b (negated if dot(a, b) < 0) at t = 1;
 * renormalized; nlerp below QUAT_SLERP_MIN_ANGLE. Assumes unit a, b. Zero (as for quat_normalize)
 * or non-finite a or b, or non-finite t: the identity, at every t including 0 and 1. */
quat quat_slerp(quat a, quat b, double t);

/* Rotation angle between two orientations, in [0, pi] (q and -q alike), accurate at small and large
 * angles (atan2, no acos); need not be unit: both are normalized first, so any magnitude from
 * QUAT_NORM_MIN to DBL_MAX works. Zero (as for quat_normalize) or non-finite a or b gives NaN. */
double quat_angle(quat a, quat b);

/* True when a and b are the same rotation to within eps_rad radians (q and -q alike), any
 * magnitude as for quat_angle; false if either is zero or non-finite, or eps_rad is NaN. */
bool quat_equal_rot(quat a, quat b, double eps_rad);

/* ---- Construction from directions, integration ---- */

/* Shortest rotation taking direction from to direction to (need not be unit). Parallel: identity.
 * Antiparallel: pi about an axis perpendicular to from (from x the basis axis of its smallest
 * |component|). Zero or non-finite input: identity. */
quat quat_from_to(vec3 from, vec3 to);

/* Orientation whose local +Z points along forward and local +Y as close to up as possible (local
 * +X = up x forward, normalized). If up is zero, non-finite, or within 1e-12 rad of +-forward:
 * quat_from_to(+Z, forward). Zero or non-finite forward: identity. Result w >= 0. */
quat quat_look_rotation(vec3 forward, vec3 up);

/* One exact exponential step: exp(omega_world dt / 2) * q = quat_from_rotvec(omega_world dt) * q,
 * omega_world the angular velocity in the world frame (rad/s), dt seconds; renormalized. Non-finite
 * omega_world * dt leaves q unchanged (normalized); zero or non-finite q gives the identity. */
quat quat_integrate(quat q, vec3 omega_world, double dt);

#ifdef __cplusplus
}
#endif

#endif /* ORIENT_QUAT_H */
