/* tests/unit/test_fedrec.c: the federation record (proto/fedrec.h): exact round trips, the
 * records it refuses, and the mapping of names to NATS subject keys and back. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <string.h>

#include "fedrec.h"

/* splitmix64, seeded: the same records on every machine. */
struct rng {
    uint64_t s;
};

static uint64_t rng_next(struct rng *r)
{
    uint64_t z = (r->s += UINT64_C(0x9E3779B97F4A7C15));
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

static double rng_unit(struct rng *r)
{
    return (double)(rng_next(r) >> 11) * 0x1.0p-53;
}

static struct fedrec sample(void)
{
    struct fedrec r = {
        .q = {0.5, 0.5, -0.5, 0.5},
        .has_p = true,
        .p = {1.25, -0.1, 3e-9},
        .mode = MSG_MODE_INTERP,
        .teleport = true,
        .smoothing = {.tau = MSG_SETTING_VALUE, .tau_ms = 12.5, .delay = MSG_SETTING_AUTO},
        .t_us = UINT64_C(1765800000123456),
        .stamp_us = UINT64_C(1765800000123457),
        .origin = UINT64_C(0xABCDEF012345),
        .oseq = 42,
    };
    strcpy(r.name, "cell:1/arm.x");
    r.name_len = strlen(r.name);
    strcpy(r.parent, "cell:1");
    r.parent_len = strlen(r.parent);
    return r;
}

static void roundtrip(const struct fedrec *in, struct fedrec *out)
{
    char buf[FEDREC_MAX];
    size_t n = fedrec_encode(buf, sizeof buf, in);
    assert_true(n > 0 && n < FEDREC_MAX);
    const char *why = NULL;
    if (!fedrec_decode(buf, n, out, &why))
        fail_msg("%.*s: %s", (int)n, buf, why);
}

static void a_record_comes_back_bit_for_bit(void **state)
{
    (void)state;
    struct fedrec in = sample(), out;
    roundtrip(&in, &out);
    assert_memory_equal(&out.q, &in.q, sizeof in.q);
    assert_memory_equal(&out.p, &in.p, sizeof in.p);
    assert_string_equal(out.name, in.name);
    assert_string_equal(out.parent, in.parent);
    assert_int_equal(out.mode, MSG_MODE_INTERP);
    assert_true(out.teleport && out.has_p && !out.deleted);
    assert_int_equal(out.smoothing.tau, MSG_SETTING_VALUE);
    assert_true(out.smoothing.tau_ms == 12.5);
    assert_int_equal(out.smoothing.delay, MSG_SETTING_AUTO);
    assert_int_equal(out.t_us, in.t_us);
    assert_int_equal(out.stamp_us, in.stamp_us);
    assert_int_equal(out.origin, in.origin);
    assert_int_equal(out.oseq, 42);

    /* random unit quaternions and positions, the largest stamps and ids */
    struct rng rng = {7};
    for (int i = 0; i < 20000; i++) {
        quat q = {rng_unit(&rng) - 0.5, rng_unit(&rng) - 0.5, rng_unit(&rng) - 0.5,
                  rng_unit(&rng) - 0.5};
        assert_true(quat_normalize(q, &in.q));
        in.p = (vec3){(rng_unit(&rng) - 0.5) * 1e6, rng_unit(&rng) * 1e-300, -rng_unit(&rng)};
        in.stamp_us = FEDREC_TIME_LIMIT - 1 - (rng_next(&rng) % 1000);
        in.origin = FEDREC_ORIGIN_LIMIT - 1 - (rng_next(&rng) % 1000);
        roundtrip(&in, &out);
        assert_memory_equal(&out.q, &in.q, sizeof in.q);
        assert_memory_equal(&out.p, &in.p, sizeof in.p);
        assert_int_equal(out.stamp_us, in.stamp_us);
        assert_int_equal(out.origin, in.origin);
    }
}

static void a_tombstone_has_a_name_and_stamps_only(void **state)
{
    (void)state;
    struct fedrec in = {.deleted = true, .stamp_us = 5, .origin = 6, .oseq = 7}, out;
    strcpy(in.name, "a");
    in.name_len = 1;
    char buf[FEDREC_MAX];
    size_t n = fedrec_encode(buf, sizeof buf, &in);
    buf[n] = '\0';
    assert_string_equal(
        buf, "{\"v\":1,\"name\":\"a\",\"deleted\":true,\"ft\":5,\"origin\":6,\"oseq\":7}");
    roundtrip(&in, &out);
    assert_true(out.deleted);
    assert_int_equal(out.stamp_us, 5);
    /* a root without a position or smoothing of its own: no p, no parent, no settings */
    struct fedrec plain = sample();
    plain.has_p = false;
    plain.parent_len = 0;
    plain.teleport = false;
    plain.smoothing = (struct msg_smoothing){.tau = MSG_SETTING_KEEP, .delay = MSG_SETTING_KEEP};
    n = fedrec_encode(buf, sizeof buf, &plain);
    buf[n] = '\0';
    assert_null(strstr(buf, "\"p\""));
    assert_null(strstr(buf, "parent"));
    assert_null(strstr(buf, "tau_ms"));
    roundtrip(&plain, &out);
    assert_false(out.has_p);
    assert_int_equal(out.parent_len, 0);
    assert_int_equal(out.smoothing.tau, MSG_SETTING_DAEMON); /* absent: the daemon's */
    assert_true(fedrec_encode(buf, 20, &plain) == 0);        /* does not fit */
}

static void bad_records_are_refused_with_a_reason(void **state)
{
    (void)state;
    static const char *const bad[] = {
        "",
        "[]",
        "{\"v\":1,\"name\":\"a\",\"deleted\":true,\"ft\":5,\"origin\":6,\"oseq\":7} ",
        "{\"v\":2,\"name\":\"a\",\"deleted\":true,\"ft\":5,\"origin\":6,\"oseq\":7}",
        "{\"name\":\"a\",\"deleted\":true,\"ft\":5,\"origin\":6,\"oseq\":7}",
        "{\"v\":1,\"name\":\"a b\",\"deleted\":true,\"ft\":5,\"origin\":6,\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"deleted\":false,\"ft\":5,\"origin\":6,\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"deleted\":true,\"q\":[1,0,0,0],\"ft\":5,\"origin\":6,\"oseq\":"
        "7}",
        "{\"v\":1,\"name\":\"a\",\"deleted\":true,\"ft\":5.5,\"origin\":6,\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"deleted\":true,\"ft\":-1,\"origin\":6,\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"deleted\":true,\"ft\":9007199254740992,\"origin\":6,\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"deleted\":true,\"ft\":5,\"origin\":281474976710656,\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"deleted\":true,\"ft\":5,\"origin\":6}",
        "{\"v\":1,\"name\":\"a\",\"deleted\":true,\"ft\":5,\"ft\":5,\"origin\":6,\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"deleted\":true,\"ft\":5,\"origin\":6,\"oseq\":7,\"x\":1}",
        "{\"v\":1,\"name\":\"a\",\"q\":[1,0,0],\"mode\":\"snap\",\"t\":1,\"ft\":5,\"origin\":6,"
        "\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"q\":[2,0,0,0],\"mode\":\"snap\",\"t\":1,\"ft\":5,\"origin\":6,"
        "\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"q\":[1,0,0,0],\"mode\":\"default\",\"t\":1,\"ft\":5,\"origin\":"
        "6,"
        "\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"q\":[1,0,0,0],\"t\":1,\"ft\":5,\"origin\":6,\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"q\":[1,0,0,0],\"mode\":\"snap\",\"ft\":5,\"origin\":6,\"oseq\":"
        "7}",
        "{\"v\":1,\"name\":\"a\",\"q\":[1,0,0,0],\"p\":[1,2],\"mode\":\"snap\",\"t\":1,\"ft\":5,"
        "\"origin\":6,\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"q\":[1,0,0,0],\"parent\":\"\",\"mode\":\"snap\",\"t\":1,\"ft\":"
        "5,"
        "\"origin\":6,\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"q\":[1,0,0,0],\"mode\":\"snap\",\"tau_ms\":\"auto\",\"t\":1,"
        "\"ft\":5,\"origin\":6,\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"q\":[1,0,0,0],\"mode\":\"snap\",\"delay_ms\":60001,\"t\":1,"
        "\"ft\":5,\"origin\":6,\"oseq\":7}",
        "{\"v\":1,\"name\":\"a\",\"q\":[1,0,0,0],\"mode\":\"snap\",\"teleport\":1,\"t\":1,\"ft\":5,"
        "\"origin\":6,\"oseq\":7}",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        struct fedrec r;
        const char *why = NULL;
        if (fedrec_decode(bad[i], strlen(bad[i]), &r, &why))
            fail_msg("accepted %s", bad[i]);
        assert_non_null(why);
    }
    /* a quaternion a little off unit is renormalized; one within 1e-12 is kept as it is */
    const char *near = "{\"v\":1,\"name\":\"a\",\"q\":[1.0000001,0,0,0],\"mode\":\"snap\",\"t\":1,"
                       "\"ft\":5,\"origin\":6,\"oseq\":7}";
    struct fedrec r;
    const char *why;
    assert_true(fedrec_decode(near, strlen(near), &r, &why));
    assert_true(r.q.w == 1.0);
}

static void names_map_to_subject_keys_and_back(void **state)
{
    (void)state;
    static const char *const pairs[][2] = {
        {"arm", "arm"},
        {"arm/elbow", "arm.elbow"},
        {"cell:1/a.b", "cell=3A1.a=2Eb"},
        {"/a", "=2Fa"},
        {"a/", "a=2F"},
        {"a//b", "a=2F=2Fb"},
        {"A-Z_0-9", "A-Z_0-9"},
        {"/", "=2F"},
    };
    char key[FEDREC_KEY_MAX + 1], name[MSG_NAME_MAX + 1];
    for (size_t i = 0; i < sizeof pairs / sizeof pairs[0]; i++) {
        size_t n = fedrec_key_of(pairs[i][0], strlen(pairs[i][0]), key);
        assert_string_equal(key, pairs[i][1]);
        assert_int_equal(n, strlen(pairs[i][1]));
        assert_int_equal(fedrec_name_of(key, n, name), strlen(pairs[i][0]));
        assert_string_equal(name, pairs[i][0]);
    }
    /* keys fedrec_key_of never makes have no name */
    static const char *const bad[] = {"",   ".a",   "a.",     "a..b",  "=2f", "=41",
                                      "=2", "a=ZZ", "a.=2Fb", "a=20b", "a*",  ">"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        assert_int_equal(fedrec_name_of(bad[i], strlen(bad[i]), name), 0);
    /* every valid name of random bytes of the alphabet goes there and back */
    static const char alphabet[] = "ABZabz019_.:/-";
    struct rng rng = {11};
    for (int i = 0; i < 100000; i++) {
        char in[MSG_NAME_MAX + 1];
        size_t len = 1 + rng_next(&rng) % MSG_NAME_MAX;
        for (size_t j = 0; j < len; j++)
            in[j] = alphabet[rng_next(&rng) % (sizeof alphabet - 1)];
        in[len] = '\0';
        size_t n = fedrec_key_of(in, len, key);
        assert_true(n <= FEDREC_KEY_MAX);
        assert_int_equal(strspn(key,
                                "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789"
                                "_-=."),
                         n);
        assert_true(key[0] != '.' && key[n - 1] != '.' && strstr(key, "..") == NULL);
        assert_int_equal(fedrec_name_of(key, n, name), len);
        assert_memory_equal(name, in, len);
    }
}

static void the_newest_stamp_wins_and_ties_go_to_the_higher_origin(void **state)
{
    (void)state;
    assert_true(fedrec_newer(2, 1, 1, 9));
    assert_false(fedrec_newer(1, 9, 2, 1));
    assert_true(fedrec_newer(5, 3, 5, 2));
    assert_false(fedrec_newer(5, 2, 5, 3));
    assert_false(fedrec_newer(5, 3, 5, 3));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_record_comes_back_bit_for_bit),
        cmocka_unit_test(a_tombstone_has_a_name_and_stamps_only),
        cmocka_unit_test(bad_records_are_refused_with_a_reason),
        cmocka_unit_test(names_map_to_subject_keys_and_back),
        cmocka_unit_test(the_newest_stamp_wins_and_ties_go_to_the_higher_origin),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
