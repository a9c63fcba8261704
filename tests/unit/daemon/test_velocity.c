/* tests/unit/daemon/test_velocity.c: positions and velocities through the request path and the
 * tick (daemontest.h), with time passed in: a steady spin and a steady drift give omega and vel
 * within 1 % in follow and in interp; a child of a spinning parent moves as a rigid body; a
 * settled object has no velocity, and frames leave it out; follow moves a position by the same
 * fraction as its orientation, within --max-mps. */
#include "daemontest.h"

#define HZ 60.0
#define DT (1.0 / HZ)

static double vec3_dist(vec3 a, vec3 b)
{
    return vec3_norm(vec3_sub(a, b));
}

/* Sends text from port 1; returns the replies it caused. */
static size_t send_from(struct dt *t, const char *text, double now)
{
    struct netaddr a = dt_addr(1);
    return dt_send(t, &a, text, now);
}

/* The get reply prints vectors with 17 digits, so its velocities are exact; the relative error
 * of a velocity against the expected one. */
static double rel_err(vec3 got, vec3 want)
{
    return vec3_dist(got, want) / vec3_norm(want);
}

static struct netaddr subscribe(struct dt *t, uint16_t port, const char *fields, double now)
{
    struct netaddr a = dt_addr(port);
    char req[256];
    snprintf(req, sizeof req, "{\"op\":\"subscribe\"%s%s}", fields[0] ? "," : "", fields);
    t->sink.proven = true;
    assert_int_equal(dt_send(t, &a, req, now), 1);
    t->sink.proven = false;
    assert_int_equal(dt_last(t).op, MSG_REPLY_SUBSCRIBED);
    return a;
}

/* A steady motion: orientation angle w t about axis, position v t, sent every tick (follow) or
 * at 30 Hz with t (interp), for `seconds`; returns the time reached. */
static double drive(struct dt *t, const char *name, const char *mode, vec3 axis, double w, vec3 v,
                    double seconds, bool with_t)
{
    double now = 1.0;
    int ticks = (int)(seconds * HZ);
    for (int i = 0; i < ticks; i++, now += DT) {
        bool send = !with_t || i % 2 == 0; /* interp: 30 Hz samples */
        if (send) {
            quat q = quat_from_axis_angle(axis, w * now);
            char req[400];
            int n = snprintf(req, sizeof req,
                             "{\"op\":\"set\",\"name\":\"%s\",\"q\":[%.17g,%.17g,%.17g,%.17g],"
                             "\"p\":[%.17g,%.17g,%.17g],\"mode\":\"%s\"",
                             name, q.w, q.x, q.y, q.z, v.x * now, v.y * now, v.z * now, mode);
            if (with_t)
                n += snprintf(req + n, sizeof req - (size_t)n, ",\"t\":%.17g", now);
            snprintf(req + n, sizeof req - (size_t)n, "}");
            assert_int_equal(send_from(t, req, now), 0);
        }
        dt_tick(t, now, DT);
    }
    return now;
}

static void a_steady_spin_and_drift_give_omega_and_vel_within_1_percent_in_follow(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    vec3 axis = {0, 0, 1}, v = {0.5, 0, -0.2};
    double w = QUAT_PI / 2; /* 90 degrees a second */
    double now = drive(t, "spin", "follow", axis, w, v, 3.0, false);
    struct msg_reply r = dt_get(t, "spin", now);
    double eo = rel_err(r.omega, vec3_scale(axis, w)), ev = rel_err(r.vel, v);
    print_message("follow: omega error %.2e, vel error %.2e (relative)\n", eo, ev);
    assert_true(eo < 0.01);
    assert_true(ev < 0.01);
    dt_free(t);
}

static void a_steady_spin_and_drift_give_omega_and_vel_within_1_percent_in_interp(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    vec3 axis = {0.6, -0.8, 0}, v = {0, 1.5, 0.25};
    double w = 2.0;
    double now = drive(t, "spin", "interp", axis, w, v, 2.0, true);
    struct msg_reply r = dt_get(t, "spin", now);
    double eo = rel_err(r.omega, vec3_scale(axis, w)), ev = rel_err(r.vel, v);
    print_message("interp: omega error %.2e, vel error %.2e (relative)\n", eo, ev);
    assert_true(eo < 0.01);
    assert_true(ev < 0.01);
    dt_free(t);
}

/* A child at a fixed offset under a spinning, drifting parent moves as a rigid body: the same
 * angular velocity, and vel_parent + omega x (p_child - p_parent) in the world frame. */
static void a_child_of_a_spinning_parent_moves_with_it_as_a_rigid_body(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    assert_int_equal(send_from(t, "{\"op\":\"set\",\"name\":\"base\",\"q\":[1,0,0,0]}", 0.5), 0);
    assert_int_equal(send_from(t,
                               "{\"op\":\"set\",\"name\":\"tip\",\"p\":[1,0.5,0],\"parent\":"
                               "\"base\",\"mode\":\"snap\"}",
                               0.5),
                     0);
    vec3 axis = {0, 0, 1}, v = {0.1, 0, 0};
    double w = 1.0;
    double now = drive(t, "base", "follow", axis, w, v, 3.0, false);
    struct msg_reply base = dt_get(t, "base", now), tip = dt_get(t, "tip", now);
    vec3 r = vec3_sub(tip.world_p, base.world_p);
    vec3 want = vec3_add(base.vel, vec3_cross(base.omega, r));
    assert_true(rel_err(tip.omega, base.omega) < 1e-9);
    assert_true(rel_err(tip.vel, want) < 1e-9);
    assert_true(vec3_norm(tip.vel) > 0.5 * w * vec3_norm(r)); /* not trivially zero */
    dt_free(t);
}

/* Once the motion stops, the object settles: zero velocity in get, and frames of a velocity
 * subscription carry omega and vel only while it moves. */
static void a_settled_object_has_no_velocity_and_frames_leave_it_out(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    struct netaddr s = subscribe(t, 900, "\"velocity\":true", 0.5);
    double now = drive(t, "spin", "follow", (vec3){0, 0, 1}, 1.0, (vec3){0, 0.3, 0}, 1.0, false);
    struct dt_frame f;
    dt_frame_to(t, 0, &s, &f); /* the last tick's frame: the velocity of the last step */
    const struct dt_entry *e = dt_entry_of(&f, "spin");
    assert_non_null(e);
    assert_true(e->has_velocity && e->has_p);
    struct msg_reply moving = dt_get(t, "spin", now);
    assert_true(vec3_dist(e->omega, moving.omega) < 1e-8 && vec3_dist(e->vel, moving.vel) < 1e-8);
    assert_true(fabs(e->omega.z - 1.0) < 0.01);
    size_t from;
    for (int i = 0; i < 600 && store_moving_count(&t->st.store) > 0; i++)
        dt_tick(t, now += DT, DT); /* no more updates: it settles */
    assert_int_equal(store_moving_count(&t->st.store), 0);
    struct msg_reply r = dt_get(t, "spin", now);
    assert_true(vec3_norm(r.omega) == 0 && vec3_norm(r.vel) == 0);
    /* the keyframe lists it without velocities */
    from = t->sent.n;
    for (int i = 0; i < 70; i++)
        dt_tick(t, now += DT, DT);
    bool seen = false;
    for (size_t i = from; i < t->sent.n; i++)
        seen |= strstr(t->sent.d[i].data, "\"spin\"") != NULL;
    assert_true(seen);
    for (size_t i = from; i < t->sent.n; i++)
        assert_null(strstr(t->sent.d[i].data, "omega"));
    dt_free(t);
}

/* Follow moves p by the same exp(-dt/tau) fraction as q; --max-mps caps the distance a tick. */
static void follow_moves_a_position_by_the_fraction_of_the_step_within_the_speed_cap(void **state)
{
    (void)state;
    struct config cfg;
    config_defaults(&cfg);
    cfg.rate_limit = 0;
    struct dt *t = dt_new(&cfg);
    assert_int_equal(send_from(t, "{\"op\":\"set\",\"name\":\"a\",\"p\":[0,0,0]}", 0.0), 0);
    assert_int_equal(send_from(t, "{\"op\":\"set\",\"name\":\"a\",\"p\":[1,0,0]}", 0.0), 0);
    dt_tick(t, DT, DT);
    double f = -expm1(-DT / 0.1);
    struct msg_reply r = dt_get(t, "a", DT);
    assert_true(fabs(r.p.x - f) < 1e-12 && r.p.y == 0 && r.p.z == 0);
    assert_true(fabs(r.vel.x - f / DT) < 1e-9);
    dt_free(t);

    cfg.max_mps = 0.6; /* 1 cm a tick at 60 Hz */
    t = dt_new(&cfg);
    assert_int_equal(send_from(t, "{\"op\":\"set\",\"name\":\"a\",\"p\":[0,0,0]}", 0.0), 0);
    assert_int_equal(send_from(t, "{\"op\":\"set\",\"name\":\"a\",\"p\":[0,0,10]}", 0.0), 0);
    double now = 0;
    for (int i = 0; i < 60; i++)
        dt_tick(t, now += DT, DT);
    r = dt_get(t, "a", now);
    assert_true(fabs(r.p.z - 0.6) < 1e-9); /* one second at the cap */
    assert_true(fabs(r.vel.z - 0.6) < 1e-9);
    dt_free(t);
}

/* A set of a position alone keeps the orientation; a rotate's dp moves along the parent's axes
 * (world) or the object's own (local). */
static void positions_compose_as_the_protocol_says(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    assert_int_equal(send_from(t,
                               "{\"op\":\"set\",\"name\":\"a\",\"rotvec\":[0,0,1.5707963267948966],"
                               "\"mode\":\"snap\"}",
                               0.0),
                     0);
    assert_int_equal(send_from(t, "{\"op\":\"set\",\"name\":\"a\",\"p\":[1,2,3]}", 0.0), 0);
    struct msg_reply r = dt_get(t, "a", 0.0);
    assert_rot_near(r.target, quat_z(QUAT_PI / 2), 1e-9);
    assert_true(r.target_p.x == 1 && r.target_p.y == 2 && r.target_p.z == 3);
    assert_int_equal(send_from(t, "{\"op\":\"rotate\",\"name\":\"a\",\"dp\":[1,0,0]}", 0.0), 0);
    r = dt_get(t, "a", 0.0);
    assert_true(vec3_dist(r.target_p, (vec3){2, 2, 3}) < 1e-12); /* along the world x */
    assert_int_equal(
        send_from(t, "{\"op\":\"rotate\",\"name\":\"a\",\"dp\":[1,0,0],\"frame\":\"local\"}", 0.0),
        0);
    r = dt_get(t, "a", 0.0);
    assert_true(vec3_dist(r.target_p, (vec3){2, 3, 3}) < 1e-12); /* its x is the world's y */
    dt_free(t);
}

/* A set that only changes the parent adds no interp sample: a sample of the old target at the
 * arrival time would be sorted after a sender's later-arriving sample stamped earlier, and leave
 * the object on the old pose for good (found by test_tree's author). */
static void a_change_of_parent_alone_adds_no_interp_sample(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    send_from(t, "{\"op\":\"set\",\"name\":\"P\",\"q\":[1,0,0,0],\"p\":[0,0,0],\"mode\":\"snap\"}",
              0.0);
    send_from(t, "{\"op\":\"set\",\"name\":\"a\",\"p\":[0,0,0],\"t\":0,\"mode\":\"interp\"}", 0.0);
    double now = 0;
    for (; now < 1.0; now += 0.025)
        dt_tick(t, now, 0.025);
    send_from(t, "{\"op\":\"set\",\"name\":\"a\",\"p\":[1,0,0],\"t\":1}", 1.0);
    for (; now < 1.5; now += 0.025)
        dt_tick(t, now, 0.025);
    assert_int_equal(send_from(t, "{\"op\":\"set\",\"name\":\"a\",\"parent\":\"P\"}", 1.5), 0);
    for (; now < 1.6; now += 0.025)
        dt_tick(t, now, 0.025);
    send_from(t, "{\"op\":\"set\",\"name\":\"a\",\"p\":[2,0,0],\"t\":1.4}", 1.6);
    for (; now < 3.0; now += 0.025)
        dt_tick(t, now, 0.025);
    struct msg_reply r = dt_get(t, "a", now);
    assert_true(fabs(r.p.x - 2) < 1e-12 && fabs(r.target_p.x - 2) < 1e-12);
    dt_free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_steady_spin_and_drift_give_omega_and_vel_within_1_percent_in_follow),
        cmocka_unit_test(a_steady_spin_and_drift_give_omega_and_vel_within_1_percent_in_interp),
        cmocka_unit_test(a_child_of_a_spinning_parent_moves_with_it_as_a_rigid_body),
        cmocka_unit_test(a_settled_object_has_no_velocity_and_frames_leave_it_out),
        cmocka_unit_test(follow_moves_a_position_by_the_fraction_of_the_step_within_the_speed_cap),
        cmocka_unit_test(positions_compose_as_the_protocol_says),
        cmocka_unit_test(a_change_of_parent_alone_adds_no_interp_sample),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
