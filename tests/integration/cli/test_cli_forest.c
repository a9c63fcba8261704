/* tests/integration/cli/test_cli_forest.c: unit tests (cmocka) of tree's forest (client/forest.h):
 * print order and depths, objects whose parent is not in the forest, and what a lying daemon
 * could send: duplicate names, cycles of parents, a chain far longer than orientd allows. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "forest.h"

/* Adds name under parent (NULL: a root) at position (x, 0, 0). */
static void add(struct forest *f, const char *name, const char *parent, double x)
{
    struct msg_frame_entry e = {
        .name = name,
        .name_len = strlen(name),
        .q = {1, 0, 0, 0},
        .has_p = true,
        .p = {x, 0, 0},
        .parent = parent ? MSG_PARENT_NAME : MSG_PARENT_KEEP,
        .parent_name = parent,
        .parent_len = parent ? strlen(parent) : 0,
    };
    assert_int_equal(forest_add(f, &e), 0);
}

/* The forest in print order as "depth:name[!]" joined by spaces ('!': an orphan root). */
static void order_of(const struct forest *f, char *out, size_t cap)
{
    size_t len = 0;
    out[0] = '\0';
    for (size_t i = 0; i < f->n && len < cap; i++) {
        const struct forest_node *o = &f->nodes[i];
        len += (size_t)snprintf(out + len, cap - len, "%s%u:%s%s", i ? " " : "", (unsigned)o->depth,
                                o->name, o->orphan ? "!" : "");
    }
}

static void roots_come_first_and_children_follow_their_parent_sorted_by_name(void **state)
{
    (void)state;
    struct forest f;
    char got[512];
    forest_init(&f);
    add(&f, "b", NULL, 1);
    add(&f, "a/zeta", "a", 2);
    add(&f, "a", NULL, 3);
    add(&f, "a/alpha/tip", "a/alpha", 4);
    add(&f, "a/alpha", "a", 5);
    add(&f, "b/x", "b", 6);
    assert_int_equal(forest_sort(&f), 0);
    order_of(&f, got, sizeof got);
    assert_string_equal(got, "0:a 1:a/alpha 2:a/alpha/tip 1:a/zeta 0:b 1:b/x");
    assert_true(f.nodes[2].p.x == 4); /* each node keeps its own pose */
    assert_string_equal(f.nodes[2].parent, "a/alpha");
    assert_string_equal(f.nodes[0].parent, "");
    forest_close(&f);
}

static void an_object_whose_parent_is_missing_is_an_orphan_root(void **state)
{
    (void)state;
    struct forest f;
    char got[512];
    forest_init(&f);
    add(&f, "arm/upper", "arm", 0);
    add(&f, "arm/upper/lower", "arm/upper", 0);
    add(&f, "arm/cam", "arm", 0);
    add(&f, "self", "self", 0); /* its own parent: never from orientd; printed as an orphan */
    assert_int_equal(forest_sort(&f), 0);
    order_of(&f, got, sizeof got);
    assert_string_equal(got, "0:arm/cam! 0:arm/upper! 1:arm/upper/lower 0:self!");
    forest_close(&f);
}

static void a_cycle_is_broken_at_its_first_name_and_each_node_printed_once(void **state)
{
    (void)state;
    struct forest f;
    char got[512];
    forest_init(&f);
    add(&f, "c", "b", 0);
    add(&f, "b", "a", 0);
    add(&f, "a", "c", 0);
    add(&f, "b/leaf", "b", 0);
    add(&f, "root", NULL, 0);
    add(&f, "root/k", "root", 0);
    assert_int_equal(forest_sort(&f), 0);
    order_of(&f, got, sizeof got);
    assert_string_equal(got, "0:root 1:root/k 0:a! 1:b 2:b/leaf 2:c");
    forest_close(&f);
}

static void a_name_given_twice_keeps_one_node(void **state)
{
    (void)state;
    struct forest f;
    char got[512];
    forest_init(&f);
    add(&f, "x", NULL, 1);
    add(&f, "x", NULL, 1);
    add(&f, "x/y", "x", 2);
    add(&f, "x/y", "x", 2);
    assert_int_equal(forest_sort(&f), 0);
    order_of(&f, got, sizeof got);
    assert_string_equal(got, "0:x 1:x/y");
    forest_close(&f);
}

static void a_chain_far_deeper_than_the_limit_is_walked_without_recursion(void **state)
{
    (void)state;
    enum { DEPTH = 200000 };
    struct forest f;
    char name[32], parent[32];
    forest_init(&f);
    for (int i = DEPTH - 1; i >= 0; i--) {
        snprintf(name, sizeof name, "n%07d", i);
        snprintf(parent, sizeof parent, "n%07d", i - 1);
        add(&f, name, i ? parent : NULL, 0);
    }
    assert_int_equal(forest_sort(&f), 0);
    assert_int_equal(f.n, DEPTH);
    for (size_t i = 0; i < f.n; i++)
        assert_int_equal(f.nodes[i].depth, i);
    forest_close(&f);
}

static void an_empty_forest_sorts_to_nothing_and_clear_keeps_the_memory(void **state)
{
    (void)state;
    struct forest f;
    forest_init(&f);
    assert_int_equal(forest_sort(&f), 0);
    assert_int_equal(f.n, 0);
    add(&f, "a", NULL, 0);
    forest_clear(&f);
    assert_int_equal(f.n, 0);
    assert_non_null(f.nodes);
    forest_close(&f);
    assert_null(f.nodes);
    forest_close(&f); /* twice: harmless */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(roots_come_first_and_children_follow_their_parent_sorted_by_name),
        cmocka_unit_test(an_object_whose_parent_is_missing_is_an_orphan_root),
        cmocka_unit_test(a_cycle_is_broken_at_its_first_name_and_each_node_printed_once),
        cmocka_unit_test(a_name_given_twice_keeps_one_node),
        cmocka_unit_test(a_chain_far_deeper_than_the_limit_is_walked_without_recursion),
        cmocka_unit_test(an_empty_forest_sorts_to_nothing_and_clear_keeps_the_memory),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
