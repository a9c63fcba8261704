/* tests/lib/test_client_orientd.c: liborient against the real orientd ($ORIENTD): what one
 * client publishes another sees (batches, parents, deletes), get and lookup, frames of many
 * parts assembled whole, a daemon killed and started again on its port, the libuv integration,
 * prediction from velocities, signed requests under --keys, and the objects' own smoothing set,
 * read back (orient_get_info) and tapped. Every wait has a deadline. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "keyfile.h"
#include "orient/orient.h"
#include "orient/orient_uv.h"
#include "orientd.h"

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec / 1e9;
}

static orient_client *open_to(const struct orientd *d)
{
    int err = 0;
    orient_client *c = orient_open("127.0.0.1", d->port, NULL, &err);
    assert_int_equal(err, 0);
    assert_non_null(c);
    return c;
}

/* Polls until the world holds n objects, or 5 s. */
static void poll_until_count(orient_client *c, size_t n)
{
    double start = now_s();
    while (orient_count(c) != n && now_s() - start < 5)
        assert_true(orient_poll(c, 50) >= 0);
    assert_int_equal(orient_count(c), n);
}

static const orient_pose *poll_until_found(orient_client *c, const char *name)
{
    double start = now_s();
    while (!orient_find(c, name) && now_s() - start < 5)
        assert_true(orient_poll(c, 50) >= 0);
    const orient_pose *p = orient_find(c, name);
    assert_non_null(p);
    return p;
}

static void what_one_client_publishes_another_sees(void **state)
{
    (void)state;
    struct orientd d;
    orientd_start(&d, NULL, "--tick-hz", "50", "--mode", "snap", NULL);
    orient_client *pub = open_to(&d), *sub = open_to(&d);
    const char *globs[] = {"player-*"};
    assert_int_equal(orient_subscribe(sub, globs, 1, 0), 0);
    assert_int_equal(orient_batch_begin(pub, ORIENT_UPDATE_ACK), 0);
    for (int i = 0; i < 20; i++) {
        char head[32], hand[32];
        snprintf(head, sizeof head, "player-%02d/head", i);
        snprintf(hand, sizeof hand, "player-%02d/hand", i);
        orient_pose h = {.q = {1, 0, 0, 0}, .p = {i, 1.7, 0}, .flags = ORIENT_POSE_P};
        orient_pose k = {.q = {1, 0, 0, 0},
                         .p = {0.3, -0.2, 0.4},
                         .parent = head,
                         .flags = ORIENT_POSE_P | ORIENT_POSE_PARENT};
        assert_int_equal(orient_set(pub, head, &h, NULL), 0);
        assert_int_equal(orient_set(pub, hand, &k, NULL), 0);
    }
    assert_int_equal(orient_batch_end(pub), 40);
    poll_until_count(sub, 40);
    const orient_pose *p = poll_until_found(sub, "player-07/hand");
    assert_string_equal(p->parent, "player-07/head");
    assert_true(fabs(p->p[0] - 7.3) < 1e-9); /* world pose: the head's position plus the hand's */
    orient_pose g;
    assert_int_equal(orient_get(pub, "player-07/hand", &g), 0);
    assert_string_equal(g.parent, "player-07/head");
    assert_int_equal(orient_lookup(pub, "player-07/head", "player-07/hand", &g), 0);
    assert_true(fabs(g.p[0] - 0.3) < 1e-9 && fabs(g.p[2] - 0.4) < 1e-9);
    assert_int_equal(orient_get(pub, "nobody", &g), ORIENT_EUNKNOWN_NAME);
    assert_true(strlen(orient_last_detail(pub)) > 0);
    assert_int_equal(orient_delete(pub, "player-07/head"), 0);
    poll_until_count(sub, 39);
    orient_close(pub);
    orient_close(sub);
    orientd_stop(&d);
}

static void frames_of_many_parts_are_assembled_whole(void **state)
{
    (void)state;
    struct orientd d;
    orientd_start(&d, NULL, "--payload-size", "1024", "--keyframe-ms", "200", NULL);
    orient_client *pub = open_to(&d), *sub = open_to(&d);
    assert_int_equal(orient_batch_begin(pub, ORIENT_UPDATE_ACK), 0);
    for (int i = 0; i < 600; i++) {
        char name[32];
        snprintf(name, sizeof name, "crowd/%03d", i);
        orient_pose p = {.q = {1, 0, 0, 0}, .p = {i, 0, 0}, .flags = ORIENT_POSE_P};
        assert_int_equal(orient_set(pub, name, &p, NULL), 0);
    }
    assert_int_equal(orient_batch_end(pub), 600);
    assert_int_equal(orient_subscribe(sub, NULL, 0, 20), 0);
    poll_until_count(sub, 600);
    orient_counters k;
    orient_counters_get(sub, &k);
    assert_int_equal(k.parts_lost, 0);
    orient_close(pub);
    orient_close(sub);
    orientd_stop(&d);
}

static void a_restarted_daemon_is_followed_without_the_caller(void **state)
{
    (void)state;
    struct orientd d;
    orientd_start(&d, NULL, "--tick-hz", "50", NULL);
    orient_client *c = open_to(&d);
    orient_pose p = {.q = {1, 0, 0, 0}};
    struct orient_update ack = {.flags = ORIENT_UPDATE_ACK};
    assert_int_equal(orient_set(c, "before", &p, &ack), 0);
    assert_int_equal(orient_subscribe(c, NULL, 0, 20), 0);
    poll_until_found(c, "before");
    char port[8];
    memcpy(port, d.port, sizeof port);
    orientd_stop(&d);
    for (double t0 = now_s(); now_s() - t0 < 0.3;)
        assert_true(orient_poll(c, 20) >= 0); /* nothing answers: no error either */
    orientd_start(&d, port, "--tick-hz", "50", NULL);
    orient_client *pub = open_to(&d);
    assert_int_equal(orient_set(pub, "after", &p, &ack), 0);
    poll_until_found(c, "after");
    poll_until_count(c, 1); /* "before" died with the old daemon */
    orient_counters k;
    orient_counters_get(c, &k);
    assert_true(k.renewals >= 1);
    orient_close(pub);
    orient_close(c);
    orientd_stop(&d);
}

struct uv_run_state {
    int frames;
    uv_loop_t *loop;
};

static void on_uv_frame(orient_client *c, const orient_frame *f, void *data)
{
    struct uv_run_state *s = data;
    (void)c, (void)f;
    if (++s->frames == 5)
        uv_stop(s->loop);
}

static void on_uv_deadline(uv_timer_t *t)
{
    uv_stop(t->loop);
}

static void a_libuv_loop_runs_the_client(void **state)
{
    (void)state;
    struct orientd d;
    orientd_start(&d, NULL, "--tick-hz", "50", NULL);
    orient_client *c = open_to(&d);
    uv_loop_t loop;
    uv_timer_t deadline;
    struct uv_run_state s = {.loop = &loop};
    assert_int_equal(uv_loop_init(&loop), 0);
    uv_timer_init(&loop, &deadline);
    uv_timer_start(&deadline, on_uv_deadline, 5000, 0);
    assert_int_equal(orient_subscribe(c, NULL, 0, 20), 0);
    assert_int_equal(orient_uv_start(c, &loop, on_uv_frame, &s), 0);
    assert_int_equal(orient_uv_start(c, &loop, on_uv_frame, &s), ORIENT_EALREADY);
    uv_run(&loop, UV_RUN_DEFAULT);
    assert_int_equal(s.frames, 5); /* empty frames mark each tick: 5 of them in 0.25 s */
    orient_uv_stop(c);
    orient_close(c);
    uv_close((uv_handle_t *)&deadline, NULL);
    uv_run(&loop, UV_RUN_DEFAULT); /* the close callbacks free the client's handles */
    assert_int_equal(uv_loop_close(&loop), 0);
    orientd_stop(&d);
}

static void moving_objects_are_predicted_from_their_velocities(void **state)
{
    (void)state;
    struct orientd d;
    orientd_start(&d, NULL, "--tick-hz", "50", "--smoothing-ms", "2000", NULL);
    orient_client *pub = open_to(&d), *sub = open_to(&d);
    assert_int_equal(orient_subscribe_ex(sub, NULL, 0, 0, ORIENT_SUB_VELOCITY), 0);
    orient_pose p = {.q = {1, 0, 0, 0}, .flags = ORIENT_POSE_P};
    assert_int_equal(orient_set(pub, "cart", &p, NULL), 0);
    poll_until_found(sub, "cart");
    p.p[0] = 10; /* follow mode over 2 s: moving for a while */
    assert_int_equal(orient_set(pub, "cart", &p, NULL), 0);
    const orient_pose *now = NULL;
    for (double t0 = now_s(); now_s() - t0 < 5;) {
        assert_true(orient_poll(sub, 50) >= 0);
        now = orient_find(sub, "cart");
        if (now && (now->flags & ORIENT_POSE_VELOCITY) && now->vel[0] > 0)
            break;
    }
    assert_non_null(now);
    assert_true(now->flags & ORIENT_POSE_VELOCITY);
    orient_pose later;
    assert_int_equal(orient_predict(sub, "cart", 0.5, &later), 0);
    assert_true(fabs(later.p[0] - (now->p[0] + 0.5 * now->vel[0])) < 1e-9);
    assert_int_equal(orient_predict(sub, "cart", NAN, &later), ORIENT_EINVAL);
    orient_close(pub);
    orient_close(sub);
    orientd_stop(&d);
}

struct tap_log {
    size_t n;
    orient_tap_entry e[8];
    char names[8][ORIENT_NAME_MAX + 1];
};

static void on_tap(orient_client *c, const orient_tap_entry *e, void *data)
{
    struct tap_log *log = data;
    (void)c;
    if (log->n == 8)
        return;
    snprintf(log->names[log->n], sizeof log->names[0], "%s", e->name);
    log->e[log->n] = *e;
    log->e[log->n].name = log->names[log->n]; /* borrowed for the call: kept here */
    log->e[log->n].parent = log->e[log->n].source = log->e[log->n].key = NULL;
    log->n++;
}

static void a_tap_delivers_every_applied_update(void **state)
{
    (void)state;
    struct orientd d;
    orientd_start(&d, NULL, "--sub-timeout", "1", NULL);
    orient_client *pub = open_to(&d), *tap = open_to(&d);
    const char *const globs[] = {"t/*"};
    assert_int_equal(orient_subscribe_ex(tap, globs, 1, 30, ORIENT_SUB_TAP), ORIENT_EINVAL);
    assert_int_equal(orient_subscribe_ex(tap, globs, 1, 0, ORIENT_SUB_TAP | ORIENT_SUB_LOCAL),
                     ORIENT_EINVAL);
    struct tap_log log = {0};
    orient_on_tap(tap, on_tap, &log);
    assert_int_equal(orient_subscribe_ex(tap, globs, 1, 0, ORIENT_SUB_TAP), 0);
    orient_pose p = {.q = {0, 0, 0, 2}, .p = {1, 2, 3}, .flags = ORIENT_POSE_P};
    struct orient_update u = {.flags = ORIENT_UPDATE_SEQ | ORIENT_UPDATE_T | ORIENT_UPDATE_ACK,
                              .seq = 9,
                              .t = 4.25,
                              .mode = ORIENT_MODE_SNAP};
    assert_int_equal(orient_set(pub, "t/a", &p, &u), 0);
    assert_int_equal(orient_set(pub, "elsewhere", &p, NULL), 0);
    assert_int_equal(orient_delete(pub, "t/a"), 0);
    double t0 = now_s();
    while (log.n < 2 && now_s() - t0 < 5)
        assert_true(orient_poll(tap, 50) >= 0);
    assert_int_equal(log.n, 2);
    const orient_tap_entry *e = &log.e[0];
    assert_int_equal(e->kind, ORIENT_TAP_SET);
    assert_string_equal(e->name, "t/a");
    assert_true(e->q[0] == 0 && e->q[3] == 1 && e->p[2] == 3); /* normalized, exactly */
    assert_int_equal(e->mode, ORIENT_MODE_SNAP);
    assert_int_equal(e->flags, ORIENT_TAP_P | ORIENT_TAP_SEQ | ORIENT_TAP_T);
    assert_true(e->seq == 9 && e->t == 4.25 && e->at <= e->arrival);
    assert_int_equal(log.e[1].kind, ORIENT_TAP_DELETE);
    assert_int_equal(orient_count(tap), 0); /* a tap fills no world */
    /* a quiet tap outlives its 1 s expiry: the renewals keep it */
    for (t0 = now_s(); now_s() - t0 < 1.6;)
        assert_true(orient_poll(tap, 100) >= 0);
    /* pub has not run its loop for 1.6 s, more than its timeout: the request still waits */
    assert_int_equal(orient_set(pub, "t/b", &p, &u), 0);
    for (t0 = now_s(); log.n < 3 && now_s() - t0 < 5;)
        assert_true(orient_poll(tap, 50) >= 0);
    assert_string_equal(log.names[2], "t/b");
    orient_close(pub);
    orient_close(tap);
    orientd_stop(&d);
}

static void signed_requests_need_their_key(void **state)
{
    (void)state;
    char dir[] = "/tmp/orient-keys-XXXXXX", path[64], line[512];
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/keys", dir);
    assert_true(keyfile_generate(line, sizeof line, "arm", "write:arm/* read:*") > 0);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(line, f);
    fclose(f);
    chmod(path, 0600);
    struct orientd d;
    orientd_start(&d, NULL, "--keys", path, NULL);
    struct orient_options o;
    orient_options_init(&o);
    o.key_file = path;
    orient_client *keyed = orient_open("127.0.0.1", d.port, &o, NULL), *anon = open_to(&d);
    assert_non_null(keyed);
    orient_pose p = {.q = {1, 0, 0, 0}};
    struct orient_update ack = {.flags = ORIENT_UPDATE_ACK};
    assert_int_equal(orient_set(keyed, "arm/wrist", &p, &ack), 0);
    assert_int_equal(orient_set(keyed, "door", &p, &ack), ORIENT_EFORBIDDEN);
    assert_int_equal(orient_set(anon, "arm/wrist", &p, &ack), ORIENT_EFORBIDDEN);
    assert_int_equal(orient_subscribe(keyed, NULL, 0, 20), 0);
    poll_until_found(keyed, "arm/wrist");
    o.key_name = "nobody";
    int err = 0;
    assert_null(orient_open("127.0.0.1", d.port, &o, &err));
    assert_int_equal(err, ORIENT_EINVAL);
    orient_close(keyed);
    orient_close(anon);
    orientd_stop(&d);
    unlink(path);
    rmdir(dir);
}

static void the_objects_own_smoothing_is_set_read_back_and_tapped(void **state)
{
    (void)state;
    struct orientd d;
    orientd_start(&d, NULL, "--smoothing-ms", "40", "--interp-delay-ms", "auto", NULL);
    orient_client *pub = open_to(&d), *tap = open_to(&d);
    const char *const globs[] = {"own/*"};
    struct tap_log log = {0};
    orient_on_tap(tap, on_tap, &log);
    assert_int_equal(orient_subscribe_ex(tap, globs, 1, 0, ORIENT_SUB_TAP), 0);
    orient_pose p = {.q = {1, 0, 0, 0}};
    orient_object_info o;
    struct orient_update u = {.flags = ORIENT_UPDATE_ACK};
    assert_int_equal(orient_set(pub, "own/cam", &p, &u), 0); /* the daemon's */
    assert_int_equal(orient_get_info(pub, "own/cam", &o), 0);
    assert_true(o.tau_ms == 40 && o.delay_auto && o.updates == 1);
    assert_int_equal(o.mode, ORIENT_MODE_FOLLOW);
    u = (struct orient_update){.flags = ORIENT_UPDATE_ACK | ORIENT_UPDATE_TAU | ORIENT_UPDATE_DELAY,
                               .tau_ms = 250.5,
                               .delay_ms = 12.5};
    assert_int_equal(orient_set(pub, "own/cam", &p, &u), 0);
    assert_int_equal(orient_get_info(pub, "own/cam", &o), 0);
    assert_true(o.tau_ms == 250.5 && o.delay_ms == 12.5 && !o.delay_auto);
    assert_true(isnan(o.interval_ms) && isnan(o.spread_ms));
    double dq[4] = {0, 0, 0, 1};
    u = (struct orient_update){.flags = ORIENT_UPDATE_ACK | ORIENT_UPDATE_TAU,
                               .tau = ORIENT_SETTING_DAEMON};
    assert_int_equal(orient_rotate(pub, "own/cam", dq, &u), 0);
    assert_int_equal(orient_get_info(pub, "own/cam", &o), 0);
    assert_true(o.tau_ms == 40 && o.delay_ms == 12.5 && !o.delay_auto); /* the delay kept */
    assert_true(fabs(o.target[3]) == 1);
    /* out of range: the client's check, the daemon's rule */
    u = (struct orient_update){.flags = ORIENT_UPDATE_ACK | ORIENT_UPDATE_DELAY,
                               .delay_ms = ORIENT_DELAY_MS_MAX + 1};
    assert_int_equal(orient_set(pub, "own/cam", &p, &u), ORIENT_EBAD_VALUE);
    /* an interp object of its own auto delay, fed at 100 Hz with t, in batches */
    for (int i = 0; i < 40; i++) {
        u = (struct orient_update){.flags = ORIENT_UPDATE_T | ORIENT_UPDATE_DELAY,
                                   .t = 0.01 * i,
                                   .mode = ORIENT_MODE_INTERP,
                                   .delay = ORIENT_SETTING_AUTO};
        assert_int_equal(orient_batch_begin(pub, i == 39 ? ORIENT_UPDATE_ACK : 0), 0);
        assert_int_equal(orient_set(pub, "own/hand", &p, &u), 0);
        assert_int_equal(orient_batch_end(pub), 1);
        nanosleep(&(struct timespec){.tv_nsec = 10000000}, NULL);
    }
    assert_int_equal(orient_get_info(pub, "own/hand", &o), 0);
    assert_int_equal(o.mode, ORIENT_MODE_INTERP);
    assert_true(o.delay_auto && o.tau_ms == 40);
    assert_true(o.interval_ms >= 5 && o.interval_ms <= 40 && o.spread_ms >= 0);
    assert_true(o.delay_ms > 0 && o.delay_ms <= 500);
    /* the tap gave each set and rotate the settings the object had after it */
    double t0 = now_s();
    while (log.n < 5 && now_s() - t0 < 5)
        assert_true(orient_poll(tap, 50) >= 0);
    assert_true(log.n >= 5);
    assert_true(log.e[0].tau == ORIENT_SETTING_DAEMON && log.e[0].delay == ORIENT_SETTING_DAEMON);
    assert_true(log.e[1].tau == ORIENT_SETTING_VALUE && log.e[1].tau_ms == 250.5);
    assert_true(log.e[1].delay == ORIENT_SETTING_VALUE && log.e[1].delay_ms == 12.5);
    assert_int_equal(log.e[2].kind, ORIENT_TAP_ROTATE);
    assert_true(log.e[2].tau == ORIENT_SETTING_DAEMON && log.e[2].delay_ms == 12.5);
    assert_string_equal(log.names[3], "own/hand");
    assert_true(log.e[3].tau == ORIENT_SETTING_DAEMON && log.e[3].delay == ORIENT_SETTING_AUTO);
    orient_close(pub);
    orient_close(tap);
    orientd_stop(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(what_one_client_publishes_another_sees),
        cmocka_unit_test(frames_of_many_parts_are_assembled_whole),
        cmocka_unit_test(a_restarted_daemon_is_followed_without_the_caller),
        cmocka_unit_test(a_libuv_loop_runs_the_client),
        cmocka_unit_test(moving_objects_are_predicted_from_their_velocities),
        cmocka_unit_test(signed_requests_need_their_key),
        cmocka_unit_test(a_tap_delivers_every_applied_update),
        cmocka_unit_test(the_objects_own_smoothing_is_set_read_back_and_tapped),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
