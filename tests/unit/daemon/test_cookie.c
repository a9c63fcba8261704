/* tests/unit/daemon/test_cookie.c: stateless address-validation cookies (daemon/cookie.h):
 * valid for the address, port and 15-30 s they were made for, and nothing else. */
#include "testutil.h"

#include <ctype.h>
#include <stdlib.h>
#include <string.h>

#include "cookie.h"

/* The executable links with -Wl,--wrap=sodium_memcmp (CMakeLists.txt), so the test can count the
 * comparisons cookie_check makes; the count is the one mutable global, as a wrapper has no other
 * way out. */
int __real_sodium_memcmp(const void *a, const void *b, size_t len);
int __wrap_sodium_memcmp(const void *a, const void *b, size_t len);
static unsigned memcmp_calls;

int __wrap_sodium_memcmp(const void *a, const void *b, size_t len)
{
    memcmp_calls++;
    return __real_sodium_memcmp(a, b, len);
}

static int setup(void **state)
{
    struct cookie_key *key = malloc(sizeof *key);
    if (key == NULL || cookie_init(key) != 0) {
        free(key);
        return -1;
    }
    *state = key;
    return 0;
}

static int teardown(void **state)
{
    cookie_close(*state);
    free(*state);
    return 0;
}

static void a_cookie_is_32_lower_case_hex_digits(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000);
    char c[COOKIE_HEX_LEN + 1];
    assert_int_equal(cookie_make(k, NA(a), 100.0, c), COOKIE_HEX_LEN);
    assert_int_equal(strlen(c), COOKIE_HEX_LEN);
    for (int i = 0; i < COOKIE_HEX_LEN; i++)
        assert_true(isdigit((unsigned char)c[i]) || (c[i] >= 'a' && c[i] <= 'f'));
}

static void a_fresh_cookie_is_valid_for_its_address(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000);
    struct sockaddr_in6 b = v6("::1", 5000);
    char c[COOKIE_HEX_LEN + 1];
    cookie_make(k, NA(a), 100.0, c);
    assert_true(cookie_check(k, NA(a), c, COOKIE_HEX_LEN, 100.0));
    cookie_make(k, NA(b), 100.0, c);
    assert_true(cookie_check(k, NA(b), c, COOKIE_HEX_LEN, 100.0));
}

static void the_same_window_gives_the_same_cookie(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000);
    char c1[COOKIE_HEX_LEN + 1], c2[COOKIE_HEX_LEN + 1], c3[COOKIE_HEX_LEN + 1];
    cookie_make(k, NA(a), 15.0, c1);
    cookie_make(k, NA(a), 29.999, c2);
    cookie_make(k, NA(a), 30.0, c3);
    assert_string_equal(c1, c2);
    assert_string_not_equal(c1, c3);
}

static void a_cookie_lives_through_the_next_window_and_no_longer(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000);
    char c[COOKIE_HEX_LEN + 1];
    cookie_make(k, NA(a), 29.9, c); /* window 1 = [15, 30) */
    assert_true(cookie_check(k, NA(a), c, COOKIE_HEX_LEN, 30.0));
    assert_true(cookie_check(k, NA(a), c, COOKIE_HEX_LEN, 44.999));
    assert_false(cookie_check(k, NA(a), c, COOKIE_HEX_LEN, 45.0)); /* expired */
    cookie_make(k, NA(a), 15.0, c); /* made at a window's start: valid 30 s */
    assert_true(cookie_check(k, NA(a), c, COOKIE_HEX_LEN, 44.9));
    assert_false(cookie_check(k, NA(a), c, COOKIE_HEX_LEN, 45.1));
}

static void a_cookie_from_a_later_window_is_refused(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000);
    char c[COOKIE_HEX_LEN + 1];
    cookie_make(k, NA(a), 100.0, c);
    assert_false(cookie_check(k, NA(a), c, COOKIE_HEX_LEN, 80.0));
}

static void a_cookie_for_another_address_or_port_is_refused(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000), port = v4("127.0.0.1", 5001),
                       host = v4("127.0.0.2", 5000);
    struct sockaddr_in6 mapped = v6("::ffff:127.0.0.1", 5000);
    char c[COOKIE_HEX_LEN + 1];
    cookie_make(k, NA(a), 100.0, c);
    assert_false(cookie_check(k, NA(port), c, COOKIE_HEX_LEN, 100.0));
    assert_false(cookie_check(k, NA(host), c, COOKIE_HEX_LEN, 100.0));
    assert_false(cookie_check(k, NA(mapped), c, COOKIE_HEX_LEN, 100.0));
}

static void a_cookie_under_another_key_is_refused(void **state)
{
    const struct cookie_key *k = *state;
    struct cookie_key other;
    struct sockaddr_in a = v4("127.0.0.1", 5000);
    char c[COOKIE_HEX_LEN + 1];
    assert_int_equal(cookie_init(&other), 0);
    cookie_make(&other, NA(a), 100.0, c);
    assert_false(cookie_check(k, NA(a), c, COOKIE_HEX_LEN, 100.0));
    assert_true(cookie_check(&other, NA(a), c, COOKIE_HEX_LEN, 100.0));
    cookie_close(&other);
}

static void upper_case_hex_is_accepted(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000);
    char c[COOKIE_HEX_LEN + 1];
    cookie_make(k, NA(a), 100.0, c);
    for (int i = 0; i < COOKIE_HEX_LEN; i++)
        c[i] = (char)toupper((unsigned char)c[i]);
    assert_true(cookie_check(k, NA(a), c, COOKIE_HEX_LEN, 100.0));
}

static void garbage_is_refused(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000);
    char c[COOKIE_HEX_LEN + 2], bad[COOKIE_HEX_LEN + 1];
    cookie_make(k, NA(a), 100.0, c);
    assert_false(cookie_check(k, NA(a), c, COOKIE_HEX_LEN - 1, 100.0)); /* truncated */
    c[COOKIE_HEX_LEN] = '0';
    assert_false(cookie_check(k, NA(a), c, COOKIE_HEX_LEN + 1, 100.0)); /* too long */
    assert_false(cookie_check(k, NA(a), "", 0, 100.0));
    assert_false(cookie_check(k, NA(a), NULL, COOKIE_HEX_LEN, 100.0));
    memcpy(bad, c, COOKIE_HEX_LEN);
    bad[5] = 'g';
    assert_false(cookie_check(k, NA(a), bad, COOKIE_HEX_LEN, 100.0));
    memcpy(bad, c, COOKIE_HEX_LEN);
    bad[0] = '\0';
    assert_false(cookie_check(k, NA(a), bad, COOKIE_HEX_LEN, 100.0));
    memcpy(bad, c, COOKIE_HEX_LEN);
    bad[COOKIE_HEX_LEN - 1] = bad[COOKIE_HEX_LEN - 1] == '0' ? '1' : '0'; /* one digit off */
    assert_false(cookie_check(k, NA(a), bad, COOKIE_HEX_LEN, 100.0));
    memset(bad, '0', COOKIE_HEX_LEN);
    assert_false(cookie_check(k, NA(a), bad, COOKIE_HEX_LEN, 100.0));
}

static void random_guesses_are_refused(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000);
    struct rng g = {0xc00c1e};
    char guess[COOKIE_HEX_LEN];
    for (int i = 0; i < 10000; i++) {
        for (int j = 0; j < COOKIE_HEX_LEN; j++)
            guess[j] = "0123456789abcdef"[rng_below(&g, 16)];
        assert_false(cookie_check(k, NA(a), guess, COOKIE_HEX_LEN, 100.0));
    }
}

/* (An unsupported family never becomes a struct netaddr: test_netaddr.c.) */
static void no_address_or_an_unusable_time_gets_no_cookie(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000);
    char c[COOKIE_HEX_LEN + 1] = "x";
    assert_int_equal(cookie_make(k, NULL, 100.0, c), 0);
    assert_string_equal(c, "");
    assert_int_equal(cookie_make(k, NA(a), NAN, c), 0);
    assert_int_equal(cookie_make(k, NA(a), -1.0, c), 0);
    assert_int_equal(cookie_make(k, NA(a), INFINITY, c), 0);
    cookie_make(k, NA(a), 100.0, c);
    assert_false(cookie_check(k, NULL, c, COOKIE_HEX_LEN, 100.0));
    assert_false(cookie_check(k, NA(a), c, COOKIE_HEX_LEN, NAN));
}

static void the_first_window_has_no_previous_one(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000);
    char c[COOKIE_HEX_LEN + 1];
    cookie_make(k, NA(a), 0.0, c);
    assert_true(cookie_check(k, NA(a), c, COOKIE_HEX_LEN, 14.9));
    assert_true(cookie_check(k, NA(a), c, COOKIE_HEX_LEN, 29.9));
    assert_false(cookie_check(k, NA(a), c, COOKIE_HEX_LEN, 30.0));
}

/* The time a check takes must not tell which window matched, nor whether there was a previous
 * one: both windows are compared on every well-formed cookie, in the first window as well. */
static void every_check_compares_both_windows(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000);
    char c0[COOKIE_HEX_LEN + 1], c1[COOKIE_HEX_LEN + 1];
    cookie_make(k, NA(a), 1.0, c0);
    cookie_make(k, NA(a), 16.0, c1);
    const struct {
        const char *cookie;
        double now;
        bool valid;
    } cases[] = {
        {c0, 2.0, true},   /* window 0, current */
        {c1, 2.0, false},  /* window 0, a later window's cookie */
        {c1, 17.0, true},  /* window 1, current */
        {c0, 17.0, true},  /* window 1, previous */
        {c0, 31.0, false}, /* window 2: expired */
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        memcmp_calls = 0;
        assert_int_equal(cookie_check(k, NA(a), cases[i].cookie, COOKIE_HEX_LEN, cases[i].now),
                         cases[i].valid);
        assert_int_equal(memcmp_calls, 2);
    }
}

/* The memo: a proven cookie's next checks cost one comparison of the bytes as sent and no hash
 * (no sodium_memcmp at all, where the full check makes two), up to the end of its validity and
 * not a moment past it. */
static void a_remembered_cookie_is_checked_with_one_comparison(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000);
    char c[COOKIE_HEX_LEN + 1];
    cookie_make(k, NA(a), 16.0, c); /* window 1: valid in windows 1 and 2, until 45 s */
    struct cookie_memo m;
    cookie_memo_init(&m);
    memcmp_calls = 0;
    assert_true(cookie_check_memo(k, &m, NA(a), c, COOKIE_HEX_LEN, 16.0));
    assert_int_equal(memcmp_calls, 2); /* the first: the full check */
    for (double now = 16.5; now < 45.0; now += 0.5) {
        memcmp_calls = 0;
        assert_true(cookie_check_memo(k, &m, NA(a), c, COOKIE_HEX_LEN, now));
        assert_int_equal(memcmp_calls, 0);
    }
    char upper[COOKIE_HEX_LEN + 1];
    for (int i = 0; i <= COOKIE_HEX_LEN; i++)
        upper[i] = (char)toupper((unsigned char)c[i]);
    memcmp_calls = 0; /* the same cookie in another case: folded, then remembered as sent */
    assert_true(cookie_check_memo(k, &m, NA(a), upper, COOKIE_HEX_LEN, 20.0));
    assert_true(cookie_check_memo(k, &m, NA(a), upper, COOKIE_HEX_LEN, 21.0));
    assert_true(cookie_check_memo(k, &m, NA(a), c, COOKIE_HEX_LEN, 22.0));
    assert_int_equal(memcmp_calls, 0);
    assert_false(cookie_check_memo(k, &m, NA(a), c, COOKIE_HEX_LEN, 45.0)); /* expired */
    assert_false(cookie_check_memo(k, &m, NA(a), c, COOKIE_HEX_LEN, 14.0)); /* before it was made */
}

/* Whatever sequence of cookies, addresses and times a memo sees, it answers as cookie_check. */
static void the_memo_agrees_with_the_check(void **state)
{
    const struct cookie_key *k = *state;
    struct sockaddr_in a = v4("127.0.0.1", 5000), b = v4("127.0.0.1", 5001);
    char cookies[13][COOKIE_HEX_LEN + 1];
    for (int i = 0; i < 6; i++) { /* of a and b, in windows 0, 1, 2, and in upper case */
        cookie_make(k, i < 3 ? NA(a) : NA(b), 15.0 * (i % 3) + 1, cookies[i]);
        for (int j = 0; j <= COOKIE_HEX_LEN; j++)
            cookies[6 + i][j] = (char)toupper((unsigned char)cookies[i][j]);
    }
    memcpy(cookies[12], cookies[1], sizeof cookies[12]);
    cookies[12][7] = 'g'; /* not hex */
    struct cookie_memo m;
    cookie_memo_init(&m);
    uint64_t x = 12345;
    for (int i = 0; i < 20000; i++) {
        x = x * 6364136223846793005ull + 1442695040888963407ull;
        double now = (double)((x >> 33) % 6000) / 100.0; /* 0..60 s, back and forth */
        const char *c = cookies[(x >> 20) % 13];
        bool want = cookie_check(k, NA(a), c, COOKIE_HEX_LEN, now);
        assert_int_equal(cookie_check_memo(k, &m, NA(a), c, COOKIE_HEX_LEN, now), want);
    }
}

static void close_wipes_the_key_and_accepts_null(void **state)
{
    (void)state;
    struct cookie_key key;
    static const unsigned char zero[sizeof key.k];
    assert_int_equal(cookie_init(&key), 0);
    assert_memory_not_equal(key.k, zero, sizeof zero);
    cookie_close(&key);
    assert_memory_equal(key.k, zero, sizeof zero);
    cookie_close(NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
#define T(name) cmocka_unit_test_setup_teardown(name, setup, teardown)
        T(a_cookie_is_32_lower_case_hex_digits),
        T(a_fresh_cookie_is_valid_for_its_address),
        T(the_same_window_gives_the_same_cookie),
        T(a_cookie_lives_through_the_next_window_and_no_longer),
        T(a_cookie_from_a_later_window_is_refused),
        T(a_cookie_for_another_address_or_port_is_refused),
        T(a_cookie_under_another_key_is_refused),
        T(upper_case_hex_is_accepted),
        T(garbage_is_refused),
        T(random_guesses_are_refused),
        T(no_address_or_an_unusable_time_gets_no_cookie),
        T(the_first_window_has_no_previous_one),
        T(every_check_compares_both_windows),
        T(a_remembered_cookie_is_checked_with_one_comparison),
        T(the_memo_agrees_with_the_check),
#undef T
        cmocka_unit_test(close_wipes_the_key_and_accepts_null),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
