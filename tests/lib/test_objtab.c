/* tests/lib/test_objtab.c: liborient's table of objects by name (lib/objtab.h): lookup,
 * growth, the sorted walk, deletion that keeps every probe chain whole, entries of the caller's
 * size. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "objtab.h"

struct entry {
    struct objtab_key key;
    uint64_t value;
    char tail[40]; /* an entry bigger than the key, copied whole when the table grows */
};

static void put(struct objtab *t, int i)
{
    char name[32];
    bool created;
    int n = snprintf(name, sizeof name, "obj/%04d", i);
    struct entry *e = objtab_get(t, name, (size_t)n, &created);
    assert_non_null(e);
    assert_true(created);
    assert_int_equal(e->value, 0); /* a new entry is zeroed but for its key */
    e->value = (uint64_t)i;
    snprintf(e->tail, sizeof e->tail, "tail %d", i);
}

static struct entry *find(const struct objtab *t, int i)
{
    char name[32];
    int n = snprintf(name, sizeof name, "obj/%04d", i);
    return objtab_find(t, name, (size_t)n);
}

static void the_table_finds_grows_and_walks_sorted(void **state)
{
    (void)state;
    struct objtab t;
    bool created;
    objtab_init(&t, sizeof(struct entry));
    for (int i = 0; i < 1000; i++)
        put(&t, (i * 7919) % 1000);
    assert_int_equal(t.count, 1000);
    assert_true(t.cap >= 2000); /* at most half full */
    struct entry *e = objtab_get(&t, "obj/0123", 8, &created);
    assert_false(created);
    assert_int_equal(e->value, 123);
    assert_string_equal(e->key.name, "obj/0123");
    assert_string_equal(e->tail, "tail 123");
    assert_null(objtab_get(&t, "", 0, &created));
    assert_null(objtab_find(&t, "obj/x", 5));
    void **all = malloc(t.count * sizeof *all);
    assert_non_null(all);
    assert_int_equal(objtab_sorted(&t, all), 1000);
    for (int i = 0; i < 1000; i++)
        assert_int_equal(((struct entry *)all[i])->value, i);
    free(all);
    objtab_close(&t);
    assert_int_equal(t.count, 0);
    assert_null(objtab_find(&t, "obj/0123", 8));
}

static void deleting_keeps_every_other_entry_findable(void **state)
{
    (void)state;
    struct objtab t;
    objtab_init(&t, sizeof(struct entry));
    for (int i = 0; i < 500; i++)
        put(&t, i);
    for (int i = 0; i < 500; i += 3) /* every third: holes in the middle of clusters */
        objtab_del(&t, find(&t, i));
    assert_int_equal(t.count, 500 - 167);
    for (int i = 0; i < 500; i++) {
        struct entry *e = find(&t, i);
        if (i % 3 == 0) {
            assert_null(e);
        } else {
            assert_non_null(e);
            assert_int_equal(e->value, i);
        }
    }
    size_t walked = 0;
    for (size_t i = 0; i < t.cap; i++)
        walked += objtab_slot(&t, i) != NULL;
    assert_int_equal(walked, t.count);
    assert_null(objtab_slot(&t, t.cap));
    objtab_close(&t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_table_finds_grows_and_walks_sorted),
        cmocka_unit_test(deleting_keeps_every_other_entry_findable),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
