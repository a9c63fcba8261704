/* tests/unit/quat_testutil.h: what the quaternion tests share: the cmocka includes in the order
 * cmocka needs, seeded randomness (splitmix64, so every random test is reproducible) and
 * approximate comparisons that print both values on failure. Header-only. */
#ifndef ORIENT_QUAT_TESTUTIL_H
#define ORIENT_QUAT_TESTUTIL_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <math.h>

#include "quat.h"

static const double PI = 3.14159265358979323846;
/* Random cases per property: thousands, and still well under a second under the sanitizers. */
enum { N_RANDOM = 5000 };

/* ---- helpers: seeded randomness (splitmix64) and approximate comparison ---- */

static inline double rnd_unit(uint64_t *s) /* uniform in [0, 1) */
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return (double)((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
}

static inline double rnd_range(uint64_t *s, double lo, double hi)
{
    return lo + (hi - lo) * rnd_unit(s);
}

static inline quat rnd_quat(uint64_t *s) /* uniform random rotation (Shoemake) */
{
    double u1 = rnd_unit(s), u2 = rnd_unit(s), u3 = rnd_unit(s);
    double a = sqrt(1.0 - u1), b = sqrt(u1);
    return (quat){a * sin(2 * PI * u2), a * cos(2 * PI * u2), b * sin(2 * PI * u3),
                  b * cos(2 * PI * u3)};
}

static inline vec3 rnd_vec(uint64_t *s, double scale)
{
    return (vec3){rnd_range(s, -scale, scale), rnd_range(s, -scale, scale),
                  rnd_range(s, -scale, scale)};
}

static inline vec3 rnd_dir(uint64_t *s)
{
    vec3 v;
    do {
        v = rnd_vec(s, 1.0);
    } while (vec3_norm(v) < 0.1);
    vec3_normalize(v, &v);
    return v;
}

#define assert_near(actual, expected, tol)                                                         \
    do {                                                                                           \
        double a_ = (actual), e_ = (expected), t_ = (tol);                                         \
        if (!(fabs(a_ - e_) <= t_)) {                                                              \
            print_error("%s = %.17g, expected %.17g (tol %g)\n", #actual, a_, e_, t_);             \
            fail();                                                                                \
        }                                                                                          \
    } while (0)

#define assert_vec_near(a, b, tol)                                                                 \
    do {                                                                                           \
        vec3 va_ = (a), vb_ = (b);                                                                 \
        assert_near(va_.x, vb_.x, tol);                                                            \
        assert_near(va_.y, vb_.y, tol);                                                            \
        assert_near(va_.z, vb_.z, tol);                                                            \
    } while (0)

#define assert_quat_near(a, b, tol)                                                                \
    do {                                                                                           \
        quat qa_ = (a), qb_ = (b);                                                                 \
        assert_near(qa_.w, qb_.w, tol);                                                            \
        assert_near(qa_.x, qb_.x, tol);                                                            \
        assert_near(qa_.y, qb_.y, tol);                                                            \
        assert_near(qa_.z, qb_.z, tol);                                                            \
    } while (0)

#define assert_quat_exact(a, b)                                                                    \
    do {                                                                                           \
        quat qa_ = (a), qb_ = (b);                                                                 \
        assert_true(qa_.w == qb_.w && qa_.x == qb_.x && qa_.y == qb_.y && qa_.z == qb_.z);         \
    } while (0)

#define assert_identity(q) assert_quat_exact((q), quat_identity())

#endif /* ORIENT_QUAT_TESTUTIL_H */
