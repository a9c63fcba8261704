/* tests/unit/daemon/test_removed.c: the log of removed names (daemon/removed.h): order, trim,
 * the REMOVED_MAX bound (a slow group and a flood of deletes cannot grow it for ever) and the
 * lost mark that makes the groups behind a given-way entry take a full frame. */
#include "testutil.h"

#include <stdio.h>

#include "removed.h"

static void entries_come_out_oldest_first_and_trim_by_tick(void **state)
{
    (void)state;
    struct removed_log r;
    removed_init(&r);
    assert_true(removed_add(&r, 1, "a", 1));
    assert_true(removed_add(&r, 2, "b", 1));
    assert_true(removed_add(&r, 2, "c", 1));
    assert_int_equal(removed_count(&r), 3);
    assert_string_equal(removed_at(&r, 0)->name, "a");
    removed_trim(&r, 1);
    assert_int_equal(removed_count(&r), 2);
    assert_string_equal(removed_at(&r, 0)->name, "b");
    assert_null(removed_at(&r, 2));
    assert_false(removed_lost_since(&r, 0));
    removed_close(&r);
    removed_close(NULL);
}

static void the_log_is_bounded_and_what_gives_way_is_marked_lost(void **state)
{
    (void)state;
    struct removed_log r;
    removed_init(&r);
    char name[16];
    for (uint64_t i = 1; i <= REMOVED_MAX + 100; i++) {
        snprintf(name, sizeof name, "n%llu", (unsigned long long)i);
        assert_true(removed_add(&r, i, name, strlen(name)));
        assert_true(removed_count(&r) <= REMOVED_MAX);
    }
    assert_int_equal(removed_count(&r), REMOVED_MAX);
    assert_string_equal(removed_at(&r, 0)->name, "n101"); /* the oldest 100 gave way */
    assert_true(removed_lost_since(&r, 99));              /* a group behind them: full frame */
    assert_false(removed_lost_since(&r, 100));            /* one that framed after them: deltas */
    removed_close(&r);
}

static void a_name_that_cannot_be_kept_is_marked_lost(void **state)
{
    (void)state;
    struct removed_log r;
    removed_init(&r);
    assert_false(removed_add(&r, 7, "", 0));
    assert_true(removed_lost_since(&r, 6));
    assert_false(removed_lost_since(&r, 7));
    removed_close(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(entries_come_out_oldest_first_and_trim_by_tick),
        cmocka_unit_test(the_log_is_bounded_and_what_gives_way_is_marked_lost),
        cmocka_unit_test(a_name_that_cannot_be_kept_is_marked_lost),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
