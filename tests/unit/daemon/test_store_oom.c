/* tests/unit/daemon/test_store_oom.c: out-of-memory behaviour of the state modules, SQLite
 * style: run a scenario failing the Nth allocation, for N = 0, 1, 2, ... until it completes
 * without a failure, and check each time that the failing call reports it as documented and
 * leaves its structure usable and consistent. Leaks show up in the sanitizer build.
 *
 * The executable links with -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc (see
 * CMakeLists.txt), so only calls from our static code (the test and orientd_state) come here;
 * cmocka and the C library allocate normally. The countdown is the one mutable global: a fault
 * injector has no other way in. */
#include "testutil.h"

#include <uv.h>

#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "interp.h"
#include "smooth.h"
#include "source.h"

void *__real_malloc(size_t n);
void *__real_calloc(size_t n, size_t size);
void *__real_realloc(void *p, size_t n);
void *__wrap_malloc(size_t n);
void *__wrap_calloc(size_t n, size_t size);
void *__wrap_realloc(void *p, size_t n);

static long fail_countdown = -1; /* the allocation that fails: 0 = the next; < 0 = none */
static long failures;            /* failures injected so far */

static bool inject(void)
{
    if (fail_countdown < 0)
        return false;
    if (fail_countdown-- > 0)
        return false;
    failures++;
    return true;
}

void *__wrap_malloc(size_t n)
{
    return inject() ? NULL : __real_malloc(n);
}

void *__wrap_calloc(size_t n, size_t size)
{
    return inject() ? NULL : __real_calloc(n, size);
}

void *__wrap_realloc(void *p, size_t n)
{
    return inject() ? NULL : __real_realloc(p, n);
}

/* Creates objects until 300 exist (two dense and two index doublings), puts every tenth in
 * interp mode (a history each), removes a few and recreates them from the free list. Every call
 * that fails must say so and leave the store as it was. */
static void store_scenario(void)
{
    struct store s;
    struct smooth_config c;
    char name[16];
    smooth_config_default(&c);
    if (store_init(&s, 1000) != 0) {
        store_close(&s);
        return;
    }
    for (int i = 0; i < 300; i++) {
        struct store_object *o = NULL;
        bool created = true;
        snprintf(name, sizeof name, "o%d", i);
        uint32_t before = store_count(&s);
        int e = store_get_or_create(&s, name, strlen(name), i, &o, &created);
        if (e != 0) {
            assert_int_equal(e, UV_ENOMEM);
            assert_false(created);
            assert_int_equal(store_count(&s), before);
            assert_null(store_find(&s, name, strlen(name)));
            continue;
        }
        struct smooth_update u = {.op = SMOOTH_SET,
                                  .q = quat_z(i),
                                  .mode = i % 10 ? MSG_MODE_DEFAULT : MSG_MODE_INTERP,
                                  .sample_t = i};
        e = smooth_apply(&c, &s, o, &u, i, 1);
        if (e != 0) {
            assert_int_equal(e, UV_ENOMEM);
            assert_int_equal(o->updates, 0); /* unchanged */
            assert_null(o->history);
            store_remove(&s, o); /* what the server does with a new object it cannot use */
        }
    }
    for (uint32_t i = 0; i < store_count(&s); i++)
        assert_ptr_equal(store_find(&s, store_at(&s, i)->name, store_at(&s, i)->name_len),
                         store_at(&s, i));
    for (int i = 0; i < 20 && store_count(&s) > 0; i++)
        store_remove(&s, store_at(&s, 0));
    for (int i = 0; i < 20; i++) { /* served by the free list: no allocation, cannot fail */
        struct store_object *o;
        bool created;
        snprintf(name, sizeof name, "again%d", i);
        assert_int_equal(store_get_or_create(&s, name, strlen(name), 0, &o, &created), 0);
    }
    store_close(&s);
}

static void store_survives_every_failed_allocation(void **state)
{
    (void)state;
    long n = 0;
    for (;; n++) {
        failures = 0;
        fail_countdown = n;
        store_scenario();
        fail_countdown = -1;
        if (failures == 0)
            break;
    }
    assert_true(n > 10); /* the scenario did allocate: init, growth, objects, histories */
}

/* Adds 200 sources (index growth) into a table of 150 (recycling), with failures anywhere. */
static void source_scenario(void)
{
    struct source_table t;
    if (source_table_init(&t, 150, 10) != 0) {
        source_table_close(&t);
        return;
    }
    for (int i = 0; i < 200; i++) {
        struct sockaddr_in a;
        memset(&a, 0, sizeof a);
        a.sin_family = AF_INET;
        a.sin_port = htons((uint16_t)(1000 + i));
        a.sin_addr.s_addr = htonl(0x7f000001);
        uint32_t before = source_count(&t);
        struct source *src = source_lookup_or_add(&t, NA(a), i);
        if (src == NULL) {
            assert_int_equal(source_count(&t), before);
            continue;
        }
        assert_true(source_take_token(&t, src, i));
        assert_ptr_equal(source_lookup_or_add(&t, NA(a), i), src);
    }
    assert_true(source_count(&t) <= 150);
    source_table_close(&t);
}

static void the_source_table_survives_every_failed_allocation(void **state)
{
    (void)state;
    long n = 0;
    for (;; n++) {
        failures = 0;
        fail_countdown = n;
        source_scenario();
        fail_countdown = -1;
        if (failures == 0)
            break;
    }
    assert_true(n > 10);
}

/* The update path's order (daemon/handle.c handle_update): check the seq, apply, record the seq
 * only once applied. An interp update whose history cannot be allocated must leave its seq usable:
 * the same update sent again (a retry after the internal error) is applied. */
static void an_update_that_runs_out_of_memory_does_not_use_up_its_seq(void **state)
{
    (void)state;
    struct store s;
    struct smooth_config c;
    struct store_object *o;
    bool created;
    smooth_config_default(&c);
    assert_int_equal(store_init(&s, 10), 0);
    assert_int_equal(store_get_or_create(&s, "a", 1, 0, &o, &created), 0);
    struct smooth_update u = {.op = SMOOTH_SET, .q = quat_z(1), .sample_t = 1};
    assert_true(store_seq_newer(o, 7, 1));
    assert_int_equal(smooth_apply(&c, &s, o, &u, 1, 1), 0); /* follow: no history */
    store_seq_record(o, 7, 1);

    u.mode = MSG_MODE_INTERP;
    u.sample_t = 2;
    assert_true(store_seq_newer(o, 7, 2));
    failures = 0;
    fail_countdown = 0; /* the history's allocation fails */
    int e = smooth_apply(&c, &s, o, &u, 2, 2);
    fail_countdown = -1;
    assert_int_equal(failures, 1);
    assert_int_equal(e, UV_ENOMEM);
    assert_int_equal(o->updates, 1);
    assert_true(store_seq_newer(o, 7, 2)); /* the retry is not stale */
    assert_int_equal(smooth_apply(&c, &s, o, &u, 2.1, 3), 0);
    store_seq_record(o, 7, 2);
    assert_false(store_seq_newer(o, 7, 2));
    assert_int_equal(o->mode, MSG_MODE_INTERP);
    store_close(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(store_survives_every_failed_allocation),
        cmocka_unit_test(the_source_table_survives_every_failed_allocation),
        cmocka_unit_test(an_update_that_runs_out_of_memory_does_not_use_up_its_seq),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
