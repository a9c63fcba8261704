/* tests/integration/cli/test_cli_nameset.c: unit tests (cmocka) of list's set of names printed:
 * each name counts once however often it is added, across growth, and bad lengths are refused. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "nameset.h"

static void a_name_is_new_once_and_a_known_one_after(void **state)
{
    (void)state;
    struct nameset s;
    nameset_init(&s);
    assert_int_equal(nameset_add(&s, "arm/wrist", 9), 1);
    assert_int_equal(nameset_add(&s, "arm/wrist", 9), 0);
    assert_int_equal(nameset_add(&s, "arm/wris", 8), 1);           /* a prefix is another name */
    assert_int_equal(nameset_add(&s, "arm/wrist-and-more", 9), 0); /* only len bytes count */
    assert_int_equal(s.count, 2);
    nameset_close(&s);
    assert_int_equal(s.count, 0);
    nameset_close(&s); /* closing twice, or a set that never allocated, is fine */
}

static void names_stay_known_as_the_set_grows(void **state)
{
    (void)state;
    struct nameset s;
    char name[MSG_NAME_MAX + 1];
    nameset_init(&s);
    for (int i = 0; i < 5000; i++) {
        int n = snprintf(name, sizeof name, "grow/%05d", i);
        assert_int_equal(nameset_add(&s, name, (size_t)n), 1);
    }
    for (int i = 0; i < 5000; i += 7) {
        int n = snprintf(name, sizeof name, "grow/%05d", i);
        assert_int_equal(nameset_add(&s, name, (size_t)n), 0);
    }
    assert_int_equal(s.count, 5000);
    assert_true(s.cap >= 2 * s.count);
    nameset_close(&s);
}

static void lengths_outside_one_to_the_name_limit_are_refused(void **state)
{
    (void)state;
    struct nameset s;
    char name[MSG_NAME_MAX + 2];
    memset(name, 'a', sizeof name);
    nameset_init(&s);
    assert_int_equal(nameset_add(&s, name, 0), -1);
    assert_int_equal(nameset_add(&s, name, MSG_NAME_MAX + 1), -1);
    assert_int_equal(nameset_add(&s, name, MSG_NAME_MAX), 1);
    assert_int_equal(nameset_add(&s, name, MSG_NAME_MAX), 0);
    assert_int_equal(s.count, 1);
    nameset_close(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_name_is_new_once_and_a_known_one_after),
        cmocka_unit_test(names_stay_known_as_the_set_grows),
        cmocka_unit_test(lengths_outside_one_to_the_name_limit_are_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
