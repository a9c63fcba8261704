/* tests/unit/daemon/test_netaddr.c: the daemon's address type (daemon/netaddr.h): canonical keys
 * that ignore a sockaddr's padding, families, equality, and the text of logs and of the
 * listening line. */
#include "testutil.h"

#include <string.h>
#include <uv.h>

#include "netaddr.h"

static void addresses_become_comparable_bytes(void **state)
{
    (void)state;
    struct netaddr a, b;
    struct sockaddr_in x = v4("127.0.0.1", 5000), y = v4("127.0.0.1", 5000);
    memset(x.sin_zero, 0x55, sizeof x.sin_zero); /* padding must not matter */
    assert_int_equal(netaddr_set(&a, SA(x)), 0);
    assert_int_equal(netaddr_set(&b, SA(y)), 0);
    assert_memory_equal(&a.key, &b.key, sizeof a.key);
    assert_true(netaddr_equal(&a, &b));
    assert_int_equal(a.u.sa.sa_family, AF_INET);
    assert_int_equal(a.len, sizeof(struct sockaddr_in));
    assert_int_equal(netaddr_port(&a), 5000);
    struct sockaddr_in6 z = v6("::1", 5000);
    z.sin6_scope_id = 3;
    assert_int_equal(netaddr_set(&a, SA(z)), 0);
    assert_int_equal(a.u.sa.sa_family, AF_INET6);
    assert_int_equal(a.len, sizeof(struct sockaddr_in6));
    assert_int_equal(a.u.in6.sin6_scope_id, 3);
    struct sockaddr_in6 z2 = z;
    z2.sin6_scope_id = 4; /* another interface is another endpoint */
    assert_int_equal(netaddr_set(&b, SA(z2)), 0);
    assert_false(netaddr_equal(&a, &b));
}

static void an_unsupported_family_is_refused_and_zeroed(void **state)
{
    (void)state;
    struct netaddr a;
    struct sockaddr other = {.sa_family = AF_UNIX};
    assert_int_equal(netaddr_set(&a, &other), UV_EAFNOSUPPORT);
    assert_int_equal(a.len, 0);
    assert_int_equal(a.key.b[0], 0);
    assert_int_equal(netaddr_set(&a, NULL), UV_EAFNOSUPPORT);
    assert_int_equal(a.len, 0);
}

static void the_port_the_host_and_the_family_all_tell_endpoints_apart(void **state)
{
    (void)state;
    struct sockaddr_in a = v4("127.0.0.1", 4000), port = v4("127.0.0.1", 4001);
    struct sockaddr_in host = v4("127.0.0.2", 4000);
    struct sockaddr_in6 mapped = v6("::ffff:127.0.0.1", 4000); /* another endpoint */
    assert_false(netaddr_equal(NA(a), NA(port)));
    assert_false(netaddr_equal(NA(a), NA(host)));
    assert_false(netaddr_equal(NA(a), NA(mapped)));
    assert_true(netaddr_equal(NA(a), NA(a)));
}

static void text_is_host_and_port_with_brackets_for_ipv6(void **state)
{
    (void)state;
    char buf[NETADDR_TEXT_MAX];
    struct sockaddr_in a = v4("192.0.2.7", 47800);
    assert_int_equal(netaddr_format(NA(a), buf, sizeof buf), strlen("192.0.2.7:47800"));
    assert_string_equal(buf, "192.0.2.7:47800");
    assert_int_equal(netaddr_format_host(NA(a), buf, sizeof buf), 9);
    assert_string_equal(buf, "192.0.2.7");
    struct sockaddr_in6 b = v6("::1", 9);
    netaddr_format(NA(b), buf, sizeof buf);
    assert_string_equal(buf, "[::1]:9");
    struct sockaddr_in6 c = v6("ffff:ffff:ffff:ffff:ffff:ffff:255.255.255.255", 65535);
    size_t n = netaddr_format(NA(c), buf, sizeof buf); /* the longest text */
    assert_true(n < NETADDR_TEXT_MAX);
    assert_int_equal(strlen(buf), n);
    char small[8];
    assert_int_equal(netaddr_format(NA(a), small, sizeof small), 7); /* truncated, terminated */
    assert_string_equal(small, "192.0.2");
}

/* A connection address is its own endpoint: never the UDP one of the same host and port, never
 * another connection's; it keeps the peer's text and refuses what netaddr_set refuses. */
static void connection_addresses_stand_apart(void **state)
{
    (void)state;
    struct sockaddr_in a = v4("192.0.2.7", 47800);
    struct sockaddr_in6 b = v6("ffff:ffff:ffff:ffff:ffff:ffff:255.255.255.255", 65535);
    struct netaddr udp, c1, c1again, c2, wide;
    assert_int_equal(netaddr_set(&udp, (struct sockaddr *)&a), 0);
    assert_int_equal(netaddr_set_conn(&c1, (struct sockaddr *)&a, 1), 0);
    assert_int_equal(netaddr_set_conn(&c1again, (struct sockaddr *)&a, 1), 0);
    assert_int_equal(netaddr_set_conn(&c2, (struct sockaddr *)&a, 2), 0);
    assert_false(netaddr_is_conn(&udp));
    assert_true(netaddr_is_conn(&c1));
    assert_int_equal(netaddr_conn(&c2), 2);
    assert_int_equal(c1.len, 0); /* no datagram goes to it */
    assert_false(netaddr_equal(&udp, &c1));
    assert_false(netaddr_equal(&c1, &c2));
    assert_true(netaddr_equal(&c1, &c1again));
    char buf[NETADDR_TEXT_MAX];
    netaddr_format(&c1, buf, sizeof buf);
    assert_string_equal(buf, "ws:192.0.2.7:47800");
    assert_int_equal(netaddr_set_conn(&wide, (struct sockaddr *)&b, UINT32_MAX), 0);
    size_t n = netaddr_format(&wide, buf, sizeof buf); /* the longest text */
    assert_int_equal(n, strlen(buf));
    assert_true(n < NETADDR_TEXT_MAX);
    assert_memory_equal(buf, "ws:[", 4);
    struct sockaddr bad = {.sa_family = AF_UNIX};
    assert_int_equal(netaddr_set_conn(&wide, &bad, 1), UV_EAFNOSUPPORT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(addresses_become_comparable_bytes),
        cmocka_unit_test(an_unsupported_family_is_refused_and_zeroed),
        cmocka_unit_test(the_port_the_host_and_the_family_all_tell_endpoints_apart),
        cmocka_unit_test(text_is_host_and_port_with_brackets_for_ipv6),
        cmocka_unit_test(connection_addresses_stand_apart),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
