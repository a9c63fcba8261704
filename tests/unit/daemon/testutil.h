/* tests/unit/daemon/testutil.h: what the daemon state tests share: the cmocka includes in the
 * order cmocka needs, a seeded PRNG (every random test is reproducible from its seed) and
 * quaternion and socket-address helpers. Header-only: each test executable is one translation unit.
 */
#ifndef ORIENTD_TESTUTIL_H
#define ORIENTD_TESTUTIL_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <arpa/inet.h>
#include <math.h>
#include <netinet/in.h>
#include <string.h>

#include "netaddr.h"
#include "quat.h"

/* splitmix64: tiny, fast, and a fixed seed gives the same sequence on every machine. */
struct rng {
    uint64_t s;
};

static inline uint64_t rng_next(struct rng *r)
{
    uint64_t z = (r->s += UINT64_C(0x9E3779B97F4A7C15));
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

/* Uniform in [0, 1). */
static inline double rng_unit(struct rng *r)
{
    return (double)(rng_next(r) >> 11) * 0x1.0p-53;
}

/* Uniform in [0, n). */
static inline uint32_t rng_below(struct rng *r, uint32_t n)
{
    return (uint32_t)(rng_next(r) % n);
}

/* A random unit quaternion (rejection sampling in the 4-ball, then normalized: uniform). */
static inline quat rng_quat(struct rng *r)
{
    for (;;) {
        quat q = {2 * rng_unit(r) - 1, 2 * rng_unit(r) - 1, 2 * rng_unit(r) - 1,
                  2 * rng_unit(r) - 1};
        double n2 = quat_dot(q, q);
        if (n2 > 1e-6 && n2 <= 1.0) {
            quat out;
            quat_normalize(q, &out);
            return out;
        }
    }
}

/* Rotation by angle about the z axis. */
static inline quat quat_z(double angle)
{
    return quat_from_axis_angle((vec3){0, 0, 1}, angle);
}

static inline int same_components(quat a, quat b)
{
    return a.w == b.w && a.x == b.x && a.y == b.y && a.z == b.z;
}

/* The two quaternions are the same rotation within eps radians. */
#define assert_rot_near(a, b, eps)                                                                 \
    do {                                                                                           \
        double d_ = quat_angle((a), (b));                                                          \
        if (!(d_ <= (eps)))                                                                        \
            fail_msg("rotations %.3g rad apart, allowed %.3g", d_, (double)(eps));                 \
    } while (0)

/* Socket addresses for the per-source tests: ip is a literal the test knows to be valid. */
static inline struct sockaddr_in v4(const char *ip, uint16_t port)
{
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    assert_int_equal(inet_pton(AF_INET, ip, &a.sin_addr), 1);
    return a;
}

static inline struct sockaddr_in6 v6(const char *ip, uint16_t port)
{
    struct sockaddr_in6 a;
    memset(&a, 0, sizeof a);
    a.sin6_family = AF_INET6;
    a.sin6_port = htons(port);
    assert_int_equal(inet_pton(AF_INET6, ip, &a.sin6_addr), 1);
    return a;
}

#define SA(x) ((const struct sockaddr *)&(x))

/* The daemon's address type for a sockaddr the test knows to be valid. */
static inline struct netaddr netaddr_of(const struct sockaddr *sa)
{
    struct netaddr a;
    assert_int_equal(netaddr_set(&a, sa), 0);
    return a;
}

/* A pointer to the netaddr of sockaddr variable x, valid in the enclosing block. */
#define NA(x) (&(struct netaddr[1]){netaddr_of(SA(x))}[0])

#endif /* ORIENTD_TESTUTIL_H */
