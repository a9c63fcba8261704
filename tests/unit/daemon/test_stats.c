/* tests/unit/daemon/test_stats.c: the tick histogram's quantiles and bounds, the
 * removed-names ring, and the stats reply carrying every counter. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "removed.h"
#include "stats.h"

static void an_empty_histogram_reads_zero(void **state)
{
    (void)state;
    struct stats_hist h;
    memset(&h, 0, sizeof h);
    assert_int_equal(stats_hist_quantile(&h, 0.5), 0);
    assert_int_equal(stats_hist_quantile(&h, 0.99), 0);
}

static void small_values_are_exact(void **state)
{
    (void)state;
    struct stats_hist h;
    memset(&h, 0, sizeof h);
    for (uint64_t v = 1; v <= 50; v++) {
        stats_hist_record(&h, v);
    }
    assert_int_equal(stats_hist_quantile(&h, 0.5), 25);
    assert_int_equal(stats_hist_quantile(&h, 0.99), 50);
    assert_int_equal(stats_hist_quantile(&h, 1.0), 50);
    assert_int_equal(h.max, 50);
}

static void large_values_are_within_one_sixteenth_and_never_above_the_max(void **state)
{
    (void)state;
    srand(7);
    for (int trial = 0; trial < 200; trial++) {
        struct stats_hist h;
        memset(&h, 0, sizeof h);
        uint64_t v = 64 + (uint64_t)rand() % 50000000u;
        stats_hist_record(&h, v);
        uint64_t q = stats_hist_quantile(&h, 0.5);
        assert_true(q <= v);
        assert_true((double)(v - q) <= (double)v / 16.0);
    }
    struct stats_hist h;
    memset(&h, 0, sizeof h);
    stats_hist_record(&h, UINT64_MAX / 2); /* beyond the last bucket */
    assert_int_equal(stats_hist_quantile(&h, 0.5), UINT64_MAX / 2);
}

static void p99_picks_the_tail(void **state)
{
    (void)state;
    struct stats_hist h;
    memset(&h, 0, sizeof h);
    for (int i = 0; i < 990; i++) {
        stats_hist_record(&h, 10);
    }
    for (int i = 0; i < 10; i++) {
        stats_hist_record(&h, 5000);
    }
    assert_int_equal(stats_hist_quantile(&h, 0.5), 10);
    assert_int_equal(stats_hist_quantile(&h, 0.99), 10);
    assert_true(stats_hist_quantile(&h, 0.995) >= 5000 - 5000 / 16);
    assert_int_equal(h.max, 5000);
}

struct seen {
    int keys;
    double ticks, p99, bad_json, set, objects;
};

static void on_stat(void *ctx, const char *key, double value)
{
    struct seen *s = ctx;
    s->keys++;
    if (strcmp(key, "ticks") == 0) {
        s->ticks = value;
    } else if (strcmp(key, "tick_us.p99") == 0) {
        s->p99 = value;
    } else if (strcmp(key, "rejected.bad_json") == 0) {
        s->bad_json = value;
    } else if (strcmp(key, "updates.set") == 0) {
        s->set = value;
    } else if (strcmp(key, "objects") == 0) {
        s->objects = value;
    }
}

static void the_stats_reply_carries_counters_gauges_and_percentiles(void **state)
{
    (void)state;
    struct stats st;
    stats_init(&st);
    st.ticks = 42;
    st.rejected[MSG_ERR_BAD_JSON] = 3;
    st.updates_set = 9;
    stats_hist_record(&st.tick_us, 17);
    struct stats_gauges g = {.objects = 5, .uptime_s = 1.5};
    char buf[8192];
    size_t n = stats_encode(&st, &g, buf, sizeof buf, NULL);
    assert_true(n > 0);
    struct msg_reply r;
    struct seen seen = {0};
    struct msg_reply_handlers h = {.ctx = &seen, .stat = on_stat};
    assert_int_equal(msg_parse_reply(buf, n, &r, &h, NULL), MSG_OK);
    assert_int_equal(r.op, MSG_REPLY_STATS);
    assert_true(seen.ticks == 42 && seen.p99 == 17 && seen.bad_json == 3 && seen.set == 9 &&
                seen.objects == 5);
    assert_true(seen.keys > 40);
    assert_int_equal(stats_encode(&st, &g, buf, 100, NULL), 0); /* too small: 0 */
}

struct fed_seen {
    int keys;
    double published, older, lag_ms;
};

static void on_fed_stat(void *ctx, const char *key, double value)
{
    struct fed_seen *s = ctx;
    if (strncmp(key, "federation.", 11) != 0)
        return;
    s->keys++;
    if (strcmp(key, "federation.published") == 0)
        s->published = value;
    else if (strcmp(key, "federation.older") == 0)
        s->older = value;
    else if (strcmp(key, "federation.lag_ms") == 0)
        s->lag_ms = value;
}

/* With --nats the reply has a "federation" object; without, none. */
static void the_federation_is_listed_only_when_federated(void **state)
{
    (void)state;
    struct stats st;
    stats_init(&st);
    st.fed = (struct stats_fed){
        .connected = true, .peers = 2, .lag_ms = 0.5, .published = 7, .older = 3};
    char buf[8192];
    struct msg_reply r;
    for (int on = 0; on <= 1; on++) {
        struct stats_gauges g = {.fed = on};
        size_t n = stats_encode(&st, &g, buf, sizeof buf, NULL);
        assert_true(n > 0);
        struct fed_seen seen = {0};
        struct msg_reply_handlers h = {.ctx = &seen, .stat = on_fed_stat};
        assert_int_equal(msg_parse_reply(buf, n, &r, &h, NULL), MSG_OK);
        buf[n] = '\0';
        if (on) {
            assert_true(seen.published == 7 && seen.older == 3 && seen.lag_ms == 0.5);
            assert_int_equal(seen.keys, 15); /* every number of struct stats_fed */
            assert_non_null(strstr(buf, "\"connected\":true"));
        } else {
            assert_int_equal(seen.keys, 0);
            assert_null(strstr(buf, "federation"));
        }
    }
}

struct settings_seen {
    size_t numbers, texts;
    double port, smoothing_ms, keys;
    char version[16], mode[16], state_reset[16], bind[16];
};

static void on_setting(void *ctx, const char *key, double value)
{
    struct settings_seen *s = ctx;
    if (strncmp(key, "settings.", 9) != 0)
        return;
    s->numbers++;
    if (strcmp(key, "settings.port") == 0)
        s->port = value;
    else if (strcmp(key, "settings.smoothing-ms") == 0)
        s->smoothing_ms = value;
    else if (strcmp(key, "settings.keys") == 0)
        s->keys = value;
}

static void on_setting_text(void *ctx, const char *key, const char *value)
{
    struct settings_seen *s = ctx;
    char *dst = strcmp(key, "version") == 0                ? s->version
                : strcmp(key, "settings.mode") == 0        ? s->mode
                : strcmp(key, "settings.state-reset") == 0 ? s->state_reset
                : strcmp(key, "settings.bind") == 0        ? s->bind
                                                           : NULL;
    if (strncmp(key, "settings.", 9) == 0)
        s->texts++;
    if (dst != NULL)
        snprintf(dst, 16, "%s", value);
}

/* The reply lists every flag but help and version under settings, typed (numbers read back
 * exactly, switches as booleans, an unset path as null), and the version. */
static void the_stats_reply_carries_the_version_and_every_setting(void **state)
{
    (void)state;
    struct stats st;
    stats_init(&st);
    struct config cfg;
    config_defaults(&cfg);
    cfg.smoothing_ms = 0.1 + 0.2; /* 0.30000000000000004: only an exact writer keeps it */
    cfg.mode = MSG_MODE_INTERP;
    struct stats_gauges g = {.version = "9.8.7", .cfg = &cfg};
    char buf[16384];
    size_t n = stats_encode(&st, &g, buf, sizeof buf, NULL);
    assert_true(n > 0);
    struct settings_seen seen = {.keys = 1};
    struct msg_reply_handlers h = {.ctx = &seen, .stat = on_setting, .stat_text = on_setting_text};
    struct msg_reply r;
    assert_int_equal(msg_parse_reply(buf, n, &r, &h, NULL), MSG_OK);
    size_t flags = 0;
    for (size_t i = 0; i < config_flag_count(); i++)
        flags += config_flag_has_default(i);
    assert_true(flags + 2 <= STATS_SETTINGS_MAX); /* the table fits: none are cut */
    assert_int_equal(seen.numbers + seen.texts, flags);
    assert_string_equal(seen.version, "9.8.7");
    assert_string_equal(seen.mode, "interp");
    assert_string_equal(seen.state_reset, "false");
    assert_string_equal(seen.bind, "127.0.0.1");
    assert_true(seen.port == MSG_DEFAULT_PORT);
    assert_true(seen.smoothing_ms == 0.1 + 0.2);
    assert_true(isnan(seen.keys));
    /* without a configuration, no settings (and no version without one) */
    struct stats_gauges bare = {0};
    n = stats_encode(&st, &bare, buf, sizeof buf - 1, NULL);
    assert_true(n > 0);
    buf[n] = '\0';
    assert_null(strstr(buf, "settings"));
    assert_null(strstr(buf, "version"));
}

/* The recent window holds the last complete STATS_WINDOW_S seconds: slow ticks at the start
 * leave it once two windows have passed, while the cumulative p99 keeps them. */
static void the_recent_window_forgets_old_ticks(void **state)
{
    (void)state;
    struct stats st;
    stats_init(&st);
    const uint64_t s = 1000000000u, t0 = 5 * s;
    for (int i = 0; i < 100; i++) { /* the first 2 s: slow ticks */
        stats_record_tick(&st, t0 + (uint64_t)i * s / 50, 5000);
    }
    const struct stats_hist *recent = stats_window_hist(&st.tick_us_recent);
    assert_int_equal(recent->count, 100); /* no complete window yet: the one being filled */
    assert_int_equal(stats_hist_quantile(recent, 0.99), stats_hist_quantile(&st.tick_us, 0.99));
    for (int i = 0; i < 1500; i++) { /* then 30 s of fast ticks */
        stats_record_tick(&st, t0 + 2 * s + (uint64_t)i * s / 50, 10);
    }
    recent = stats_window_hist(&st.tick_us_recent);
    assert_int_equal(stats_hist_quantile(recent, 0.99), 10);
    assert_int_equal(recent->max, 10);
    assert_int_equal(recent->count, STATS_WINDOW_S * 50);
    assert_true(stats_hist_quantile(&st.tick_us, 0.99) >= 5000 * 15 / 16);
    assert_int_equal(st.tick_us.count, 1600);
}

static void the_removed_ring_keeps_order_across_growth_and_trims(void **state)
{
    (void)state;
    struct removed_log r;
    removed_init(&r);
    char name[16];
    uint64_t next = 0;
    for (uint64_t tick = 1; tick <= 50; tick++) {
        for (int k = 0; k < 7; k++) {
            int len = snprintf(name, sizeof name, "n%llu", (unsigned long long)next++);
            assert_true(removed_add(&r, tick, name, (size_t)len));
        }
        if (tick % 10 == 0) {
            removed_trim(&r, tick - 3);
        }
    }
    assert_int_equal(removed_count(&r), 3 * 7); /* ticks 48..50 after trimming up to 47 */
    const struct removed_entry *first = removed_at(&r, 0);
    assert_int_equal(first->tick, 48);
    assert_string_equal(first->name, "n329");
    for (size_t i = 1; i < removed_count(&r); i++) {
        assert_true(removed_at(&r, i)->tick >= removed_at(&r, i - 1)->tick);
    }
    assert_null(removed_at(&r, removed_count(&r)));
    assert_false(removed_add(&r, 60, "", 0));
    removed_trim(&r, 1000);
    assert_int_equal(removed_count(&r), 0);
    removed_close(&r);
    removed_close(NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(an_empty_histogram_reads_zero),
        cmocka_unit_test(small_values_are_exact),
        cmocka_unit_test(large_values_are_within_one_sixteenth_and_never_above_the_max),
        cmocka_unit_test(p99_picks_the_tail),
        cmocka_unit_test(the_stats_reply_carries_counters_gauges_and_percentiles),
        cmocka_unit_test(the_federation_is_listed_only_when_federated),
        cmocka_unit_test(the_stats_reply_carries_the_version_and_every_setting),
        cmocka_unit_test(the_recent_window_forgets_old_ticks),
        cmocka_unit_test(the_removed_ring_keeps_order_across_growth_and_trims),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
