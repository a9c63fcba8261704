/* tests/unit/daemon/test_store.c: the object store (daemon/store.h): lookup, growth, limits,
 * removal and recycling, the seq table, and the MOVING, CHANGED and LRU orders. */
#include "testutil.h"

#include <stdio.h>
#include <string.h>

#include <uv.h>

#include "interp.h"
#include "store.h"

/* Half the serial space (RFC 1982): this far apart is neither newer nor older. */
#define SERIAL_HALF UINT32_C(0x80000000)

static struct store_object *create(struct store *s, const char *name, double now)
{
    struct store_object *o = NULL;
    bool created = false;
    assert_int_equal(store_get_or_create(s, name, strlen(name), now, &o, &created), 0);
    assert_true(created);
    return o;
}

/* Every structural invariant the store promises, checked by walking everything. */
static void check_invariants(const struct store *s)
{
    uint32_t n = store_count(s), moving = 0, lru = 0;
    for (uint32_t i = 0; i < n; i++) {
        struct store_object *o = store_at(s, i);
        assert_non_null(o);
        assert_int_equal(o->index, i);
        assert_ptr_equal(store_find(s, o->name, o->name_len), o);
        moving += store_is_moving(o);
    }
    assert_null(store_at(s, n));
    for (struct store_object *o = store_moving_first(s); o; o = store_moving_next(s, o))
        assert_true(store_is_moving(o)), moving--;
    assert_int_equal(moving, 0);
    double last = -INFINITY;
    for (struct store_object *o = store_oldest(s); o; o = store_lru_newer(s, o)) {
        assert_true(o->updated >= last);
        last = o->updated;
        lru++;
    }
    assert_int_equal(lru, n);
    uint64_t tick = UINT64_MAX;
    for (struct store_object *o = store_changed_newest(s); o; o = store_changed_older(s, o)) {
        assert_true(o->shown_tick != 0 && o->shown_tick <= tick);
        tick = o->shown_tick;
    }
}

static void init_rejects_a_zero_object_limit(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 0), UV_EINVAL);
    store_close(&s);
}

static void a_new_store_is_empty(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    assert_int_equal(store_count(&s), 0);
    assert_int_equal(store_moving_count(&s), 0);
    assert_null(store_find(&s, "a", 1));
    assert_null(store_oldest(&s));
    assert_null(store_moving_first(&s));
    assert_null(store_changed_newest(&s));
    assert_null(store_at(&s, 0));
    store_close(&s);
}

static void a_created_object_is_found_and_starts_at_identity(void **state)
{
    (void)state;
    struct store s;
    struct store_object *o, *again;
    bool created;
    assert_int_equal(store_init(&s, 10), 0);
    assert_int_equal(store_get_or_create(&s, "arm/wrist", 9, 5.5, &o, &created), 0);
    assert_true(created);
    assert_string_equal(o->name, "arm/wrist");
    assert_int_equal(o->name_len, 9);
    assert_true(same_components(o->target, quat_identity()));
    assert_true(same_components(o->shown, quat_identity()));
    assert_true(o->updated == 5.5);
    assert_int_equal(o->updates, 0);
    assert_int_equal(o->shown_tick, 0);
    assert_int_equal(o->mode, MSG_MODE_FOLLOW);
    assert_false(store_is_moving(o));
    assert_null(o->history);
    assert_ptr_equal(store_find(&s, "arm/wrist", 9), o);
    assert_int_equal(store_get_or_create(&s, "arm/wrist", 9, 6.0, &again, &created), 0);
    assert_false(created);
    assert_ptr_equal(again, o);
    assert_true(o->updated == 5.5); /* finding is not an update */
    assert_int_equal(store_count(&s), 1);
    assert_ptr_equal(store_oldest(&s), o);
    store_close(&s);
}

static void names_are_compared_by_length_and_bytes(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *ab = create(&s, "ab", 0), *abc = create(&s, "abc", 0);
    assert_ptr_not_equal(ab, abc);
    assert_ptr_equal(store_find(&s, "abc", 2), ab); /* only len bytes count, no NUL needed */
    assert_ptr_equal(store_find(&s, "abc", 3), abc);
    assert_null(store_find(&s, "a", 1));
    assert_null(store_find(&s, "AB", 2));
    store_close(&s);
}

static void names_of_zero_or_more_than_64_bytes_are_refused(void **state)
{
    (void)state;
    struct store s;
    struct store_object *o = NULL;
    bool created;
    char name[STORE_NAME_MAX + 2];
    memset(name, 'n', sizeof name);
    assert_int_equal(store_init(&s, 10), 0);
    assert_int_equal(store_get_or_create(&s, name, 0, 0, &o, &created), UV_EINVAL);
    assert_int_equal(store_get_or_create(&s, name, STORE_NAME_MAX + 1, 0, &o, &created), UV_EINVAL);
    assert_null(store_find(&s, name, 0));
    assert_null(store_find(&s, name, STORE_NAME_MAX + 1));
    assert_int_equal(store_get_or_create(&s, name, STORE_NAME_MAX, 0, &o, &created), 0);
    assert_true(created);
    assert_int_equal(o->name_len, STORE_NAME_MAX);
    assert_int_equal(o->name[STORE_NAME_MAX], '\0');
    assert_ptr_equal(store_find(&s, name, STORE_NAME_MAX), o);
    assert_int_equal(store_count(&s), 1);
    store_close(&s);
}

/* The buckets the index has, counting the larger array while it grows (htab.h). */
static uint32_t buckets(const struct store *s)
{
    return htab_growing(&s->index) ? s->index.size[1] : s->index.size[0];
}

static void the_index_grows_and_keeps_every_object_findable(void **state)
{
    (void)state;
    struct store s;
    char name[32];
    const uint32_t n = 20000;
    assert_int_equal(store_init(&s, n), 0);
    assert_int_equal(buckets(&s), STORE_INDEX_MIN);
    for (uint32_t i = 0; i < n; i++) {
        snprintf(name, sizeof name, "obj-%u", i);
        create(&s, name, i);
        assert_true(s.count <= buckets(&s) / 4 * 3); /* load kept at or below 3/4 */
    }
    assert_true(buckets(&s) >= n * 4 / 3);
    for (uint32_t i = 0; i < n; i++) {
        snprintf(name, sizeof name, "obj-%u", i);
        struct store_object *o = store_find(&s, name, strlen(name));
        assert_non_null(o);
        assert_true(o->updated == (double)i);
    }
    check_invariants(&s);
    store_close(&s);
}

static void the_object_limit_allows_exactly_max_objects(void **state)
{
    (void)state;
    struct store s;
    struct store_object *o;
    bool created = true;
    assert_int_equal(store_init(&s, 3), 0);
    struct store_object *a = create(&s, "a", 0);
    create(&s, "b", 0);
    create(&s, "c", 0);
    assert_int_equal(store_get_or_create(&s, "d", 1, 0, &o, &created), UV_ENOSPC);
    assert_false(created);
    assert_int_equal(store_count(&s), 3);
    assert_null(store_find(&s, "d", 1));
    /* Existing names are still served at the limit. */
    assert_int_equal(store_get_or_create(&s, "b", 1, 0, &o, &created), 0);
    assert_false(created);
    store_remove(&s, a);
    assert_int_equal(store_get_or_create(&s, "d", 1, 0, &o, &created), 0);
    assert_true(created);
    check_invariants(&s);
    store_close(&s);
}

static void a_limit_of_one_object_holds_one(void **state)
{
    (void)state;
    struct store s;
    struct store_object *o;
    bool created;
    assert_int_equal(store_init(&s, 1), 0);
    create(&s, "only", 0);
    assert_int_equal(store_get_or_create(&s, "more", 4, 0, &o, &created), UV_ENOSPC);
    store_close(&s);
}

static void removing_moves_the_last_object_into_the_hole(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *a = create(&s, "a", 0);
    struct store_object *b = create(&s, "b", 1);
    struct store_object *c = create(&s, "c", 2);
    store_remove(&s, a);
    assert_int_equal(store_count(&s), 2);
    assert_null(store_find(&s, "a", 1));
    assert_ptr_equal(store_at(&s, 0), c);
    assert_int_equal(c->index, 0);
    assert_ptr_equal(store_at(&s, 1), b);
    assert_ptr_equal(store_oldest(&s), b);
    store_remove(&s, c); /* the last one: nothing moves */
    assert_ptr_equal(store_at(&s, 0), b);
    store_remove(&s, b);
    assert_int_equal(store_count(&s), 0);
    assert_null(store_oldest(&s));
    check_invariants(&s);
    store_close(&s);
}

static void a_removed_object_is_recycled_and_comes_back_clean(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *a = create(&s, "a", 0);
    a->target = quat_z(1);
    store_touch(&s, a, 1);
    assert_true(store_seq_accept(a, 7, 100));
    store_set_moving(&s, a, true);
    store_mark_changed(&s, a, 3);
    struct interp_history *history = store_history(&s, a);
    assert_non_null(history);
    interp_add(history, 1.0, quat_identity(), (vec3){0, 0, 0});
    store_remove(&s, a);
    assert_int_equal(s.free_count, 1);
    assert_int_equal(store_moving_count(&s), 0);
    assert_null(store_changed_newest(&s));

    struct store_object *b = create(&s, "bee", 9);
    assert_ptr_equal(b, a); /* no malloc: the free list served it */
    assert_int_equal(s.free_count, 0);
    assert_string_equal(b->name, "bee");
    assert_true(same_components(b->target, quat_identity()));
    assert_int_equal(b->updates, 0);
    assert_int_equal(b->shown_tick, 0);
    assert_false(store_is_moving(b));
    assert_true(store_seq_accept(b, 7, 1)); /* the old source record is gone */
    assert_ptr_equal(b->history, history);  /* the history is kept, and empty */
    assert_int_equal(interp_count(b->history), 0);
    check_invariants(&s);
    store_close(&s);
}

/* A seeded random mix of creates, finds and removes, checked against a plain array model. */
static void random_churn_matches_a_simple_model(void **state)
{
    (void)state;
    enum { NAMES = 600, LIMIT = 400, OPS = 30000 };
    struct store s;
    static struct store_object *model[NAMES];
    struct rng r = {0x570e};
    uint32_t live = 0;
    char name[16];
    memset(model, 0, sizeof model);
    assert_int_equal(store_init(&s, LIMIT), 0);
    for (int op = 0; op < OPS; op++) {
        uint32_t k = rng_below(&r, NAMES);
        snprintf(name, sizeof name, "n%u", k);
        size_t len = strlen(name);
        uint32_t what = rng_below(&r, 3);
        if (what == 0 && model[k] != NULL) {
            store_remove(&s, model[k]);
            model[k] = NULL;
            live--;
        } else if (what == 1) {
            assert_ptr_equal(store_find(&s, name, len), model[k]);
        } else {
            struct store_object *o;
            bool created;
            int e = store_get_or_create(&s, name, len, op, &o, &created);
            if (model[k] != NULL) {
                assert_int_equal(e, 0);
                assert_false(created);
                assert_ptr_equal(o, model[k]);
            } else if (live == LIMIT) {
                assert_int_equal(e, UV_ENOSPC);
            } else {
                assert_int_equal(e, 0);
                assert_true(created);
                model[k] = o;
                live++;
                if (rng_below(&r, 2))
                    store_set_moving(&s, o, true);
                store_mark_changed(&s, o, (uint64_t)op + 1);
            }
        }
        assert_int_equal(store_count(&s), live);
        if (op % 1000 == 0)
            check_invariants(&s);
    }
    check_invariants(&s);
    assert_true(store_count(&s) + s.free_count <= LIMIT); /* never more memory than the peak */
    store_close(&s);
}

static void touch_records_the_update_and_makes_the_object_newest(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *a = create(&s, "a", 1), *b = create(&s, "b", 2), *c = create(&s, "c", 3);
    assert_ptr_equal(store_oldest(&s), a);
    store_touch(&s, a, 4);
    assert_true(a->updated == 4);
    assert_int_equal(a->updates, 1);
    assert_ptr_equal(store_oldest(&s), b);
    assert_ptr_equal(store_lru_newer(&s, b), c);
    assert_ptr_equal(store_lru_newer(&s, c), a);
    assert_null(store_lru_newer(&s, a));
    store_touch(&s, a, 5); /* already newest */
    assert_int_equal(a->updates, 2);
    assert_ptr_equal(store_oldest(&s), b);
    check_invariants(&s);
    store_close(&s);
}

static void ttl_expiry_takes_objects_oldest_first_and_stops_at_a_fresh_one(void **state)
{
    (void)state;
    struct store s;
    char name[8];
    assert_int_equal(store_init(&s, 100), 0);
    for (int i = 0; i < 10; i++) {
        snprintf(name, sizeof name, "o%d", i);
        create(&s, name, i);
    }
    store_touch(&s, store_find(&s, "o0", 2), 20); /* o0 refreshed: survives */
    const double now = 25, ttl = 20;
    int removed = 0;
    struct store_object *o;
    while ((o = store_oldest(&s)) != NULL && now - o->updated > ttl) {
        store_remove(&s, o);
        removed++;
    }
    assert_int_equal(removed, 4); /* o1..o4: more than 20 s ago; o5 exactly 20 s: kept */
    assert_ptr_equal(store_oldest(&s), store_find(&s, "o5", 2));
    assert_non_null(store_find(&s, "o0", 2));
    check_invariants(&s);
    store_close(&s);
}

static void the_first_seq_from_a_source_is_accepted_and_then_only_newer_ones(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *o = create(&s, "a", 0);
    assert_true(store_seq_accept(o, 11, 500));
    assert_false(store_seq_accept(o, 11, 500)); /* equal: stale */
    assert_false(store_seq_accept(o, 11, 499)); /* older: stale */
    assert_true(store_seq_accept(o, 11, 501));
    assert_true(store_seq_accept(o, 11, 900)); /* gaps are fine */
    assert_false(store_seq_accept(o, 11, 501));
    store_close(&s);
}

/* STORE_SEQ_RESYNC seqs in a row far behind the record, each newer than the last, are a new
 * counter; a duplicate or a reorder within the gap never is, and nor is a far-behind run that
 * goes backwards. */
static void a_run_far_behind_the_record_resyncs_and_a_reorder_never_does(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *o = create(&s, "a", 0);
    store_seq_record(o, 11, 1000);
    for (uint32_t k = 0; k <= STORE_SEQ_RESYNC_GAP; k++)
        assert_false(store_seq_resync(o, 11, 1000 - k)); /* a duplicate, or within the gap */
    assert_false(store_seq_resync(o, 11, 5));
    assert_false(store_seq_resync(o, 11, 6));
    assert_true(store_seq_resync(o, 11, 7)); /* the third in a row: a new counter */
    store_seq_record(o, 11, 7);
    assert_true(store_seq_newer(o, 11, 8));
    assert_false(store_seq_newer(o, 11, 6)); /* the new counter is the reference now */
    /* A run that is not increasing starts over each time it goes back. */
    store_seq_record(o, 11, 5000);
    assert_false(store_seq_resync(o, 11, 300));
    assert_false(store_seq_resync(o, 11, 200));
    assert_false(store_seq_resync(o, 11, 100));
    assert_false(store_seq_resync(o, 11, 101));
    assert_true(store_seq_resync(o, 11, 102));
    /* Only the source's own record counts; an unknown source has no record to resync. */
    assert_false(store_seq_resync(o, 12, 1));
    assert_false(store_seq_resync(o, 0, 1));
    store_close(&s);
}

static void seq_wraps_from_the_largest_value_to_zero(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *o = create(&s, "a", 0);
    assert_true(store_seq_accept(o, 1, UINT32_MAX - 1));
    assert_true(store_seq_accept(o, 1, UINT32_MAX));
    assert_true(store_seq_accept(o, 1, 0));
    assert_true(store_seq_accept(o, 1, 1));
    assert_false(store_seq_accept(o, 1, UINT32_MAX)); /* now behind */
    store_close(&s);
}

static void seq_exactly_half_the_circle_ahead_is_stale(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *o = create(&s, "a", 0);
    assert_true(store_seq_accept(o, 1, 10));
    assert_false(store_seq_accept(o, 1, 10 + SERIAL_HALF));
    assert_true(store_seq_accept(o, 1, 10 + SERIAL_HALF - 1));
    store_close(&s);
}

static void each_source_has_its_own_seq(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *o = create(&s, "a", 0), *p = create(&s, "b", 0);
    assert_true(store_seq_accept(o, 1, 100));
    assert_true(store_seq_accept(o, 2, 5)); /* another source may be far behind */
    assert_false(store_seq_accept(o, 1, 50));
    assert_false(store_seq_accept(o, 2, 5));
    assert_true(store_seq_accept(p, 1, 50)); /* and another object is separate */
    store_close(&s);
}

static void a_fifth_source_evicts_the_least_recently_accepted_one(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *o = create(&s, "a", 0);
    for (uint64_t k = 1; k <= STORE_SEQ_SOURCES; k++)
        assert_true(store_seq_accept(o, k, 100));
    assert_true(store_seq_accept(o, 1, 101));  /* source 1 becomes the most recent */
    assert_false(store_seq_accept(o, 2, 100)); /* a stale check does not refresh source 2 */
    assert_true(store_seq_accept(o, 99, 100)); /* evicts source 2, the least recent */
    assert_true(store_seq_accept(o, 2, 1));    /* forgotten: anything is accepted */
    /* Sources 1, 99 and 2 are remembered; 3 was evicted by 2's return. */
    assert_false(store_seq_accept(o, 1, 101));
    assert_false(store_seq_accept(o, 99, 100));
    assert_false(store_seq_accept(o, 2, 1));
    assert_false(store_seq_accept(o, 4, 100));
    assert_true(store_seq_accept(o, 3, 1));
    store_close(&s);
}

static void a_zero_source_key_is_always_accepted_and_never_recorded(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *o = create(&s, "a", 0);
    assert_true(store_seq_accept(o, 0, 5));
    assert_true(store_seq_accept(o, 0, 5));
    assert_int_equal(o->seqs[0].source_key, 0);
    store_close(&s);
}

static void a_seq_check_alone_records_nothing(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *o = create(&s, "a", 0);
    assert_true(store_seq_newer(o, 1, 5));
    assert_true(store_seq_newer(o, 1, 5)); /* not used up: the update may still fail */
    assert_int_equal(o->seqs[0].source_key, 0);
    store_seq_record(o, 1, 5);
    assert_false(store_seq_newer(o, 1, 5));
    assert_false(store_seq_newer(o, 1, 4));
    assert_true(store_seq_newer(o, 1, 6));
    for (uint64_t k = 2; k <= STORE_SEQ_SOURCES; k++) /* sources 1..4 recorded, 4 newest */
        store_seq_record(o, k, 100);
    assert_false(store_seq_newer(o, 1, 5)); /* a check does not make source 1 the most recent */
    store_seq_record(o, 99, 100);           /* so a fifth source evicts it */
    assert_true(store_seq_newer(o, 1, 5));
    assert_false(store_seq_newer(o, 2, 100));
    store_seq_record(o, 0, 7); /* a zero key records nothing */
    assert_true(store_seq_newer(o, 0, 7));
    assert_int_not_equal(o->seqs[0].source_key, 0);
    store_close(&s);
}

static void the_moving_list_holds_exactly_the_objects_set_moving(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *a = create(&s, "a", 0), *b = create(&s, "b", 0), *c = create(&s, "c", 0);
    store_set_moving(&s, a, true);
    store_set_moving(&s, b, true);
    store_set_moving(&s, b, true); /* idempotent */
    assert_int_equal(store_moving_count(&s), 2);
    store_set_moving(&s, c, false); /* not on it: no-op */
    assert_int_equal(store_moving_count(&s), 2);
    int seen_a = 0, seen_b = 0;
    for (struct store_object *o = store_moving_first(&s); o; o = store_moving_next(&s, o)) {
        seen_a += o == a;
        seen_b += o == b;
        assert_ptr_not_equal(o, c);
    }
    assert_int_equal(seen_a, 1);
    assert_int_equal(seen_b, 1);
    store_set_moving(&s, a, false);
    assert_int_equal(store_moving_count(&s), 1);
    assert_ptr_equal(store_moving_first(&s), b);
    store_remove(&s, b); /* removal takes it off too */
    assert_int_equal(store_moving_count(&s), 0);
    assert_null(store_moving_first(&s));
    check_invariants(&s);
    store_close(&s);
}

static void objects_may_leave_the_moving_list_while_it_is_walked(void **state)
{
    (void)state;
    struct store s;
    char name[8];
    assert_int_equal(store_init(&s, 100), 0);
    for (int i = 0; i < 50; i++) {
        snprintf(name, sizeof name, "m%d", i);
        store_set_moving(&s, create(&s, name, 0), true);
    }
    int visited = 0;
    struct store_object *next;
    for (struct store_object *o = store_moving_first(&s); o; o = next) {
        next = store_moving_next(&s, o);
        if (visited++ % 2 == 0)
            store_set_moving(&s, o, false);
    }
    assert_int_equal(visited, 50);
    assert_int_equal(store_moving_count(&s), 25);
    check_invariants(&s);
    store_close(&s);
}

static void the_changed_list_walks_from_the_newest_change(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *a = create(&s, "a", 0), *b = create(&s, "b", 0), *c = create(&s, "c", 0);
    store_mark_changed(&s, a, 1);
    store_mark_changed(&s, b, 2);
    store_mark_changed(&s, c, 2);
    store_mark_changed(&s, a, 3); /* a again: it moves to the newest end */
    assert_ptr_equal(store_changed_newest(&s), a);
    assert_int_equal(a->shown_tick, 3);
    assert_ptr_equal(store_changed_older(&s, a), c);
    assert_ptr_equal(store_changed_older(&s, c), b);
    assert_null(store_changed_older(&s, b));
    /* A delta for a group whose last frame was tick 2 takes only a. */
    int taken = 0;
    for (struct store_object *o = store_changed_newest(&s); o && o->shown_tick > 2;
         o = store_changed_older(&s, o))
        taken++;
    assert_int_equal(taken, 1);
    store_mark_changed(&s, a, 3); /* re-marking the newest keeps the list intact */
    assert_ptr_equal(store_changed_older(&s, a), c);
    store_remove(&s, c);
    assert_ptr_equal(store_changed_older(&s, a), b);
    check_invariants(&s);
    store_close(&s);
}

static void a_change_at_tick_zero_is_recorded_as_tick_one(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *a = create(&s, "a", 0);
    store_mark_changed(&s, a, 0);
    assert_int_equal(a->shown_tick, 1);
    assert_ptr_equal(store_changed_newest(&s), a);
    store_close(&s);
}

static void the_interp_history_is_allocated_once_and_empty(void **state)
{
    (void)state;
    struct store s;
    assert_int_equal(store_init(&s, 10), 0);
    struct store_object *a = create(&s, "a", 0);
    struct interp_history *r = store_history(&s, a);
    assert_non_null(r);
    assert_int_equal(interp_count(r), 0);
    interp_add(r, 1, quat_identity(), (vec3){0, 0, 0});
    assert_ptr_equal(store_history(&s, a), r);
    assert_int_equal(interp_count(r), 1); /* a second call does not reset it */
    store_close(&s);
}

static void close_accepts_null_and_a_closed_store(void **state)
{
    (void)state;
    struct store s;
    store_close(NULL);
    assert_int_equal(store_init(&s, 4), 0);
    create(&s, "a", 0);
    store_remove(&s, create(&s, "b", 0)); /* one live, one on the free list: both freed */
    store_close(&s);
    store_close(&s);
    assert_null(store_find(&s, "a", 1));
}

static void an_object_is_small(void **state)
{
    (void)state;
    /* The memory target: under 512 bytes per object plus its name, index included. */
    size_t per_object = sizeof(struct store_object) + 2 * sizeof(void *) /* dense, amortized */
                        + 2 * sizeof(void *) /* index at load >= 3/8 */ + 16 /* malloc */;
    assert_true(per_object < 512);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(init_rejects_a_zero_object_limit),
        cmocka_unit_test(a_new_store_is_empty),
        cmocka_unit_test(a_created_object_is_found_and_starts_at_identity),
        cmocka_unit_test(names_are_compared_by_length_and_bytes),
        cmocka_unit_test(names_of_zero_or_more_than_64_bytes_are_refused),
        cmocka_unit_test(the_index_grows_and_keeps_every_object_findable),
        cmocka_unit_test(the_object_limit_allows_exactly_max_objects),
        cmocka_unit_test(a_limit_of_one_object_holds_one),
        cmocka_unit_test(removing_moves_the_last_object_into_the_hole),
        cmocka_unit_test(a_removed_object_is_recycled_and_comes_back_clean),
        cmocka_unit_test(random_churn_matches_a_simple_model),
        cmocka_unit_test(touch_records_the_update_and_makes_the_object_newest),
        cmocka_unit_test(ttl_expiry_takes_objects_oldest_first_and_stops_at_a_fresh_one),
        cmocka_unit_test(the_first_seq_from_a_source_is_accepted_and_then_only_newer_ones),
        cmocka_unit_test(a_run_far_behind_the_record_resyncs_and_a_reorder_never_does),
        cmocka_unit_test(seq_wraps_from_the_largest_value_to_zero),
        cmocka_unit_test(seq_exactly_half_the_circle_ahead_is_stale),
        cmocka_unit_test(each_source_has_its_own_seq),
        cmocka_unit_test(a_fifth_source_evicts_the_least_recently_accepted_one),
        cmocka_unit_test(a_zero_source_key_is_always_accepted_and_never_recorded),
        cmocka_unit_test(a_seq_check_alone_records_nothing),
        cmocka_unit_test(the_moving_list_holds_exactly_the_objects_set_moving),
        cmocka_unit_test(objects_may_leave_the_moving_list_while_it_is_walked),
        cmocka_unit_test(the_changed_list_walks_from_the_newest_change),
        cmocka_unit_test(a_change_at_tick_zero_is_recorded_as_tick_one),
        cmocka_unit_test(the_interp_history_is_allocated_once_and_empty),
        cmocka_unit_test(close_accepts_null_and_a_closed_store),
        cmocka_unit_test(an_object_is_small),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
