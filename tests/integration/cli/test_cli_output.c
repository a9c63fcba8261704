/* tests/integration/cli/test_cli_output.c: unit tests (cmocka) of orientctl's number printing
 * (shortest text that reads back exactly, no needless exponent, aligned columns). The object
 * table it used to test here is liborient's now: tests/lib/test_objtab.c. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "output.h"

static void numbers_have_the_fewest_digits_that_read_back(void **state)
{
    (void)state;
    static const struct {
        double v;
        const char *text;
    } cases[] = {
        {0, "0"},
        {-0.0, "-0"},
        {0.5, "0.5"},
        {90, "90"},
        {-180, "-180"},
        {0.1, "0.1"},
        {1e-7, "1e-07"},
        {1e20, "1e+20"},
        {123456789, "123456789"},
        {0.7071067812, "0.7071067812"},
        {1.0 / 3.0, "0.3333333333333333"},
        {2.0 / 3.0, "0.6666666666666666"},
        {1e16, "10000000000000000"},
        {1e17, "1e+17"},
        {1234567890123456.0, "1234567890123456"},
    };
    char buf[OUT_NUM_MAX];
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        size_t n = out_num(buf, cases[i].v);
        assert_string_equal(buf, cases[i].text);
        assert_int_equal(n, strlen(cases[i].text));
    }
    assert_int_equal(out_num(buf, NAN), 3);
    assert_string_equal(buf, "nan");
    out_num(buf, -INFINITY);
    assert_string_equal(buf, "-inf");
}

/* A small deterministic generator (xorshift64), so the run is the same every time. */
static uint64_t next_random(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return *s;
}

static void random_doubles_round_trip_exactly(void **state)
{
    (void)state;
    uint64_t seed = 0x5eed1234abcdULL;
    char buf[OUT_NUM_MAX];
    for (int i = 0; i < 100000; i++) {
        uint64_t bits = next_random(&seed);
        double v;
        if (i % 2) { /* any finite bit pattern */
            memcpy(&v, &bits, sizeof v);
            if (!isfinite(v))
                continue;
        } else { /* quaternion-like components in [-1, 1] */
            v = (double)(bits >> 11) / 9007199254740992.0 * 2.0 - 1.0;
        }
        size_t n = out_num(buf, v);
        assert_true(n < OUT_NUM_MAX);
        assert_true(strtod(buf, NULL) == v);
        assert_true(signbit(strtod(buf, NULL)) == signbit(v));
    }
}

static void aligned_numbers_pad_every_column_but_the_last(void **state)
{
    (void)state;
    char text[256];
    FILE *f = fmemopen(text, sizeof text, "w");
    assert_non_null(f);
    double v[4] = {1, -0.5, 0.25, -1};
    out_nums(f, v, 4, 6);
    fclose(f);
    assert_string_equal(text, " 1     -0.5    0.25  -1");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(numbers_have_the_fewest_digits_that_read_back),
        cmocka_unit_test(random_doubles_round_trip_exactly),
        cmocka_unit_test(aligned_numbers_pad_every_column_but_the_last),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
