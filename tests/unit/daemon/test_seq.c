/* tests/unit/daemon/test_seq.c: RFC 1982 serial comparison of 32-bit seq as the store applies it
 * (msg_seq_newer of proto/msg.h, the one rule the daemon and its clients share). */
#include "testutil.h"

#include "msg.h"

/* Half the serial space: a distance of this or more (mod 2^32) is "behind", not "ahead". */
#define SERIAL_HALF UINT32_C(0x80000000)

static void a_larger_seq_is_newer_and_a_smaller_one_is_not(void **state)
{
    (void)state;
    assert_true(msg_seq_newer(2, 1));
    assert_false(msg_seq_newer(1, 2));
    assert_true(msg_seq_newer(1000, 17));
}

static void an_equal_seq_is_not_newer(void **state)
{
    (void)state;
    assert_false(msg_seq_newer(0, 0));
    assert_false(msg_seq_newer(17, 17));
    assert_false(msg_seq_newer(UINT32_MAX, UINT32_MAX));
}

static void zero_after_the_largest_seq_is_newer(void **state)
{
    (void)state;
    assert_true(msg_seq_newer(0, UINT32_MAX));
    assert_false(msg_seq_newer(UINT32_MAX, 0));
    assert_true(msg_seq_newer(5, UINT32_MAX - 5));
}

static void exactly_half_the_circle_apart_is_newer_in_neither_direction(void **state)
{
    (void)state;
    assert_false(msg_seq_newer(SERIAL_HALF, 0));
    assert_false(msg_seq_newer(0, SERIAL_HALF));
    assert_false(msg_seq_newer(UINT32_C(0x80000010), UINT32_C(0x10)));
    assert_false(msg_seq_newer(UINT32_C(0x10), UINT32_C(0x80000010)));
}

static void just_under_half_is_newer_and_just_over_half_is_older(void **state)
{
    (void)state;
    assert_true(msg_seq_newer(SERIAL_HALF - 1, 0));
    assert_false(msg_seq_newer(SERIAL_HALF + 1, 0));
    assert_true(msg_seq_newer(0, SERIAL_HALF + 1));
}

/* Reference: a is newer than b iff the forward distance (a - b) mod 2^32, computed in 64 bits,
 * is in [1, 2^31 - 1]. */
static void random_pairs_agree_with_the_forward_distance_definition(void **state)
{
    (void)state;
    struct rng r = {0x5e41a1};
    for (int i = 0; i < 200000; i++) {
        uint32_t a = (uint32_t)rng_next(&r), b;
        /* Half the pairs close together, where wrap-around and ties matter. */
        b = (i & 1) ? (uint32_t)rng_next(&r) : a + (uint32_t)((int32_t)rng_below(&r, 64) - 32);
        uint64_t d = ((uint64_t)a + (UINT64_C(1) << 32) - b) % (UINT64_C(1) << 32);
        bool want = d >= 1 && d <= (UINT64_C(1) << 31) - 1;
        assert_int_equal(msg_seq_newer(a, b), want);
        /* Never newer in both directions. */
        assert_false(msg_seq_newer(a, b) && msg_seq_newer(b, a));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_larger_seq_is_newer_and_a_smaller_one_is_not),
        cmocka_unit_test(an_equal_seq_is_not_newer),
        cmocka_unit_test(zero_after_the_largest_seq_is_newer),
        cmocka_unit_test(exactly_half_the_circle_apart_is_newer_in_neither_direction),
        cmocka_unit_test(just_under_half_is_newer_and_just_over_half_is_older),
        cmocka_unit_test(random_pairs_agree_with_the_forward_distance_definition),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
