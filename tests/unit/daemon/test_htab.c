/* tests/unit/daemon/test_htab.c: the daemon's hash table (daemon/htab.h): keyed hashing, lookup
 * by hash and key, removal, and incremental growth that moves a bounded number of buckets per
 * call while every key stays findable. A seeded random workload is checked against a plain
 * array. */
#include "testutil.h"

#include <stdlib.h>
#include <string.h>
#include <uv.h>

#include "htab.h"

struct item {
    uint32_t key;
    bool in;
    struct htab_node node;
};

static bool item_equal(const struct htab_node *n, const void *key)
{
    return htab_data(n, struct item, node)->key == *(const uint32_t *)key;
}

static uint64_t hash_of(const struct htab *t, uint32_t key)
{
    return htab_hash(t, &key, sizeof key);
}

static struct item *find(const struct htab *t, uint32_t key)
{
    struct htab_node *n = htab_find(t, hash_of(t, key), item_equal, &key);
    return n ? htab_data(n, struct item, node) : NULL;
}

static void put(struct htab *t, struct item *it)
{
    it->node.hash = hash_of(t, it->key);
    htab_insert(t, &it->node);
    it->in = true;
}

static void init_rounds_up_to_a_power_of_two_and_refuses_huge_sizes(void **state)
{
    (void)state;
    struct htab t;
    assert_int_equal(htab_init(&t, 0), 0);
    assert_int_equal(t.size[0], HTAB_MIN_BUCKETS);
    htab_close(&t);
    assert_int_equal(htab_init(&t, 100), 0);
    assert_int_equal(t.size[0], 128);
    htab_close(&t);
    assert_int_equal(htab_init(&t, UINT32_MAX), UV_EINVAL);
    htab_close(&t);
    htab_close(NULL);
}

static void keys_are_hashed_under_a_random_key_and_never_to_zero(void **state)
{
    (void)state;
    struct htab a, b;
    assert_int_equal(htab_init(&a, 0), 0);
    assert_int_equal(htab_init(&b, 0), 0);
    const char name[] = "arm/wrist";
    assert_true(htab_hash(&a, name, 9) == htab_hash(&a, name, 9));
    assert_true(htab_hash(&a, name, 9) != htab_hash(&b, name, 9)); /* 2^-64 to fail */
    for (uint32_t i = 0; i < 10000; i++)
        assert_true(hash_of(&a, i) != 0);
    htab_close(&a);
    htab_close(&b);
}

static void inserted_keys_are_found_and_removed_ones_are_not(void **state)
{
    (void)state;
    struct htab t;
    struct item it[3] = {{.key = 1}, {.key = 2}, {.key = 3}};
    assert_int_equal(htab_init(&t, 0), 0);
    for (int i = 0; i < 3; i++)
        put(&t, &it[i]);
    assert_int_equal(htab_count(&t), 3);
    assert_ptr_equal(find(&t, 2), &it[1]);
    htab_remove(&t, &it[1].node);
    assert_null(find(&t, 2));
    assert_ptr_equal(find(&t, 1), &it[0]);
    assert_ptr_equal(find(&t, 3), &it[2]);
    assert_null(find(&t, 4));
    assert_int_equal(htab_count(&t), 2);
    htab_close(&t);
}

static void equal_hashes_with_different_keys_are_told_apart_by_the_key(void **state)
{
    (void)state;
    struct htab t;
    struct item a = {.key = 10}, b = {.key = 20};
    assert_int_equal(htab_init(&t, 0), 0);
    a.node.hash = b.node.hash = 12345; /* a forced collision */
    htab_insert(&t, &a.node);
    htab_insert(&t, &b.node);
    uint32_t k = 20;
    assert_ptr_equal(htab_find(&t, 12345, item_equal, &k), &b.node);
    k = 10;
    assert_ptr_equal(htab_find(&t, 12345, item_equal, &k), &a.node);
    htab_close(&t);
}

/* Growth never moves more than a step's worth of buckets per call, finishes before the next
 * growth is due, and every key stays findable while both arrays are in use. */
static void growth_is_incremental_and_keeps_every_key(void **state)
{
    (void)state;
    enum { N = 20000 };
    struct htab t;
    struct item *items = calloc(N, sizeof *items);
    assert_non_null(items);
    assert_int_equal(htab_init(&t, 0), 0);
    bool grew = false;
    for (uint32_t i = 0; i < N; i++) {
        items[i].key = i * 7919u;
        uint32_t before = t.moved, size_before = t.size[0];
        bool growing_before = htab_growing(&t);
        put(&t, &items[i]);
        if (growing_before && htab_growing(&t))
            assert_true(t.moved - before <= HTAB_REHASH_STEP + HTAB_REHASH_EMPTY_VISITS);
        if (htab_growing(&t)) {
            grew = true;
            /* A growth starts only once the previous one has finished. */
            assert_true(t.size[1] == 2 * t.size[0]);
        }
        assert_true(t.size[0] >= size_before);
        if (i % 997 == 0 || htab_growing(&t)) {
            for (uint32_t j = 0; j <= i; j += 1 + i / 64)
                assert_ptr_equal(find(&t, items[j].key), &items[j]);
        }
    }
    assert_true(grew);
    assert_true(t.size[0] >= N * 4 / 3 / 2); /* the load stayed bounded */
    for (uint32_t i = 0; i < N; i++)
        assert_ptr_equal(find(&t, items[i].key), &items[i]);
    htab_close(&t);
    free(items);
}

/* Random inserts, removes and lookups against a plain array of what is in. */
static void a_random_workload_agrees_with_a_plain_array(void **state)
{
    (void)state;
    enum { N = 4096, OPS = 200000 };
    struct rng r = {20261215};
    struct htab t;
    struct item *items = calloc(N, sizeof *items);
    assert_non_null(items);
    assert_int_equal(htab_init(&t, 0), 0);
    uint32_t in = 0;
    for (uint32_t i = 0; i < N; i++)
        items[i].key = i * 2654435761u; /* distinct for every i below 2^32 */
    for (int op = 0; op < OPS; op++) {
        struct item *it = &items[rng_below(&r, N)];
        switch (rng_below(&r, 3)) {
        case 0:
            if (!it->in) {
                put(&t, it);
                in++;
            }
            break;
        case 1:
            if (it->in) {
                htab_remove(&t, &it->node);
                it->in = false;
                in--;
            }
            break;
        default:
            assert_ptr_equal(find(&t, it->key), it->in ? it : NULL);
        }
        assert_int_equal(htab_count(&t), in);
    }
    for (uint32_t i = 0; i < N; i++)
        assert_ptr_equal(find(&t, items[i].key), items[i].in ? &items[i] : NULL);
    htab_close(&t);
    free(items);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(init_rounds_up_to_a_power_of_two_and_refuses_huge_sizes),
        cmocka_unit_test(keys_are_hashed_under_a_random_key_and_never_to_zero),
        cmocka_unit_test(inserted_keys_are_found_and_removed_ones_are_not),
        cmocka_unit_test(equal_hashes_with_different_keys_are_told_apart_by_the_key),
        cmocka_unit_test(growth_is_incremental_and_keeps_every_key),
        cmocka_unit_test(a_random_workload_agrees_with_a_plain_array),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
