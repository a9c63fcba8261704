/* tests/unit/daemon/test_membership.c: group membership (daemon/sub.h) kept as bits per object
 * slot and computed a budget at a time: a new filtered group on a large store is classified over
 * several ticks and frames only then, exactly the matching objects; new objects join their groups
 * in the next tick's delta, even after a flood that used up the budget; removed objects leave;
 * a glob that matches everything needs no bits. The reference for "matches" is glob_match. */
#include "daemontest.h"

#include "glob.h"

/* A frame's object names, gathered over its parts (the tick's datagrams to one subscriber). */
struct seen {
    size_t n;
    char (*names)[MSG_NAME_MAX + 1];
};

static void on_object(void *ctx, const struct msg_frame_entry *fe)
{
    const char *name = fe->name;
    size_t len = fe->name_len;
    struct seen *s = ctx;
    memcpy(s->names[s->n], name, len);
    s->names[s->n++][len] = '\0';
}

static size_t frame_objects(const struct dt *t, size_t from, const struct netaddr *to,
                            struct seen *s)
{
    struct msg_reply_handlers h = {.ctx = s, .object = on_object};
    size_t datagrams = 0;
    s->n = 0;
    for (size_t i = from; i < t->sent.n; i++) {
        if (netaddr_equal(&t->sent.d[i].to, to)) {
            struct msg_reply r;
            assert_int_equal(msg_parse_reply(t->sent.d[i].data, t->sent.d[i].len, &r, &h, NULL),
                             MSG_OK);
            datagrams++;
        }
    }
    return datagrams;
}

static void put(struct dt *t, const char *name, double now)
{
    struct netaddr a = dt_addr(1);
    char req[160];
    snprintf(req, sizeof req, "{\"op\":\"set\",\"name\":\"%s\",\"q\":[1,0,0,0],\"mode\":\"snap\"}",
             name);
    assert_int_equal(dt_send(t, &a, req, now), 0);
}

static struct netaddr subscribe(struct dt *t, uint16_t port, const char *filter, double now)
{
    struct netaddr a = dt_addr(port);
    char req[4096];
    assert_true((size_t)snprintf(req, sizeof req, "{\"op\":\"subscribe\",\"filter\":%s}", filter) <
                sizeof req);
    t->sink.proven = true;
    assert_int_equal(dt_send(t, &a, req, now), 1);
    t->sink.proven = false;
    struct msg_reply r = dt_last(t);
    if (r.op != MSG_REPLY_SUBSCRIBED)
        fail_msg("subscribe: %s %s", msg_err_name(r.code), r.detail);
    return a;
}

static struct config fast_ticks(void)
{
    struct config c;
    config_defaults(&c);
    c.rate_limit = 0;
    c.tick_hz = 1000; /* a small budget per tick: 1e5 glob steps */
    c.max_objects = 100000;
    c.keyframe_ms = 0; /* every frame full, so each shows the whole membership */
    return c;
}

static char names[20000][MSG_NAME_MAX + 1];

static void a_new_group_is_classified_over_ticks_and_then_frames_its_members(void **state)
{
    (void)state;
    struct config cfg = fast_ticks();
    struct dt *t = dt_new(&cfg);
    enum { N = 20000 };
    for (int i = 0; i < N; i++) {
        char name[MSG_NAME_MAX + 1];
        snprintf(name, sizeof name, "robot-%02d/link-%03d", i % 97, i);
        put(t, name, 0);
    }
    const char *glob = "robot-1?/*[05]";
    struct netaddr s = subscribe(t, 100, "\"robot-1?/*[05]\"", 0);
    struct sub_group *g = sub_group_first(&t->st.subs);
    assert_false(sub_group_ready(g));
    int ticks = 0;
    size_t from = t->sent.n;
    while (ticks < 1000) {
        from = t->sent.n;
        dt_tick(t, 0.001 * ++ticks, 0.001);
        if (sub_group_ready(g))
            break;                         /* ready within this tick, before its frames */
        assert_int_equal(t->sent.n, from); /* no frame before the group is ready */
    }
    assert_true(ticks > 1); /* it took several ticks: the budget held */
    struct seen seen = {0, names};
    assert_true(frame_objects(t, from, &s, &seen) > 0);
    size_t want = 0;
    for (int i = 0; i < N; i++) {
        const struct store_object *o = store_at(&t->st.store, (uint32_t)i);
        want += glob_match(glob, o->name, o->name_len);
    }
    assert_true(want > 0);
    assert_int_equal(seen.n, want);
    for (size_t i = 0; i < seen.n; i++)
        assert_true(glob_match(glob, seen.names[i], strlen(seen.names[i])));
    dt_free(t);
}

static void each_tick_spends_at_most_its_budget_and_one_object(void **state)
{
    (void)state;
    struct config cfg = fast_ticks();
    struct dt *t = dt_new(&cfg);
    for (int i = 0; i < 5000; i++) {
        char name[MSG_NAME_MAX + 1];
        snprintf(name, sizeof name, "n/%04d-aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa", i);
        put(t, name, 0);
    }
    /* the worst filter the protocol accepts: 16 globs that never die early */
    char filter[16 * 140] = "[";
    for (int i = 0; i < MSG_FILTER_MAX; i++) {
        char g[140];
        snprintf(g, sizeof g, "%s\"*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*?*%c\"",
                 i ? "," : "", 'a' + i);
        strcat(filter, g);
    }
    strcat(filter, "]");
    subscribe(t, 100, filter, 0);
    uint64_t budget = 1000, one_object = (uint64_t)MSG_FILTER_MAX * MSG_NAME_MAX;
    while (!sub_group_ready(sub_group_first(&t->st.subs))) {
        uint64_t spent = sub_classify(&t->st.subs, &t->st.store, t->st.tick + 1, budget);
        assert_true(spent > 0);
        assert_true(spent <= budget + one_object);
    }
    dt_free(t);
}

static void new_objects_join_in_the_next_delta_even_after_a_flood(void **state)
{
    (void)state;
    struct config cfg = fast_ticks();
    cfg.keyframe_ms = 3600e3; /* deltas only after the first frame */
    struct dt *t = dt_new(&cfg);
    struct netaddr s = subscribe(t, 100, "\"cam/*\"", 0);
    dt_tick(t, 0.001, 0.001); /* the first (full, empty) frame */
    put(t, "cam/1", 0.0015);
    put(t, "other/1", 0.0015);
    size_t from = t->sent.n;
    dt_tick(t, 0.002, 0.001);
    struct seen seen = {0, names};
    frame_objects(t, from, &s, &seen);
    assert_int_equal(seen.n, 1);
    assert_string_equal(seen.names[0], "cam/1");
    /* A flood of new names, far beyond one tick's budget (1e5 steps, 5 per name). */
    enum { FLOOD = 19000 };
    for (int i = 0; i < FLOOD; i++) {
        char name[MSG_NAME_MAX + 1];
        snprintf(name, sizeof name, "cam/f%05d", i);
        put(t, name, 0.0025);
    }
    size_t got = 0;
    for (int k = 0; k < 50 && got < FLOOD; k++) {
        from = t->sent.n;
        dt_tick(t, 0.003 + 0.001 * k, 0.001);
        frame_objects(t, from, &s, &seen);
        got += seen.n;
    }
    assert_int_equal(got, FLOOD); /* every one, once, though some a few ticks late */
    assert_int_equal(sub_pending_count(&t->st.subs), 0);
    dt_free(t);
}

static void a_removed_object_leaves_and_its_slot_serves_the_next(void **state)
{
    (void)state;
    struct config cfg = fast_ticks();
    struct dt *t = dt_new(&cfg);
    put(t, "cam/1", 0);
    struct netaddr s = subscribe(t, 100, "\"cam/*\"", 0);
    dt_tick(t, 0.001, 0.001);
    struct store_object *o = store_find(&t->st.store, "cam/1", 5);
    uint32_t slot = o->slot;
    struct sub_group *g = sub_group_first(&t->st.subs);
    assert_true(sub_group_has(g, o));
    struct netaddr a = dt_addr(1);
    assert_int_equal(dt_send(t, &a, "{\"op\":\"delete\",\"name\":\"cam/1\"}", 0.0015), 1);
    put(t, "else/2", 0.0016); /* the recycled memory, and its slot */
    struct store_object *n = store_find(&t->st.store, "else/2", 6);
    assert_int_equal(n->slot, slot);
    assert_false(sub_group_has(g, n)); /* the old bit did not survive */
    size_t from = t->sent.n;
    dt_tick(t, 0.002, 0.001);
    struct seen seen = {0, names};
    frame_objects(t, from, &s, &seen);
    assert_int_equal(seen.n, 0);
    dt_free(t);
}

static void a_glob_that_matches_everything_needs_no_bits(void **state)
{
    (void)state;
    struct config cfg = fast_ticks();
    struct dt *t = dt_new(&cfg);
    put(t, "a", 0);
    subscribe(t, 100, "[\"x\",\"**\"]", 0);
    struct sub_group *g = sub_group_first(&t->st.subs);
    assert_true(g->match_all);
    assert_null(g->bits);
    assert_true(sub_group_ready(g));
    assert_true(sub_group_has(g, store_find(&t->st.store, "a", 1)));
    dt_free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_new_group_is_classified_over_ticks_and_then_frames_its_members),
        cmocka_unit_test(each_tick_spends_at_most_its_budget_and_one_object),
        cmocka_unit_test(new_objects_join_in_the_next_delta_even_after_a_flood),
        cmocka_unit_test(a_removed_object_leaves_and_its_slot_serves_the_next),
        cmocka_unit_test(a_glob_that_matches_everything_needs_no_bits),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
