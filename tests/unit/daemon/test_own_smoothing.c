/* tests/unit/daemon/test_own_smoothing.c: an object's own smoothing ("tau_ms", "delay_ms") and the
 * adaptive delay (--interp-delay-ms auto, "delay_ms":"auto") through the request path and the
 * tick (daemontest.h), with time passed in: what get shows, that the settings change the motion,
 * that null goes back to the flag, that a refused update leaves them, that recycled memory forgets
 * them, and the stats distribution. */
#include "daemontest.h"

#include <stdio.h>

#include "interp.h"

static size_t send_from(struct dt *t, const char *text, double now)
{
    struct netaddr a = dt_addr(1);
    return dt_send(t, &a, text, now);
}

static void send_ok(struct dt *t, const char *text, double now)
{
    assert_int_equal(send_from(t, text, now), 0);
}

/* The angle of an object's broadcast orientation about z (radians). */
static double angle_z(struct dt *t, const char *name)
{
    const struct store_object *o = store_find(&t->st.store, name, strlen(name));
    assert_non_null(o);
    return 2 * atan2(o->shown.z, o->shown.w);
}

/* A set of name turned to angle a (radians) about z, with extra fields. */
static void set_angle(struct dt *t, const char *name, double a, const char *extra, double now)
{
    char req[256];
    snprintf(req, sizeof req, "{\"op\":\"set\",\"name\":\"%s\",\"q\":[%.17g,0,0,%.17g]%s}", name,
             cos(a / 2), sin(a / 2), extra);
    send_ok(t, req, now);
}

static void get_shows_the_smoothing_in_effect(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    set_angle(t, "a", 0, "", 1.0);
    struct msg_reply r = dt_get(t, "a", 1.0);
    assert_true(r.tau_ms == 100 && r.delay_ms == 100 && !r.delay_auto);
    assert_true(isnan(r.interval_ms) && isnan(r.spread_ms));
    set_angle(t, "a", 0, ",\"tau_ms\":250,\"delay_ms\":30", 1.1);
    r = dt_get(t, "a", 1.1);
    assert_true(r.tau_ms == 250 && r.delay_ms == 30 && !r.delay_auto);
    set_angle(t, "a", 0, ",\"delay_ms\":\"auto\"", 1.2);
    r = dt_get(t, "a", 1.2);
    assert_true(r.tau_ms == 250 && r.delay_auto); /* kept: only delay_ms was given */
    set_angle(t, "a", 0, ",\"tau_ms\":null,\"delay_ms\":null", 1.3);
    r = dt_get(t, "a", 1.3);
    assert_true(r.tau_ms == 100 && r.delay_ms == 100 && !r.delay_auto);
    dt_free(t);
}

/* Two follow objects step to the same target: the one with tau 10 ms is there when the default
 * (100 ms) has covered about 1 - e^-0.5 of the way. */
static void an_own_tau_changes_follow(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    set_angle(t, "fast", 0, ",\"tau_ms\":10", 0);
    set_angle(t, "slow", 0, "", 0);
    set_angle(t, "fast", 1.0, "", 0.001);
    set_angle(t, "slow", 1.0, "", 0.001);
    double now = 0.001;
    for (int i = 0; i < 3; i++)
        dt_tick(t, now += 1 / 60.0, 1 / 60.0);
    double f = -expm1(-0.05 / 0.1);
    assert_true(fabs(angle_z(t, "slow") - f) < 1e-9);
    assert_true(fabs(angle_z(t, "fast") - -expm1(-0.05 / 0.01)) < 1e-9);
    dt_free(t);
}

/* An interp object with its own fixed delay renders that far back: samples at 10 and 11 s, so the
 * angle at now is now - delay - 10. */
static void an_own_delay_changes_interp(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    set_angle(t, "i", 0, ",\"mode\":\"interp\",\"delay_ms\":20", 10.0);
    set_angle(t, "j", 0, ",\"mode\":\"interp\"", 10.0);
    set_angle(t, "i", 1.0, "", 11.0);
    set_angle(t, "j", 1.0, "", 11.0);
    dt_tick(t, 11.01, 0.01);
    assert_true(fabs(angle_z(t, "i") - 0.99) < 1e-9);
    assert_true(fabs(angle_z(t, "j") - 0.91) < 1e-9);
    /* a new fixed delay is reached through the render clock, not in a jump */
    set_angle(t, "j", 1.0, ",\"delay_ms\":0", 11.01);
    dt_tick(t, 11.11, 0.1);
    assert_true(fabs(dt_get(t, "j", 11.11).delay_ms - 95) < 1e-6); /* 5 ms in 0.1 s */
    dt_free(t);
}

/* A sender of 200 clean samples a second with t: auto comes down from 100 ms to its interval
 * plus the margin, and get shows the estimate. */
static void auto_comes_down_to_a_fast_clean_sender(void **state)
{
    (void)state;
    struct config c;
    config_defaults(&c);
    c.rate_limit = 0;
    c.interp_delay_auto = true;
    struct dt *t = dt_new(&c);
    double now = 5.0;
    char extra[64];
    for (int k = 0; k <= 1200; k++) { /* 6 s */
        now = 5.0 + k * 0.005;
        snprintf(extra, sizeof extra, ",\"mode\":\"interp\",\"t\":%.17g", k * 0.005);
        set_angle(t, "robot", k * 0.005, extra, now);
        if (k % 3 == 0)
            dt_tick(t, now, 0.015);
    }
    struct msg_reply r = dt_get(t, "robot", now);
    assert_true(r.delay_auto);
    assert_true(fabs(r.interval_ms - 5) < 1e-6);
    assert_true(r.spread_ms < 0.01);
    assert_true(fabs(r.delay_ms - 7) < 0.01); /* 5 + 2 ms margin, within 10 us after 6 s */
    /* the stats distribution counts it among the delays of at most 10 ms */
    assert_int_equal(t->st.interp_delays.count[1], 1);
    dt_free(t);
}

/* An update the smoothing refuses (a duplicate interp time) leaves the settings it carried. */
static void a_refused_update_leaves_the_settings(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    set_angle(t, "d", 0, ",\"mode\":\"interp\",\"t\":1", 1.0);
    set_angle(t, "d", 0.5, ",\"t\":1.1", 1.1);
    assert_int_equal(send_from(t,
                               "{\"op\":\"set\",\"name\":\"d\",\"q\":[1,0,0,0],\"t\":1.1,"
                               "\"tau_ms\":5,\"delay_ms\":5,\"ack\":true}",
                               1.2),
                     1);
    assert_int_equal(dt_last(t).code, MSG_ERR_STALE);
    struct msg_reply r = dt_get(t, "d", 1.2);
    assert_true(r.tau_ms == 100 && r.delay_ms == 100);
    dt_free(t);
}

/* Deleted and made again in the same memory, an object starts from the flags. */
static void recycled_memory_forgets_the_settings(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    set_angle(t, "r", 0, ",\"tau_ms\":7,\"delay_ms\":\"auto\"", 1.0);
    const struct store_object *o = store_find(&t->st.store, "r", 1);
    const struct interp_history *h = o->history;
    assert_non_null(h);
    send_from(t, "{\"op\":\"delete\",\"name\":\"r\"}", 1.1);
    assert_null(store_find(&t->st.store, "r", 1));
    set_angle(t, "r", 0, "", 1.2);
    o = store_find(&t->st.store, "r", 1);
    assert_ptr_equal(o->history, h); /* the same memory, recycled */
    struct msg_reply r = dt_get(t, "r", 1.2);
    assert_true(r.tau_ms == 100 && r.delay_ms == 100 && !r.delay_auto);
    dt_free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(get_shows_the_smoothing_in_effect),
        cmocka_unit_test(an_own_tau_changes_follow),
        cmocka_unit_test(an_own_delay_changes_interp),
        cmocka_unit_test(auto_comes_down_to_a_fast_clean_sender),
        cmocka_unit_test(a_refused_update_leaves_the_settings),
        cmocka_unit_test(recycled_memory_forgets_the_settings),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
