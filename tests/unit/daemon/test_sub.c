/* tests/unit/daemon/test_sub.c: subscribers and groups: indexes, group sharing by
 * filter set and interval, renewal, the subscriber limit exact and +1, expiry order, glob
 * matching, the frame interval, growth and recycling. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <arpa/inet.h>
#include <string.h>

#include <uv.h>

#include "sub.h"

static struct netaddr v4(uint16_t port)
{
    struct sockaddr_in in;
    memset(&in, 0, sizeof in);
    in.sin_family = AF_INET;
    in.sin_port = htons(port);
    in.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    struct netaddr a;
    assert_int_equal(netaddr_set(&a, (const struct sockaddr *)&in), 0);
    return a;
}

static struct netaddr v6(uint16_t port, uint32_t scope)
{
    struct sockaddr_in6 in;
    memset(&in, 0, sizeof in);
    in.sin6_family = AF_INET6;
    in.sin6_port = htons(port);
    in.sin6_addr = in6addr_loopback;
    in.sin6_scope_id = scope;
    struct netaddr a;
    assert_int_equal(netaddr_set(&a, (const struct sockaddr *)&in), 0);
    return a;
}

/* The objects the groups classify: none here (test_tick.c and test_classify.c have objects). */
static struct store *empty_store(void)
{
    static struct store store;
    static bool ready;
    if (!ready) {
        assert_int_equal(store_init(&store, 1), 0);
        ready = true;
    }
    return &store;
}

static struct msg_glob glob(const char *s)
{
    struct msg_glob g;
    memset(&g, 0, sizeof g);
    strcpy(g.text, s);
    g.len = (uint8_t)strlen(s);
    return g;
}

static struct subscriber *subscribe(struct sub_table *t, struct netaddr a, const char *g1,
                                    const char *g2, uint32_t every, double now, bool *created)
{
    struct msg_glob gs[2];
    size_t n = 0;
    if (g1) {
        gs[n++] = glob(g1);
    }
    if (g2) {
        gs[n++] = glob(g2);
    }
    struct subscriber *s = NULL;
    bool c;
    assert_int_equal(sub_subscribe(t, empty_store(), &a, gs, n, NULL, 0, every, MSG_SPACE_WORLD,
                                   false, now, 10.0, &s, &c),
                     0);
    if (created) {
        *created = c;
    }
    return s;
}

static void the_same_filter_set_and_interval_share_one_group(void **state)
{
    (void)state;
    struct sub_table t;
    assert_int_equal(sub_table_init(&t, 10), 0);
    bool created;
    struct subscriber *a = subscribe(&t, v4(1), "arm/*", "leg/*", 2, 0, &created);
    assert_true(created);
    struct subscriber *b = subscribe(&t, v4(2), "leg/*", "arm/*", 2, 0, NULL);
    struct subscriber *c = subscribe(&t, v4(3), "arm/*", "arm/*", 2, 0, NULL);
    struct subscriber *d = subscribe(&t, v4(4), "arm/*", "leg/*", 3, 0, NULL);
    assert_ptr_equal(a->group, b->group);
    assert_ptr_not_equal(a->group, c->group); /* one glob is not the set of two */
    assert_ptr_not_equal(a->group, d->group); /* another interval */
    assert_int_equal(a->group->n_members, 2);
    assert_int_equal(c->group->n_filters, 1);
    assert_int_equal(sub_count(&t), 4);
    assert_int_equal(sub_group_count(&t), 3);
    sub_table_close(&t);
}

static void a_renewal_keeps_the_group_and_a_changed_filter_moves_it(void **state)
{
    (void)state;
    struct sub_table t;
    assert_int_equal(sub_table_init(&t, 10), 0);
    bool created;
    struct subscriber *a = subscribe(&t, v4(1), "x*", NULL, 1, 0, NULL);
    struct sub_group *g = a->group;
    assert_true(a->need_full);
    assert_int_equal(g->n_new, 1);
    a->need_full = false; /* as after the tick's first frame */
    g->n_new = 0;
    assert_ptr_equal(subscribe(&t, v4(1), "x*", NULL, 1, 5, &created), a);
    assert_false(created);
    assert_ptr_equal(a->group, g);
    assert_false(a->need_full); /* a renewal is not a join */
    assert_true(a->expires == 15.0);
    subscribe(&t, v4(1), "y*", NULL, 1, 6, &created);
    assert_false(created);
    assert_int_equal(sub_count(&t), 1);
    assert_int_equal(sub_group_count(&t), 1); /* the old group went with its last member */
    assert_string_equal(a->group->filters[0].text, "y*");
    assert_true(a->need_full);
    assert_int_equal(a->group->n_new, 1);
    sub_table_close(&t);
}

static void the_limit_is_exact_and_renewal_at_the_limit_works(void **state)
{
    (void)state;
    struct sub_table t;
    assert_int_equal(sub_table_init(&t, 3), 0);
    for (uint16_t p = 1; p <= 3; p++) {
        subscribe(&t, v4(p), NULL, NULL, 1, 0, NULL);
    }
    struct netaddr a = v4(4);
    struct subscriber *s;
    bool created;
    assert_int_equal(sub_subscribe(&t, empty_store(), &a, NULL, 0, NULL, 0, 1, MSG_SPACE_WORLD,
                                   false, 0, 10, &s, &created),
                     UV_ENOSPC);
    subscribe(&t, v4(2), NULL, NULL, 1, 1, &created);
    assert_false(created);
    assert_int_equal(sub_count(&t), 3);
    sub_table_close(&t);
}

static void expiry_takes_the_oldest_first_and_renewal_postpones_it(void **state)
{
    (void)state;
    struct sub_table t;
    assert_int_equal(sub_table_init(&t, 10), 0);
    subscribe(&t, v4(1), NULL, NULL, 1, 0, NULL);
    subscribe(&t, v4(2), NULL, NULL, 1, 1, NULL);
    subscribe(&t, v4(3), NULL, NULL, 1, 2, NULL);
    subscribe(&t, v4(1), NULL, NULL, 1, 3, NULL); /* renewed: now expires at 13 */
    assert_int_equal(sub_expire(&t, 10.5), 0);
    assert_int_equal(sub_expire(&t, 11.0), 1); /* port 2: expires exactly at 11 */
    struct netaddr a2 = v4(2), a3 = v4(3), a1 = v4(1);
    assert_null(sub_find(&t, &a2));
    assert_non_null(sub_find(&t, &a3));
    assert_int_equal(sub_expire(&t, 12.5), 1);
    assert_non_null(sub_find(&t, &a1));
    assert_int_equal(sub_expire(&t, 100), 1);
    assert_int_equal(sub_count(&t), 0);
    assert_int_equal(sub_group_count(&t), 0);
    sub_table_close(&t);
}

static void addresses_differ_by_family_port_and_scope(void **state)
{
    (void)state;
    struct sub_table t;
    assert_int_equal(sub_table_init(&t, 10), 0);
    struct subscriber *a = subscribe(&t, v6(7, 0), NULL, NULL, 1, 0, NULL);
    struct subscriber *b = subscribe(&t, v6(7, 2), NULL, NULL, 1, 0, NULL);
    struct subscriber *c = subscribe(&t, v4(7), NULL, NULL, 1, 0, NULL);
    assert_ptr_not_equal(a, b);
    assert_ptr_not_equal(a, c);
    struct netaddr q = v6(7, 2);
    assert_ptr_equal(sub_find(&t, &q), b);
    struct sockaddr_un_like {
        sa_family_t family;
        char path[20];
    } un = {.family = AF_UNIX};
    struct netaddr bad;
    assert_int_equal(netaddr_set(&bad, (const struct sockaddr *)(const void *)&un),
                     UV_EAFNOSUPPORT);
    sub_table_close(&t);
}

static void many_subscribers_grow_the_index_and_recycle(void **state)
{
    (void)state;
    struct sub_table t;
    assert_int_equal(sub_table_init(&t, 1000), 0);
    for (int round = 0; round < 3; round++) {
        for (uint16_t p = 1; p <= 500; p++) {
            subscribe(&t, v4(p), p % 2 ? "odd" : "even", NULL, 1 + p % 3, 0, NULL);
        }
        assert_int_equal(sub_count(&t), 500);
        assert_int_equal(sub_group_count(&t), 6);
        for (uint16_t p = 1; p <= 500; p++) {
            struct netaddr a = v4(p);
            struct subscriber *s = sub_find(&t, &a);
            assert_non_null(s);
            assert_int_equal(s->group->every, 1 + p % 3);
            if (p % 5 == 0 || round == 2) {
                sub_unsubscribe(&t, s);
            }
        }
    }
    assert_int_equal(sub_count(&t), 0);
    sub_table_close(&t);
    sub_table_close(&t); /* closing twice is harmless */
}

static void globs_match_with_fnmatch_and_star_matches_everything(void **state)
{
    (void)state;
    struct sub_table t;
    assert_int_equal(sub_table_init(&t, 10), 0);
    struct subscriber *a = subscribe(&t, v4(1), "arm/*", "player-?", 1, 0, NULL);
    assert_true(sub_group_matches(a->group, "arm/wrist", 9));
    assert_true(sub_group_matches(a->group, "arm/a/b", 7)); /* '*' crosses '/' (flags 0) */
    assert_true(sub_group_matches(a->group, "player-7", 8));
    assert_false(sub_group_matches(a->group, "player-10", 9));
    assert_false(sub_group_matches(a->group, "leg/knee", 8));
    struct subscriber *b = subscribe(&t, v4(2), "*", "x", 1, 0, NULL);
    assert_true(b->group->match_all);
    struct subscriber *c = subscribe(&t, v4(3), NULL, NULL, 1, 0, NULL);
    assert_true(c->group->match_all);
    assert_true(sub_group_matches(c->group, "anything", 8));
    sub_table_close(&t);
}

static void the_interval_is_ceil_of_tick_hz_over_hz(void **state)
{
    (void)state;
    assert_int_equal(sub_every(60, 0), 1);
    assert_int_equal(sub_every(60, 60), 1);
    assert_int_equal(sub_every(60, 1000), 1);
    assert_int_equal(sub_every(60, 30), 2);
    assert_int_equal(sub_every(60, 29.9), 3);
    assert_int_equal(sub_every(100, 30), 4);
    assert_int_equal(sub_every(60, 1), 60);
    assert_int_equal(sub_every(60, 0.001), 60000);
    assert_int_equal(sub_every(60, -1), 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_same_filter_set_and_interval_share_one_group),
        cmocka_unit_test(a_renewal_keeps_the_group_and_a_changed_filter_moves_it),
        cmocka_unit_test(the_limit_is_exact_and_renewal_at_the_limit_works),
        cmocka_unit_test(expiry_takes_the_oldest_first_and_renewal_postpones_it),
        cmocka_unit_test(addresses_differ_by_family_port_and_scope),
        cmocka_unit_test(many_subscribers_grow_the_index_and_recycle),
        cmocka_unit_test(globs_match_with_fnmatch_and_star_matches_everything),
        cmocka_unit_test(the_interval_is_ceil_of_tick_hz_over_hz),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
