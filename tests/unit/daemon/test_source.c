/* tests/unit/daemon/test_source.c: the per-source table (daemon/source.h): exact-address keys,
 * (their canonical bytes are test_netaddr.c's), LRU eviction at max_sources, growth, the token
 * bucket, the rate_limited error pacing, and the sender-clock offset window. */
#include "testutil.h"

#include <string.h>
#include <uv.h>

#include "source.h"

static void init_rejects_zero_sources_and_a_non_finite_rate(void **state)
{
    (void)state;
    struct source_table t;
    assert_int_equal(source_table_init(&t, 0, 10), UV_EINVAL);
    assert_int_equal(source_table_init(&t, 10, NAN), UV_EINVAL);
    assert_int_equal(source_table_init(&t, 10, INFINITY), UV_EINVAL);
    source_table_close(&t);
}

static void the_same_address_finds_the_same_source(void **state)
{
    (void)state;
    struct source_table t;
    struct sockaddr_in a = v4("127.0.0.1", 4000), a2 = v4("127.0.0.1", 4000);
    struct sockaddr_in port = v4("127.0.0.1", 4001), host = v4("127.0.0.2", 4000);
    struct sockaddr_in6 six = v6("::ffff:127.0.0.1", 4000); /* v4-mapped is another address */
    assert_int_equal(source_table_init(&t, 100, 10), 0);
    struct source *s = source_lookup_or_add(&t, NA(a), 0);
    assert_non_null(s);
    assert_true(s->key != 0);
    assert_ptr_equal(source_lookup_or_add(&t, NA(a2), 1), s);
    assert_int_equal(source_count(&t), 1);
    struct source *sp = source_lookup_or_add(&t, NA(port), 0);
    struct source *sh = source_lookup_or_add(&t, NA(host), 0);
    struct source *s6 = source_lookup_or_add(&t, NA(six), 0);
    assert_true(sp != s && sh != s && s6 != s && sp != sh && s6 != sp && s6 != sh);
    assert_true(sp->key != s->key && sh->key != s->key && s6->key != s->key);
    assert_int_equal(source_count(&t), 4);
    source_table_close(&t);
}

static void a_full_table_forgets_the_least_recently_seen_source(void **state)
{
    (void)state;
    struct source_table t;
    struct sockaddr_in a = v4("10.0.0.1", 1), b = v4("10.0.0.2", 1), c = v4("10.0.0.3", 1),
                       d = v4("10.0.0.4", 1);
    assert_int_equal(source_table_init(&t, 3, 2), 0);
    struct source *sa = source_lookup_or_add(&t, NA(a), 0);
    uint64_t key_b = source_lookup_or_add(&t, NA(b), 0)->key;
    source_lookup_or_add(&t, NA(c), 0);
    assert_true(source_take_token(&t, sa, 0));
    assert_true(source_take_token(&t, sa, 0));
    assert_false(source_take_token(&t, sa, 0));               /* a is out of tokens */
    assert_ptr_equal(source_lookup_or_add(&t, NA(a), 1), sa); /* a seen again: b is oldest */
    struct source *sd = source_lookup_or_add(&t, NA(d), 1);
    assert_non_null(sd);
    assert_int_equal(source_count(&t), 3);
    assert_ptr_equal(source_lookup_or_add(&t, NA(a), 1), sa); /* a survived, bucket kept: */
    assert_false(source_take_token(&t, sa, 0));               /* still empty at time 0 */
    /* b comes back as new (evicting c, now the oldest), with a full bucket and the same key. */
    struct source *sb = source_lookup_or_add(&t, NA(b), 1);
    assert_int_equal(sb->key, key_b);
    assert_true(source_take_token(&t, sb, 1));
    assert_true(source_take_token(&t, sb, 1));
    assert_int_equal(source_count(&t), 3);
    source_table_close(&t);
}

static void the_index_grows_and_keeps_every_source_findable(void **state)
{
    (void)state;
    struct source_table t;
    const uint32_t n = 5000;
    static struct source *seen[5000];
    assert_int_equal(source_table_init(&t, n, 10), 0);
    for (uint32_t i = 0; i < n; i++) {
        struct sockaddr_in a = v4("192.168.0.1", (uint16_t)(1000 + i));
        seen[i] = source_lookup_or_add(&t, NA(a), i);
        assert_non_null(seen[i]);
    }
    assert_true(t.index.size[htab_growing(&t.index) ? 1 : 0] >= n * 4 / 3);
    for (uint32_t i = 0; i < n; i++) {
        struct sockaddr_in a = v4("192.168.0.1", (uint16_t)(1000 + i));
        assert_ptr_equal(source_lookup_or_add(&t, NA(a), n), seen[i]);
    }
    assert_int_equal(source_count(&t), n);
    source_table_close(&t);
}

static void a_spoofing_flood_never_grows_the_table_past_its_limit(void **state)
{
    (void)state;
    struct source_table t;
    struct rng g = {0x5b00f};
    assert_int_equal(source_table_init(&t, 64, 10), 0);
    for (int i = 0; i < 20000; i++) {
        struct sockaddr_in a;
        memset(&a, 0, sizeof a);
        a.sin_family = AF_INET;
        a.sin_port = (uint16_t)rng_next(&g);
        a.sin_addr.s_addr = (uint32_t)rng_next(&g);
        assert_non_null(source_lookup_or_add(&t, NA(a), i));
        assert_true(source_count(&t) <= 64);
    }
    assert_int_equal(source_count(&t), 64);
    source_table_close(&t);
}

static void the_bucket_allows_a_seconds_burst_then_engages(void **state)
{
    (void)state;
    struct source_table t;
    struct sockaddr_in a = v4("127.0.0.1", 9);
    assert_int_equal(source_table_init(&t, 10, 100), 0);
    struct source *s = source_lookup_or_add(&t, NA(a), 5.0);
    for (int i = 0; i < 100; i++)
        assert_true(source_take_token(&t, s, 5.0));
    assert_false(source_take_token(&t, s, 5.0));
    assert_false(source_take_token(&t, s, 5.0));
    source_table_close(&t);
}

static void the_bucket_refills_at_the_rate_and_releases(void **state)
{
    (void)state;
    struct source_table t;
    struct sockaddr_in a = v4("127.0.0.1", 9);
    assert_int_equal(source_table_init(&t, 10, 100), 0);
    struct source *s = source_lookup_or_add(&t, NA(a), 0);
    while (source_take_token(&t, s, 0))
        ;
    assert_false(source_take_token(&t, s, 0.005)); /* half a token */
    assert_true(source_take_token(&t, s, 0.0101)); /* one token after 10 ms */
    assert_false(source_take_token(&t, s, 0.0101));
    /* A long idle refills only up to the burst: one second's worth. */
    int taken = 0;
    while (source_take_token(&t, s, 60.0))
        taken++;
    assert_int_equal(taken, 100);
    /* A steady sender just under the rate is never limited. */
    for (int i = 1; i <= 1000; i++)
        assert_true(source_take_token(&t, s, 60.0 + i * 0.0101));
    source_table_close(&t);
}

static void a_clock_that_goes_back_refills_nothing(void **state)
{
    (void)state;
    struct source_table t;
    struct sockaddr_in a = v4("127.0.0.1", 9);
    assert_int_equal(source_table_init(&t, 10, 2), 0);
    struct source *s = source_lookup_or_add(&t, NA(a), 10.0);
    assert_true(source_take_token(&t, s, 10.0));
    assert_true(source_take_token(&t, s, 10.0));
    assert_false(source_take_token(&t, s, 5.0));
    assert_false(source_take_token(&t, s, NAN));
    assert_true(source_take_token(&t, s, 10.5)); /* refill counts from 10.0 */
    source_table_close(&t);
}

static void a_rate_of_zero_means_no_limit(void **state)
{
    (void)state;
    struct source_table t;
    struct sockaddr_in a = v4("127.0.0.1", 9);
    assert_int_equal(source_table_init(&t, 10, 0), 0);
    struct source *s = source_lookup_or_add(&t, NA(a), 0);
    for (int i = 0; i < 100000; i++)
        assert_true(source_take_token(&t, s, 0));
    source_table_close(&t);
}

static void a_rate_below_one_still_allows_one_datagram(void **state)
{
    (void)state;
    struct source_table t;
    struct sockaddr_in a = v4("127.0.0.1", 9);
    assert_int_equal(source_table_init(&t, 10, 0.5), 0);
    struct source *s = source_lookup_or_add(&t, NA(a), 0);
    assert_true(source_take_token(&t, s, 0));
    assert_false(source_take_token(&t, s, 1.0));
    assert_true(source_take_token(&t, s, 2.0));
    source_table_close(&t);
}

static void the_rate_error_goes_out_at_most_once_a_second(void **state)
{
    (void)state;
    struct source_table t;
    struct sockaddr_in a = v4("127.0.0.1", 9);
    assert_int_equal(source_table_init(&t, 10, 10), 0);
    struct source *s = source_lookup_or_add(&t, NA(a), 0);
    assert_true(source_may_send_rate_error(s, 3.0));
    assert_false(source_may_send_rate_error(s, 3.0));
    assert_false(source_may_send_rate_error(s, 3.999));
    assert_true(source_may_send_rate_error(s, 4.0));
    assert_false(source_may_send_rate_error(s, NAN));
    assert_true(source_may_send_rate_error(s, 100.0));
    source_table_close(&t);
}

static void close_accepts_null_and_a_closed_table(void **state)
{
    (void)state;
    struct source_table t;
    struct sockaddr_in a = v4("127.0.0.1", 9);
    source_table_close(NULL);
    assert_int_equal(source_table_init(&t, 10, 10), 0);
    source_lookup_or_add(&t, NA(a), 0);
    source_table_close(&t);
    source_table_close(&t);
    assert_null(source_lookup_or_add(&t, NA(a), 0));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(init_rejects_zero_sources_and_a_non_finite_rate),
        cmocka_unit_test(the_same_address_finds_the_same_source),
        cmocka_unit_test(a_full_table_forgets_the_least_recently_seen_source),
        cmocka_unit_test(the_index_grows_and_keeps_every_source_findable),
        cmocka_unit_test(a_spoofing_flood_never_grows_the_table_past_its_limit),
        cmocka_unit_test(the_bucket_allows_a_seconds_burst_then_engages),
        cmocka_unit_test(the_bucket_refills_at_the_rate_and_releases),
        cmocka_unit_test(a_clock_that_goes_back_refills_nothing),
        cmocka_unit_test(a_rate_of_zero_means_no_limit),
        cmocka_unit_test(a_rate_below_one_still_allows_one_datagram),
        cmocka_unit_test(the_rate_error_goes_out_at_most_once_a_second),
        cmocka_unit_test(close_accepts_null_and_a_closed_table),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
