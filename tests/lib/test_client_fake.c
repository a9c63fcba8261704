/* tests/lib/test_client_fake.c: liborient's public API against a scripted fake daemon
 * (fakeorient.h), for what a real orientd does only under loss or by chance: parts lost and
 * reordered, a keyframe in the middle of the stream, removals and late datagrams, cookies that
 * expire under a renewing subscription, a daemon that goes away and comes back as a new
 * instance; and the client's own checks, batches split to the datagram size, the error table,
 * the objects' own smoothing settings as sent, and as a get reply and tap entries give them
 * (an older daemon's too). Every wait has a deadline. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include <cmocka.h>

#include "fakeorient.h"
#include "msg.h"
#include "orient/orient.h"

struct fixture {
    struct fake f;
    orient_client *c;
    int changes, removals;
};

static void on_change(orient_client *c, const char *name, const orient_pose *pose, void *data)
{
    struct fixture *x = data;
    (void)c, (void)name;
    if (pose)
        x->changes++;
    else
        x->removals++;
}

static int setup(void **state)
{
    static struct fixture x;
    memset(&x, 0, sizeof x);
    fake_start(&x.f, 10);
    struct orient_options o;
    orient_options_init(&o);
    o.timeout_ms = 200; /* the fake answers at once: a lost answer is one the test dropped */
    int err;
    x.c = orient_open("127.0.0.1", x.f.port_text, &o, &err);
    assert_non_null(x.c);
    orient_on_change(x.c, on_change, &x);
    *state = &x;
    return 0;
}

static int teardown(void **state)
{
    struct fixture *x = *state;
    orient_close(x->c);
    fake_stop(&x->f);
    return 0;
}

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec / 1e9;
}

/* A frame datagram: objects are "NAME=X" (a pose at p = [X,0,0]) separated by spaces. */
static void frame(struct fixture *x, int tick, bool full, int part, int parts, const char *objects,
                  const char *removed)
{
    char objs[4096] = "", name[80];
    double v;
    size_t n = 0;
    for (const char *s = objects; s && *s;) {
        int used = 0;
        if (sscanf(s, " %79[^=]=%lf%n", name, &v, &used) != 2)
            break;
        n += (size_t)snprintf(objs + n, sizeof objs - n,
                              "%s{\"name\":\"%s\",\"q\":[1,0,0,0],\"p\":[%g,0,0]}", n ? "," : "",
                              name, v);
        s += used;
    }
    fake_sendf(&x->f,
               "{\"op\":\"state\",\"tick\":%d,\"t\":%d.5,\"full\":%s,\"part\":[%d,%d],"
               "\"objects\":[%s],\"removed\":[%s]}",
               tick, tick, full ? "true" : "false", part, parts, objs, removed ? removed : "");
}

/* The x of the object's position, or NAN if the world does not hold it. */
static double px(struct fixture *x, const char *name)
{
    const orient_pose *p = orient_find(x->c, name);
    return p ? p->p[0] : NAN;
}

static orient_counters counters(struct fixture *x)
{
    orient_counters k;
    orient_counters_get(x->c, &k);
    return k;
}

static void subscribe_and_key(struct fixture *x, int tick)
{
    assert_int_equal(orient_subscribe(x->c, NULL, 0, 10), 0);
    frame(x, tick, true, 0, 1, "a=10 b=10 c=10", NULL);
    assert_int_equal(orient_poll(x->c, 0), 1);
    assert_int_equal(orient_count(x->c), 3);
}

static void a_lost_part_leaves_the_previous_state_and_is_counted(void **state)
{
    struct fixture *x = *state;
    subscribe_and_key(x, 10);
    frame(x, 11, false, 0, 2, "a=11", NULL); /* part 1, with b, never comes */
    assert_int_equal(orient_poll(x->c, 0), 0);
    assert_true(px(x, "a") == 10); /* not applied alone: a tick's parts go together */
    frame(x, 12, false, 0, 1, "c=12", NULL);
    assert_int_equal(orient_poll(x->c, 0), 2); /* 11 given up, then 12 */
    assert_true(px(x, "a") == 11);
    assert_true(px(x, "b") == 10);
    assert_true(px(x, "c") == 12);
    assert_int_equal(counters(x).parts_lost, 1);
    assert_int_equal(counters(x).frames, 3);
}

static void an_incomplete_frame_is_given_up_after_its_time(void **state)
{
    struct fixture *x = *state;
    subscribe_and_key(x, 10);
    frame(x, 11, false, 1, 3, "b=11", NULL);
    double start = now_s();
    int got = 0;
    while (got == 0 && now_s() - start < 2)
        got = orient_poll(x->c, 50);
    assert_int_equal(got, 1);
    assert_true(now_s() - start >= 0.15); /* 2 frame intervals at 10 Hz, at least 0.2 s */
    assert_true(px(x, "b") == 11);
    assert_int_equal(counters(x).parts_lost, 2);
}

static void reordered_parts_are_applied_together(void **state)
{
    struct fixture *x = *state;
    subscribe_and_key(x, 10);
    frame(x, 11, false, 1, 2, "b=11", NULL);
    assert_int_equal(orient_poll(x->c, 0), 0);
    assert_true(px(x, "b") == 10);
    frame(x, 11, false, 1, 2, "b=11", NULL); /* a duplicate changes nothing */
    frame(x, 11, false, 0, 2, "a=11", NULL);
    assert_int_equal(orient_poll(x->c, 0), 1);
    assert_true(px(x, "a") == 11);
    assert_true(px(x, "b") == 11);
    assert_int_equal(counters(x).parts_lost, 0);
}

static void a_keyframe_mid_stream_resets_the_world(void **state)
{
    struct fixture *x = *state;
    subscribe_and_key(x, 10);
    frame(x, 11, false, 0, 1, "b=11", NULL);
    x->removals = 0;
    frame(x, 12, true, 0, 2, "a=12", NULL);
    frame(x, 12, true, 1, 2, "d=12", NULL);
    assert_int_equal(orient_poll(x->c, 0), 2); /* 11, then 12 */
    assert_int_equal(orient_count(x->c), 2);   /* b and c were not in it: gone */
    assert_true(isnan(px(x, "b")));
    assert_true(isnan(px(x, "c")));
    assert_true(px(x, "d") == 12);
    assert_int_equal(x->removals, 2);
    frame(x, 9, false, 0, 1, "b=9", NULL); /* older than the keyframe: ignored */
    orient_poll(x->c, 0);
    assert_true(isnan(px(x, "b")));
    assert_int_equal(counters(x).stale, 1);
}

static void removals_hold_against_late_datagrams(void **state)
{
    struct fixture *x = *state;
    subscribe_and_key(x, 10);
    frame(x, 13, false, 0, 1, "", "\"a\"");
    assert_int_equal(orient_poll(x->c, 0), 1);
    assert_true(isnan(px(x, "a")));
    assert_int_equal(x->removals, 1);
    frame(x, 12, false, 0, 1, "a=12 b=12", NULL); /* late: sent before the removal */
    orient_poll(x->c, 0);
    assert_true(isnan(px(x, "a"))); /* not brought back */
    assert_true(px(x, "b") == 12);  /* no newer frame described b: taken */
    assert_int_equal(counters(x).late, 1);
    frame(x, 14, false, 0, 1, "a=14", NULL); /* made again later: back */
    orient_poll(x->c, 0);
    assert_true(px(x, "a") == 14);
}

/* Polls for secs seconds, sending a delta frame of tick++ every 50 ms (a live stream). */
static void stream_for(struct fixture *x, int *tick, double secs)
{
    double start = now_s(), next = 0;
    while (now_s() - start < secs) {
        if (now_s() - start >= next) {
            pthread_mutex_lock(&x->f.mu);
            bool on = x->f.subscribed && !x->f.silent;
            pthread_mutex_unlock(&x->f.mu);
            if (on)
                frame(x, (*tick)++, false, 0, 1, "", NULL);
            next += 0.05;
        }
        int rc = orient_poll(x->c, 10);
        assert_true(rc >= 0);
    }
}

static void expired_cookies_are_renewed_under_a_live_subscription(void **state)
{
    struct fixture *x = *state;
    x->f.expires = 0.25; /* renewals every 0.15 s */
    int tick = 20;
    subscribe_and_key(x, tick++);
    stream_for(x, &tick, 0.4);
    int before = fake_count(&x->f, &x->f.subscribes);
    assert_true(before >= 2);
    fake_restart(&x->f); /* the cookie changes: the next renewal's is bad */
    pthread_mutex_lock(&x->f.mu);
    x->f.subscribed = true; /* ...but frames go on: only the cookie expired */
    pthread_mutex_unlock(&x->f.mu);
    stream_for(x, &tick, 0.5);
    assert_true(fake_count(&x->f, &x->f.bad_cookies) >= 1);
    assert_true(fake_count(&x->f, &x->f.subscribes) >= before + 2);
    assert_int_equal(orient_count(x->c), 3);
    assert_int_equal(counters(x).restarts, 0); /* the ticks went on: no restart */
}

static void a_daemon_restart_is_recovered_without_the_caller(void **state)
{
    struct fixture *x = *state;
    int tick = 1000;
    subscribe_and_key(x, tick++);
    fake_silence(&x->f, true); /* the daemon is gone */
    stream_for(x, &tick, 0.3);
    fake_restart(&x->f); /* a new instance: new cookie key, no subscription, ticks from 1 */
    fake_silence(&x->f, false);
    double start = now_s();
    while (fake_count(&x->f, &x->f.subscribes) < 2 && now_s() - start < 5)
        assert_true(orient_poll(x->c, 20) >= 0);
    assert_int_equal(fake_count(&x->f, &x->f.subscribes), 2);
    frame(x, 1, true, 0, 1, "z=1", NULL);
    assert_int_equal(orient_poll(x->c, 0), 1);
    assert_int_equal(orient_count(x->c), 1); /* the new daemon's world */
    assert_true(px(x, "z") == 1);
    assert_int_equal(counters(x).restarts, 1);
    frame(x, 2, false, 0, 1, "z=2", NULL);
    orient_poll(x->c, 0);
    assert_true(px(x, "z") == 2);
}

static void batches_are_split_to_the_datagram_size(void **state)
{
    struct fixture *x = *state;
    struct orient_options o;
    orient_options_init(&o);
    o.batch_bytes = 1200;
    orient_client *c = orient_open("127.0.0.1", x->f.port_text, &o, NULL);
    assert_non_null(c);
    orient_pose p = {.q = {1, 0, 0, 0}, .p = {1.25, 2, 3}, .flags = ORIENT_POSE_P};
    assert_int_equal(orient_batch_begin(c, 0), 0);
    assert_int_equal(orient_batch_begin(c, 0), ORIENT_EALREADY);
    for (int i = 0; i < 100; i++) {
        char name[32];
        snprintf(name, sizeof name, "player-%03d/head", i);
        assert_int_equal(orient_set(c, name, &p, NULL), 0);
    }
    assert_int_equal(orient_delete(c, "gone"), 0);
    assert_int_equal(orient_batch_end(c), 101);
    assert_int_equal(orient_batch_end(c), ORIENT_EINVAL);
    double start = now_s();
    while (fake_count(&x->f, &x->f.batch_items) < 101 && now_s() - start < 2)
        orient_poll(c, 10);
    assert_int_equal(fake_count(&x->f, &x->f.batch_items), 101);
    /* about 68 bytes an item, 1200 bytes a datagram less CLIENT_BATCH_OVERHEAD (320): 12 items a
     * datagram */
    assert_true(fake_count(&x->f, &x->f.batches) >= 8);
    orient_close(c);
}

static void bad_input_is_refused_before_anything_is_sent(void **state)
{
    struct fixture *x = *state;
    orient_pose p = {.q = {1, 0, 0, 0}};
    assert_int_equal(orient_set(x->c, "bad name", &p, NULL), ORIENT_EBAD_NAME);
    assert_int_equal(orient_set(x->c, "", &p, NULL), ORIENT_EBAD_NAME);
    assert_int_equal(orient_set(x->c, NULL, &p, NULL), ORIENT_EINVAL);
    p.q[0] = NAN;
    assert_int_equal(orient_set(x->c, "a", &p, NULL), ORIENT_ENON_FINITE);
    p.q[0] = 0;
    assert_int_equal(orient_set(x->c, "a", &p, NULL), ORIENT_EZERO_QUATERNION);
    p.flags = ORIENT_POSE_NO_Q;
    assert_int_equal(orient_set(x->c, "a", &p, NULL), ORIENT_EMISSING_FIELD);
    p.flags = ORIENT_POSE_NO_Q | ORIENT_POSE_PARENT;
    p.parent = "no spaces";
    assert_int_equal(orient_set(x->c, "a", &p, NULL), ORIENT_EBAD_NAME);
    assert_int_equal(orient_rotate(x->c, "a", NULL, NULL), ORIENT_EMISSING_FIELD);
    const char *bad[] = {"has space"};
    assert_int_equal(orient_subscribe(x->c, bad, 1, 10), ORIENT_EINVAL);
    assert_int_equal(orient_subscribe(x->c, NULL, 0, 5000), ORIENT_EINVAL);
    assert_int_equal(orient_unsubscribe(x->c), ORIENT_ENOTCONN);
    assert_int_equal(orient_predict(x->c, "nothing", 0.1, &p), ORIENT_ENOENT);
    int err = 0;
    assert_null(orient_open("127.0.0.1", "0", NULL, &err));
    assert_int_equal(err, ORIENT_EINVAL);
    assert_null(orient_open("127.0.0.1", "port", NULL, &err));
    assert_int_equal(err, ORIENT_EINVAL);
    double rtt = -1, t = 0;
    assert_int_equal(orient_ping(x->c, &rtt, &t), 0);
    assert_true(rtt >= 0 && t == 1.5);
}

static void every_error_has_a_name(void **state)
{
    (void)state;
    for (int e = 1; e < MSG_ERR_COUNT; e++) {
        int err = ORIENT_EDAEMON - e;
        const char *name = msg_err_name((enum msg_err)e);
        assert_string_equal(orient_err_code(err), name);
        assert_memory_equal(orient_strerror(err), name, strlen(name));
    }
    assert_int_equal(ORIENT_EBAD_JSON, -5001);
    assert_int_equal(ORIENT_EDAEMON_LAST, ORIENT_EINTERNAL);
    assert_null(orient_err_code(ORIENT_EINVAL));
    assert_string_equal(orient_strerror(0), "success");
    assert_string_equal(orient_strerror(ORIENT_ETIMEDOUT),
                        "no answer from orientd within the timeout");
    assert_string_equal(orient_strerror(-4999), "unknown error");
    assert_string_equal(orient_strerror(1), "unknown error");
    assert_string_equal(orient_version(), ORIENT_VERSION);
}

/* The update the fake received last, after one more came. */
static struct msg_update sent(struct fixture *x, int *count)
{
    struct msg_update m;
    double start = now_s();
    while (fake_last(&x->f, &m) == *count && now_s() - start < 2)
        orient_poll(x->c, 10);
    assert_int_equal(fake_last(&x->f, &m), *count + 1);
    (*count)++;
    return m;
}

static void the_objects_own_smoothing_is_sent_as_given_and_checked_first(void **state)
{
    struct fixture *x = *state;
    orient_pose p = {.q = {1, 0, 0, 0}};
    int n = 0;
    struct orient_update u = {.flags = ORIENT_UPDATE_TAU | ORIENT_UPDATE_DELAY | ORIENT_UPDATE_ACK,
                              .tau_ms = 300,
                              .delay = ORIENT_SETTING_AUTO};
    assert_int_equal(orient_set(x->c, "cam", &p, &u), 0);
    struct msg_update m = sent(x, &n);
    assert_true(m.smoothing.tau == MSG_SETTING_VALUE && m.smoothing.tau_ms == 300);
    assert_int_equal(m.smoothing.delay, MSG_SETTING_AUTO);
    u = (struct orient_update){.flags = ORIENT_UPDATE_TAU | ORIENT_UPDATE_DELAY,
                               .tau = ORIENT_SETTING_DAEMON,
                               .delay_ms = ORIENT_DELAY_MS_MAX};
    assert_int_equal(orient_set(x->c, "cam", &p, &u), 0);
    m = sent(x, &n);
    assert_int_equal(m.smoothing.tau, MSG_SETTING_DAEMON);
    assert_true(m.smoothing.delay == MSG_SETTING_VALUE && m.smoothing.delay_ms == 60000);
    double dq[4] = {0, 0, 0, 1};
    u = (struct orient_update){.flags = ORIENT_UPDATE_DELAY, .delay = ORIENT_SETTING_DAEMON};
    assert_int_equal(orient_rotate(x->c, "cam", dq, &u), 0);
    m = sent(x, &n);
    assert_true(m.op == MSG_OP_ROTATE && m.smoothing.tau == MSG_SETTING_KEEP);
    assert_int_equal(m.smoothing.delay, MSG_SETTING_DAEMON);
    assert_int_equal(orient_set(x->c, "cam", &p, NULL), 0); /* without them: kept */
    m = sent(x, &n);
    assert_true(m.smoothing.tau == MSG_SETTING_KEEP && m.smoothing.delay == MSG_SETTING_KEEP);
    /* a batch's items carry their own */
    assert_int_equal(orient_batch_begin(x->c, ORIENT_UPDATE_ACK), 0);
    u = (struct orient_update){.flags = ORIENT_UPDATE_TAU, .tau_ms = -0.0};
    assert_int_equal(orient_set(x->c, "cam", &p, &u), 0);
    assert_int_equal(orient_batch_end(x->c), 1);
    m = sent(x, &n);
    assert_true(m.smoothing.tau == MSG_SETTING_VALUE && m.smoothing.tau_ms == 0);
    assert_false(signbit(m.smoothing.tau_ms)); /* sent as 0 */
    /* refused before sending: the ranges, NaN, auto for tau, settings that are none */
    struct {
        unsigned flags;
        enum orient_setting tau, delay;
        double tau_ms, delay_ms;
        int want;
    } bad[] = {
        {ORIENT_UPDATE_TAU, ORIENT_SETTING_VALUE, 0, -1, 0, ORIENT_EBAD_VALUE},
        {ORIENT_UPDATE_TAU, ORIENT_SETTING_VALUE, 0, ORIENT_TAU_MS_MAX + 0.5, 0, ORIENT_EBAD_VALUE},
        {ORIENT_UPDATE_TAU, ORIENT_SETTING_VALUE, 0, NAN, 0, ORIENT_ENON_FINITE},
        {ORIENT_UPDATE_TAU, ORIENT_SETTING_VALUE, 0, INFINITY, 0, ORIENT_ENON_FINITE},
        {ORIENT_UPDATE_TAU, ORIENT_SETTING_AUTO, 0, 0, 0, ORIENT_EINVAL},
        {ORIENT_UPDATE_TAU, (enum orient_setting)7, 0, 0, 0, ORIENT_EINVAL},
        {ORIENT_UPDATE_DELAY, 0, ORIENT_SETTING_VALUE, 0, 60000.001, ORIENT_EBAD_VALUE},
        {ORIENT_UPDATE_DELAY, 0, ORIENT_SETTING_VALUE, 0, -1e-9, ORIENT_EBAD_VALUE},
        {ORIENT_UPDATE_DELAY, 0, (enum orient_setting) - 1, 0, 0, ORIENT_EINVAL},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        u = (struct orient_update){.flags = bad[i].flags,
                                   .tau = bad[i].tau,
                                   .delay = bad[i].delay,
                                   .tau_ms = bad[i].tau_ms,
                                   .delay_ms = bad[i].delay_ms};
        assert_int_equal(orient_set(x->c, "cam", &p, &u), bad[i].want);
        assert_int_equal(orient_rotate(x->c, "cam", dq, &u), bad[i].want);
    }
    /* without their flag the fields are not looked at */
    u = (struct orient_update){.tau = ORIENT_SETTING_AUTO, .tau_ms = NAN, .delay_ms = -5};
    assert_int_equal(orient_set(x->c, "cam", &p, &u), 0);
    m = sent(x, &n);
    assert_true(m.smoothing.tau == MSG_SETTING_KEEP && m.smoothing.delay == MSG_SETTING_KEEP);
    /* settings alone are nothing to set */
    p.flags = ORIENT_POSE_NO_Q;
    u = (struct orient_update){.flags = ORIENT_UPDATE_TAU, .tau_ms = 5};
    assert_int_equal(orient_set(x->c, "cam", &p, &u), ORIENT_EMISSING_FIELD);
    assert_int_equal(orient_rotate(x->c, "cam", NULL, &u), ORIENT_EMISSING_FIELD);
    assert_int_equal(fake_last(&x->f, &m), n); /* nothing more was sent */
}

#define OBJECT_POSE                                                                                \
    "\"name\":\"cam\",\"q\":[0,1,0,0],\"p\":[1,2,3],\"target\":[0,0,1,0],\"target_p\":[4,5,6],"    \
    "\"world_q\":[0,0,0,1],\"world_p\":[7,8,9],\"parent\":\"rig\",\"children\":2,"                 \
    "\"omega\":[0,0,0.5],\"vel\":[1,0,0],\"age\":0.25,\"updates\":17,\"mode\":\"interp\""

static void get_info_gives_every_field_and_the_smoothing_in_effect(void **state)
{
    struct fixture *x = *state;
    orient_object_info o;
    fake_object(&x->f, OBJECT_POSE ",\"tau_ms\":250.5,\"delay_ms\":63.108,\"delay\":\"auto\","
                                   "\"interval_ms\":33.301,\"spread_ms\":27.612");
    assert_int_equal(orient_get_info(x->c, "cam", &o), 0);
    assert_true(o.world.q[3] == 1 && o.world.p[2] == 9 && o.world.omega[2] == 0.5);
    assert_string_equal(o.world.parent, "rig");
    assert_int_equal(o.world.flags, ORIENT_POSE_P | ORIENT_POSE_PARENT | ORIENT_POSE_VELOCITY);
    assert_true(o.q[1] == 1 && o.p[0] == 1 && o.target[2] == 1 && o.target_p[2] == 6);
    assert_true(o.children == 2 && o.age == 0.25 && o.updates == 17);
    assert_int_equal(o.mode, ORIENT_MODE_INTERP);
    assert_true(o.tau_ms == 250.5 && o.delay_ms == 63.108 && o.delay_auto);
    assert_true(o.interval_ms == 33.301 && o.spread_ms == 27.612);
    /* a fixed delay: no estimate */
    fake_object(&x->f, OBJECT_POSE ",\"tau_ms\":100,\"delay_ms\":100,\"delay\":\"fixed\"");
    assert_int_equal(orient_get_info(x->c, "cam", &o), 0);
    assert_true(o.tau_ms == 100 && o.delay_ms == 100 && !o.delay_auto);
    assert_true(isnan(o.interval_ms) && isnan(o.spread_ms));
    /* a daemon from before the objects' own smoothing: NaN */
    fake_object(&x->f, OBJECT_POSE);
    assert_int_equal(orient_get_info(x->c, "cam", &o), 0);
    assert_true(isnan(o.tau_ms) && isnan(o.delay_ms) && !o.delay_auto);
    assert_true(o.updates == 17);
    orient_pose g; /* orient_get reads the same reply */
    assert_int_equal(orient_get(x->c, "cam", &g), 0);
    assert_true(g.p[0] == 7 && strcmp(g.parent, "rig") == 0);
    assert_int_equal(orient_get_info(x->c, "cam", NULL), ORIENT_EINVAL);
    assert_int_equal(orient_get_info(x->c, NULL, &o), ORIENT_EINVAL);
    assert_int_equal(orient_get_info(x->c, "bad name", &o), ORIENT_EBAD_NAME);
}

struct taps {
    size_t n;
    orient_tap_entry e[4];
};

static void on_tap(orient_client *c, const orient_tap_entry *e, void *data)
{
    struct taps *t = data;
    (void)c;
    if (t->n < 4) {
        t->e[t->n] = *e;
        t->e[t->n].name = t->e[t->n].parent = t->e[t->n].source = t->e[t->n].key = NULL;
        t->n++;
    }
}

static void tap_entries_give_the_objects_own_settings(void **state)
{
    struct fixture *x = *state;
    struct taps t = {0};
    orient_on_tap(x->c, on_tap, &t);
    assert_int_equal(orient_subscribe_ex(x->c, NULL, 0, 0, ORIENT_SUB_TAP), 0);
#define ENTRY(kind, extra)                                                                         \
    "{\"op\":\"tap\",\"kind\":\"" kind "\",\"name\":\"cam\",\"q\":[1,0,0,0],\"parent\":null,"      \
    "\"mode\":\"interp\"" extra ",\"at\":1,\"arrival\":1,\"source\":\"127.0.0.1:1\"}"
    fake_send(&x->f, ENTRY("set", ",\"tau_ms\":300,\"delay_ms\":\"auto\""));
    fake_send(&x->f, ENTRY("rotate", ",\"delay_ms\":12.5"));
    fake_send(&x->f, ENTRY("set", ""));
#undef ENTRY
    fake_send(&x->f, "{\"op\":\"tap\",\"kind\":\"delete\",\"name\":\"cam\",\"at\":2,"
                     "\"arrival\":2,\"source\":\"127.0.0.1:1\"}");
    double start = now_s();
    while (t.n < 4 && now_s() - start < 2)
        assert_true(orient_poll(x->c, 10) >= 0);
    assert_int_equal(t.n, 4);
    assert_true(t.e[0].tau == ORIENT_SETTING_VALUE && t.e[0].tau_ms == 300);
    assert_true(t.e[0].delay == ORIENT_SETTING_AUTO && t.e[0].delay_ms == 0);
    assert_true(t.e[1].tau == ORIENT_SETTING_DAEMON && t.e[1].tau_ms == 0);
    assert_true(t.e[1].delay == ORIENT_SETTING_VALUE && t.e[1].delay_ms == 12.5);
    assert_true(t.e[2].tau == ORIENT_SETTING_DAEMON && t.e[2].delay == ORIENT_SETTING_DAEMON);
    assert_int_equal(t.e[3].kind, ORIENT_TAP_DELETE);
    assert_true(t.e[3].tau == ORIENT_SETTING_DAEMON && t.e[3].delay == ORIENT_SETTING_DAEMON);
}

int main(void)
{
#define T(f) cmocka_unit_test_setup_teardown(f, setup, teardown)
    const struct CMUnitTest tests[] = {
        T(a_lost_part_leaves_the_previous_state_and_is_counted),
        T(an_incomplete_frame_is_given_up_after_its_time),
        T(reordered_parts_are_applied_together),
        T(a_keyframe_mid_stream_resets_the_world),
        T(removals_hold_against_late_datagrams),
        T(expired_cookies_are_renewed_under_a_live_subscription),
        T(a_daemon_restart_is_recovered_without_the_caller),
        T(batches_are_split_to_the_datagram_size),
        T(bad_input_is_refused_before_anything_is_sent),
        T(every_error_has_a_name),
        T(the_objects_own_smoothing_is_sent_as_given_and_checked_first),
        T(get_info_gives_every_field_and_the_smoothing_in_effect),
        T(tap_entries_give_the_objects_own_settings),
    };
#undef T
    return cmocka_run_group_tests(tests, NULL, NULL);
}
