/* tests/unit/test_numfmt.c: the fast number formatter against strtod and snprintf, on seeded
 * random values and the edge cases (-0, +-1, tiny values, rounding carries, huge values). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "numfmt.h"

/* Components are written with 10 decimals: the error is at most half a unit of the last one. */
#define UNIT_EPS 5.000001e-11

static uint64_t rng_state = 0x2545F4914F6CDD1Dull;
static uint64_t next_u64(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * 2685821657736338717ull;
}
static double uniform(double lo, double hi)
{
    return lo + (hi - lo) * (double)(next_u64() >> 11) / 9007199254740992.0;
}

/* Formats with f into a NUL-terminated string, checking the length bound. */
static const char *fmt_unit(char *buf, double v)
{
    size_t n = numfmt_unit(buf, v);
    assert_true(n > 0 && n <= NUMFMT_MAX);
    buf[n] = '\0';
    return buf;
}

/* The text is plain JSON: no trailing zeros after a '.', no bare '.', no "-0". */
static void assert_canonical(const char *s)
{
    size_t n = strlen(s);
    const char *dot = strchr(s, '.');
    if (dot) {
        assert_true(s[n - 1] != '0');
        assert_true(s[n - 1] != '.');
    }
    assert_false(strcmp(s, "-0") == 0);
    assert_true(s[0] == '-' || (s[0] >= '0' && s[0] <= '9'));
}

static void check_unit(double v)
{
    char buf[NUMFMT_MAX + 1];
    const char *s = fmt_unit(buf, v);
    char *end;
    double back = strtod(s, &end);
    assert_true(*end == '\0');
    if (!(fabs(back - v) <= UNIT_EPS))
        print_error("%.17g -> %s -> %.17g\n", v, s, back);
    assert_true(fabs(back - v) <= UNIT_EPS);
    assert_canonical(s);
    assert_true(strlen(s) <= 13); /* "-0.1234567891" */
}

static void unit_components_read_back_within_half_a_last_decimal(void **state)
{
    (void)state;
    for (int i = 0; i < 200000; i++)
        check_unit(uniform(-1, 1));
    for (int i = 0; i < 20000; i++)
        check_unit(uniform(-1e-9, 1e-9)); /* tiny values */
}

static void unit_edge_cases_are_exact(void **state)
{
    (void)state;
    char b[NUMFMT_MAX + 1];
    assert_string_equal(fmt_unit(b, 0.0), "0");
    assert_string_equal(fmt_unit(b, -0.0), "0");
    assert_string_equal(fmt_unit(b, 1.0), "1");
    assert_string_equal(fmt_unit(b, -1.0), "-1");
    assert_string_equal(fmt_unit(b, 0.5), "0.5");
    assert_string_equal(fmt_unit(b, -0.25), "-0.25");
    assert_string_equal(fmt_unit(b, 1e-12), "0");
    assert_string_equal(fmt_unit(b, -1e-12), "0");
    assert_string_equal(fmt_unit(b, 1e-10), "0.0000000001");
    assert_string_equal(fmt_unit(b, 0.99999999999), "1"); /* carry into the integer */
    assert_string_equal(fmt_unit(b, -0.99999999996), "-1");
    assert_string_equal(fmt_unit(b, 0.70710678118654757), "0.7071067812");
    assert_string_equal(fmt_unit(b, 5e-324), "0");
    check_unit(1.0000000001);
    /* around the end of the one-digit fast path: a carry into a second integer digit */
    assert_string_equal(fmt_unit(b, 9.99999999999), "10");
    assert_string_equal(fmt_unit(b, -9.99999999996), "-10");
    assert_string_equal(fmt_unit(b, 8.99999999999), "9");
    check_unit(8.99999999996);
    check_unit(9.0);
    check_unit(-123.456);
    check_unit(-0.0);
    check_unit(nextafter(1.0, 0.0));
    check_unit(nextafter(-1.0, 0.0));
}

/* Every five-digit group, in the high and in the low half of the ten decimals. */
static void every_digit_group_is_written_exactly(void **state)
{
    (void)state;
    char got[NUMFMT_MAX + 1], want[32];
    for (int k = 1; k < 100000; k++) {
        snprintf(want, sizeof want, "0.%05d", k);
        for (size_t n = strlen(want); want[n - 1] == '0'; n--)
            want[n - 1] = '\0';
        assert_string_equal(fmt_unit(got, k * 1e-5), want);
        snprintf(want, sizeof want, "-0.00000%05d", k);
        for (size_t n = strlen(want); want[n - 1] == '0'; n--)
            want[n - 1] = '\0';
        assert_string_equal(fmt_unit(got, -k * 1e-10), want);
    }
}

static void integers_match_snprintf(void **state)
{
    (void)state;
    char a[NUMFMT_MAX + 1], b[64];
    static const uint64_t u[] = {0, 1, 9, 10, 99, 100, 4294967295u, 4294967296u, UINT64_MAX};
    for (size_t i = 0; i < sizeof u / sizeof u[0]; i++) {
        a[numfmt_u64(a, u[i])] = '\0';
        snprintf(b, sizeof b, "%" PRIu64, u[i]);
        assert_string_equal(a, b);
    }
    static const int64_t s[] = {0, -1, 1, INT64_MIN, INT64_MAX, -10, -99, -100};
    for (size_t i = 0; i < sizeof s / sizeof s[0]; i++) {
        a[numfmt_i64(a, s[i])] = '\0';
        snprintf(b, sizeof b, "%" PRId64, s[i]);
        assert_string_equal(a, b);
    }
    for (int i = 0; i < 100000; i++) {
        uint64_t v = next_u64() >> (next_u64() % 64);
        a[numfmt_u64(a, v)] = '\0';
        snprintf(b, sizeof b, "%" PRIu64, v);
        assert_string_equal(a, b);
        int64_t sv = (int64_t)v * ((i & 1) ? -1 : 1);
        a[numfmt_i64(a, sv)] = '\0';
        snprintf(b, sizeof b, "%" PRId64, sv);
        assert_string_equal(a, b);
    }
}

static void fixed_point_rounds_to_its_decimals(void **state)
{
    (void)state;
    char a[NUMFMT_MAX + 1];
    for (unsigned dec = 0; dec <= NUMFMT_FIXED_MAX_DECIMALS; dec++) {
        double eps = 0.5000001 * pow(10, -(double)dec);
        for (int i = 0; i < 20000; i++) {
            double v = uniform(-1e5, 1e5);
            size_t n = numfmt_fixed(a, v, dec);
            a[n] = '\0';
            assert_canonical(a);
            /* the relative error of v * 10^dec adds a little above 1e5 * 10^dec */
            assert_true(fabs(strtod(a, NULL) - v) <= eps + 1e5 * 4e-16);
        }
    }
    a[numfmt_fixed(a, 12.5, 6)] = '\0';
    assert_string_equal(a, "12.5");
    a[numfmt_fixed(a, 3.0, 6)] = '\0';
    assert_string_equal(a, "3");
    a[numfmt_fixed(a, 1.0000005, 6)] = '\0';
    assert_string_equal(a, "1.000001");
}

static void values_beyond_fixed_point_fall_back_to_round_trip_digits(void **state)
{
    (void)state;
    char a[NUMFMT_MAX + 1];
    a[numfmt_fixed(a, 1e300, 6)] = '\0';
    assert_true(strtod(a, NULL) == 1e300);
    a[numfmt_unit(a, NAN)] = '\0';
    assert_string_equal(a, "null");
    a[numfmt_unit(a, -INFINITY)] = '\0';
    assert_string_equal(a, "null");
}

static void doubles_round_trip_exactly_and_shortly(void **state)
{
    (void)state;
    char a[NUMFMT_MAX + 1];
    for (int i = 0; i < 100000; i++) {
        uint64_t bits = next_u64();
        double v;
        memcpy(&v, &bits, sizeof v);
        size_t n = numfmt_double(a, v);
        assert_true(n > 0 && n <= NUMFMT_MAX);
        a[n] = '\0';
        if (!isfinite(v)) {
            assert_string_equal(a, "null");
            continue;
        }
        assert_true(strtod(a, NULL) == v);
    }
    a[numfmt_double(a, 0.1)] = '\0';
    assert_string_equal(a, "0.1");
    a[numfmt_double(a, 30)] = '\0';
    assert_string_equal(a, "30");
    a[numfmt_double(a, -0.0)] = '\0';
    assert_string_equal(a, "0");
    a[numfmt_double(a, 9007199254740993.0 * 4)] = '\0';
    assert_true(strtod(a, NULL) == 9007199254740993.0 * 4);
}

/* numfmt_exact: one snprintf, every double back bit for bit, -0 with its sign. */
static void exact_reads_back_every_double_bit_for_bit(void **state)
{
    (void)state;
    char a[NUMFMT_MAX + 1];
    uint64_t x = 0x9E3779B97F4A7C15u; /* a fixed seed: splitmix64 over raw bit patterns */
    for (int i = 0; i < 200000; i++) {
        uint64_t z = (x += 0x9E3779B97F4A7C15u);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
        z ^= z >> 31;
        double v;
        memcpy(&v, &z, sizeof v);
        size_t n = numfmt_exact(a, v);
        assert_true(n > 0 && n <= 24);
        a[n] = '\0';
        if (!isfinite(v)) {
            assert_string_equal(a, "null");
            continue;
        }
        double back = strtod(a, NULL);
        assert_memory_equal(&back, &v, sizeof v);
    }
    static const struct {
        double v;
        const char *text;
    } cases[] = {{0.0, "0"},
                 {-0.0, "-0"},
                 {1.0, "1"},
                 {-30.0, "-30"},
                 {0.25, "0.25"},
                 {0.3, "0.29999999999999999"},
                 {1e300, "1.0000000000000001e+300"}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        a[numfmt_exact(a, cases[i].v)] = '\0';
        assert_string_equal(a, cases[i].text);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(unit_components_read_back_within_half_a_last_decimal),
        cmocka_unit_test(unit_edge_cases_are_exact),
        cmocka_unit_test(every_digit_group_is_written_exactly),
        cmocka_unit_test(integers_match_snprintf),
        cmocka_unit_test(fixed_point_rounds_to_its_decimals),
        cmocka_unit_test(values_beyond_fixed_point_fall_back_to_round_trip_digits),
        cmocka_unit_test(doubles_round_trip_exactly_and_shortly),
        cmocka_unit_test(exact_reads_back_every_double_bit_for_bit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
