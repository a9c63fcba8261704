/* tests/unit/daemon/test_smooth.c: applying updates and stepping objects (daemon/smooth.h):
 * follow's exp(-dt/tau) decay, no overshoot, settling, the speed cap, snap, teleport,
 * composition, modes, interp through the tick, and that settled objects cost nothing. */
#include "testutil.h"

#include <uv.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "interp.h"
#include "smooth.h"

struct fixture {
    struct store s;
    struct smooth_config c;
};

static int setup(void **state)
{
    struct fixture *f = calloc(1, sizeof *f);
    if (f == NULL || store_init(&f->s, 1000) != 0)
        return -1;
    smooth_config_default(&f->c);
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    struct fixture *f = *state;
    store_close(&f->s);
    free(f);
    return 0;
}

static struct store_object *object(struct fixture *f, const char *name)
{
    struct store_object *o;
    bool created;
    assert_int_equal(store_get_or_create(&f->s, name, strlen(name), 0, &o, &created), 0);
    return o;
}

static void apply(struct fixture *f, struct store_object *o, enum smooth_op op, quat q,
                  enum msg_mode mode, bool teleport, double now, uint64_t tick)
{
    struct smooth_update u = {
        .op = op, .has_q = true, .q = q, .mode = mode, .teleport = teleport, .sample_t = now};
    assert_int_equal(smooth_apply(&f->c, &f->s, o, &u, now, tick), 0);
}

static void set(struct fixture *f, struct store_object *o, quat q, double now, uint64_t tick)
{
    apply(f, o, SMOOTH_SET, q, MSG_MODE_DEFAULT, false, now, tick);
}

static void the_defaults_are_the_daemons_flags(void **state)
{
    (void)state;
    struct smooth_config c;
    memset(&c, 0xff, sizeof c);
    smooth_config_default(&c);
    assert_true(c.tau_s == 0.1);
    assert_true(c.max_rad_per_s == 0);
    assert_true(c.settle_rad == 1e-6);
    assert_true(c.interp_delay_s == 0.1);
    assert_true(c.max_extrapolate_s == 0);
    assert_int_equal(c.default_mode, MSG_MODE_FOLLOW);
}

static void a_request_becomes_an_update(void **state)
{
    (void)state;
    struct msg_update req;
    struct smooth_update u;
    memset(&req, 0, sizeof req);
    req.op = MSG_OP_ROTATE;
    req.space = MSG_SPACE_LOCAL;
    req.form = MSG_ORIENT_Q;
    req.q = quat_z(1);
    req.has_p = true;
    req.p = (vec3){1, 2, 3};
    req.mode = MSG_MODE_SNAP;
    req.teleport = true;
    assert_true(smooth_update_from_msg(&req, 7.5, &u));
    assert_int_equal(u.op, SMOOTH_ROTATE_LOCAL);
    assert_true(u.has_q && same_components(u.q, quat_z(1)));
    assert_true(u.has_p && u.p.x == 1 && u.p.y == 2 && u.p.z == 3);
    assert_int_equal(u.mode, MSG_MODE_SNAP);
    assert_true(u.teleport);
    assert_true(u.sample_t == 7.5);
    req.space = MSG_SPACE_WORLD;
    assert_true(smooth_update_from_msg(&req, 0, &u));
    assert_int_equal(u.op, SMOOTH_ROTATE_WORLD);
    req.op = MSG_OP_SET;
    req.form = MSG_ORIENT_NONE; /* a set of a position alone keeps the orientation */
    req.q = quat_identity();
    assert_true(smooth_update_from_msg(&req, 0, &u));
    assert_int_equal(u.op, SMOOTH_SET);
    assert_false(u.has_q);
    req.op = MSG_OP_GET;
    u.op = SMOOTH_ROTATE_WORLD;
    assert_false(smooth_update_from_msg(&req, 0, &u));
    assert_int_equal(u.op, SMOOTH_ROTATE_WORLD); /* untouched */
}

static void a_new_object_starts_at_its_first_target(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    set(f, o, quat_z(2), 1.0, 5);
    assert_true(same_components(o->shown, quat_z(2)));
    assert_true(same_components(o->target, quat_z(2)));
    assert_false(store_is_moving(o)); /* no swing from identity */
    assert_int_equal(o->shown_tick, 5);
    assert_ptr_equal(store_changed_newest(&f->s), o);
    assert_int_equal(o->updates, 1);
    assert_true(o->updated == 1.0);
    assert_int_equal(o->mode, MSG_MODE_FOLLOW);
}

static void a_new_object_at_identity_is_still_announced(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    set(f, o, quat_identity(), 1.0, 3);
    assert_int_equal(o->shown_tick, 3);
}

static void follow_shrinks_the_angle_by_exp_of_minus_dt_over_tau_each_step(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    set(f, o, quat_identity(), 0, 1);
    set(f, o, quat_z(1.0), 0, 2);
    assert_true(store_is_moving(o));
    const double dts[] = {1.0 / 60, 1.0 / 60, 0.004, 0.033, 1.0 / 1000, 0.05};
    double now = 0, angle = quat_angle(o->shown, o->target);
    for (size_t i = 0; i < sizeof dts / sizeof dts[0]; i++) {
        now += dts[i];
        assert_true(smooth_step(&f->c, &f->s, o, now, dts[i], 2 + i));
        double next = quat_angle(o->shown, o->target);
        assert_true(fabs(next / angle - exp(-dts[i] / f->c.tau_s)) < 1e-9);
        assert_int_equal(o->shown_tick, 2 + i);
        angle = next;
    }
}

static void a_follow_step_is_the_slerp_of_the_decay_fraction(void **state)
{
    struct fixture *f = *state;
    struct rng g = {0x51e};
    for (int k = 0; k < 1000; k++) {
        struct store_object *o = object(f, "a");
        quat from = rng_quat(&g), to = rng_quat(&g);
        double dt = 0.001 + 0.1 * rng_unit(&g);
        set(f, o, from, 0, 1);
        set(f, o, to, 0, 1);
        smooth_step(&f->c, &f->s, o, 0, dt, 2);
        assert_rot_near(o->shown, quat_slerp(from, to, -expm1(-dt / f->c.tau_s)), 1e-12);
        assert_true(fabs(quat_norm(o->shown) - 1) < 1e-15);
        store_remove(&f->s, o);
    }
}

/* Small and large angles take different trigonometry (series below a half angle of 0.125, libm
 * above): both must land exactly on the geodesic, at f of the angle. */
static void follow_steps_are_exact_at_every_angle_size(void **state)
{
    struct fixture *f = *state;
    struct rng g = {0xa9e};
    for (int k = 0; k < 4000; k++) {
        struct store_object *o = object(f, "a");
        quat from = rng_quat(&g);
        vec3 axis = {rng_unit(&g) - 0.5, rng_unit(&g) - 0.5, rng_unit(&g) - 0.5};
        double angle = k < 200 ? 0.248 + 0.004 * rng_unit(&g)          /* around the switch */
                               : pow(10.0, -5.0 + 5.5 * rng_unit(&g)); /* 1e-5 .. 3.16 */
        if (angle > 3.1)
            angle = 3.1;
        double dt = 0.0005 + 0.05 * rng_unit(&g), frac = -expm1(-dt / f->c.tau_s);
        quat to = quat_mul(from, quat_from_axis_angle(axis, angle));
        set(f, o, from, 0, 1);
        set(f, o, to, 0, 1);
        smooth_step(&f->c, &f->s, o, 0, dt, 2);
        quat want = quat_mul(from, quat_from_axis_angle(axis, frac * angle));
        assert_rot_near(o->shown, want, 2e-15);
        double left = quat_angle(o->shown, to);
        assert_true(fabs(left - (1 - frac) * angle) <= 1e-15 + 1e-13 * angle);
        store_remove(&f->s, o);
    }
}

static void follow_is_frame_rate_independent(void **state)
{
    struct fixture *f = *state;
    struct store_object *a = object(f, "a"), *b = object(f, "b");
    set(f, a, quat_identity(), 0, 1);
    set(f, b, quat_identity(), 0, 1);
    set(f, a, quat_from_axis_angle((vec3){1, 2, 3}, 2.5), 0, 2);
    set(f, b, quat_from_axis_angle((vec3){1, 2, 3}, 2.5), 0, 2);
    for (int i = 0; i < 60; i++) /* 60 Hz for one second */
        smooth_step(&f->c, &f->s, a, (i + 1) / 60.0, 1 / 60.0, 3);
    for (int i = 0; i < 1000; i++) /* 1000 Hz for one second */
        smooth_step(&f->c, &f->s, b, (i + 1) / 1000.0, 1 / 1000.0, 3);
    assert_rot_near(a->shown, b->shown, 1e-9);
}

static void follow_never_overshoots_and_stays_on_the_shorter_arc(void **state)
{
    struct fixture *f = *state;
    struct rng g = {0xf011};
    for (int k = 0; k < 200; k++) {
        struct store_object *o = object(f, "a");
        quat from = rng_quat(&g), to = rng_quat(&g);
        set(f, o, from, 0, 1);
        set(f, o, to, 0, 1);
        double total = quat_angle(from, to), prev = total;
        for (int i = 0; i < 100 && store_is_moving(o); i++) {
            double dt = 0.001 + 0.05 * rng_unit(&g);
            smooth_step(&f->c, &f->s, o, 0, dt, 2);
            double left = quat_angle(o->shown, to), done = quat_angle(from, o->shown);
            assert_true(left <= prev);
            assert_true(fabs(done + left - total) < 1e-9); /* on the geodesic from -> to */
            prev = left;
        }
        store_remove(&f->s, o);
    }
}

static void follow_settles_on_the_target_within_settle_rad(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    set(f, o, quat_identity(), 0, 1);
    set(f, o, quat_z(3.0), 0, 1);
    const double dt = 1.0 / 60;
    int steps = 0;
    uint64_t tick = 1;
    while (smooth_step(&f->c, &f->s, o, 0, dt, ++tick))
        steps++;
    /* The step that settles is the first that would leave at most settle_rad. */
    int want = (int)ceil(log(3.0 / f->c.settle_rad) * f->c.tau_s / dt) - 1;
    assert_true(abs(steps - want) <= 1);
    assert_true(same_components(o->shown, o->target));
    assert_false(store_is_moving(o));
    assert_int_equal(store_moving_count(&f->s), 0);
    assert_int_equal(o->shown_tick, tick); /* the settling snap is a change */
    /* Another step does nothing and records nothing. */
    assert_false(smooth_step(&f->c, &f->s, o, 0, dt, tick + 1));
    assert_int_equal(o->shown_tick, tick);
}

static void a_target_within_settle_rad_snaps_on_the_next_step(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    set(f, o, quat_identity(), 0, 1);
    set(f, o, quat_z(0.5e-6), 0, 1);
    assert_true(store_is_moving(o));
    assert_false(smooth_step(&f->c, &f->s, o, 0, 1e-3, 2));
    assert_true(same_components(o->shown, quat_z(0.5e-6)));
}

static void the_same_target_again_does_not_move_the_object(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    set(f, o, quat_z(1), 0, 1);
    set(f, o, quat_z(1), 0, 2);
    assert_false(store_is_moving(o));
    assert_int_equal(o->shown_tick, 1);
    assert_int_equal(o->updates, 2);
}

static void the_same_rotation_in_the_other_hemisphere_settles_at_once(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    set(f, o, quat_z(1), 0, 1);
    set(f, o, quat_neg(quat_z(1)), 0, 2); /* -q: no 360-degree swing */
    assert_false(smooth_step(&f->c, &f->s, o, 0, 1 / 60.0, 2));
    assert_rot_near(o->shown, quat_z(1), 1e-15);
}

static void the_speed_cap_limits_each_step_to_max_rad_per_s_times_dt(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    f->c.max_rad_per_s = 1.0;
    set(f, o, quat_identity(), 0, 1);
    set(f, o, quat_z(2.0), 0, 1);
    assert_true(smooth_step(&f->c, &f->s, o, 0, 0.1, 2)); /* exp would move 1.26 rad */
    assert_true(fabs(quat_angle(quat_identity(), o->shown) - 0.1) < 1e-12);
    /* Close to the target the exponential is slower than the cap and takes over again. */
    set(f, o, quat_z(0.1 + 0.01), 0, 3);
    double before = quat_angle(o->shown, o->target);
    smooth_step(&f->c, &f->s, o, 0, 0.01, 4);
    assert_true(fabs(quat_angle(o->shown, o->target) / before - exp(-0.01 / 0.1)) < 1e-9);
}

static void a_zero_tau_follows_like_snap(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    f->c.tau_s = 0;
    set(f, o, quat_identity(), 0, 1);
    set(f, o, quat_z(1), 0, 1);
    assert_false(smooth_step(&f->c, &f->s, o, 0, 1 / 60.0, 2));
    assert_true(same_components(o->shown, quat_z(1)));
}

static void a_zero_negative_or_non_finite_dt_changes_nothing(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    set(f, o, quat_identity(), 0, 1);
    set(f, o, quat_z(1), 0, 1);
    const double bad[] = {0, -0.5, NAN, INFINITY};
    for (size_t i = 0; i < 4; i++) {
        assert_true(smooth_step(&f->c, &f->s, o, 0, bad[i], 2));
        assert_true(same_components(o->shown, quat_identity()));
    }
    assert_int_equal(o->shown_tick, 1);
}

static void snap_shows_the_target_at_once(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    apply(f, o, SMOOTH_SET, quat_identity(), MSG_MODE_SNAP, false, 0, 1);
    apply(f, o, SMOOTH_SET, quat_z(2), MSG_MODE_DEFAULT, false, 0.5, 2);
    assert_int_equal(o->mode, MSG_MODE_SNAP); /* DEFAULT keeps the object's mode */
    assert_true(same_components(o->shown, quat_z(2)));
    assert_false(store_is_moving(o));
    assert_int_equal(o->shown_tick, 2);
}

static void teleport_jumps_in_follow_mode(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    set(f, o, quat_identity(), 0, 1);
    set(f, o, quat_z(1), 0, 1);
    smooth_step(&f->c, &f->s, o, 0, 0.01, 2);
    assert_true(store_is_moving(o));
    apply(f, o, SMOOTH_SET, quat_z(-2), MSG_MODE_DEFAULT, true, 0.02, 3);
    assert_true(same_components(o->shown, quat_z(-2)));
    assert_false(store_is_moving(o));
    assert_int_equal(o->shown_tick, 3);
    assert_int_equal(o->mode, MSG_MODE_FOLLOW);
}

static void rotate_composes_in_the_world_and_the_local_frame_as_quat_mul(void **state)
{
    struct fixture *f = *state;
    struct rng g = {0x707};
    struct store_object *w = object(f, "w"), *l = object(f, "l");
    quat start = rng_quat(&g), d1 = rng_quat(&g), d2 = rng_quat(&g);
    set(f, w, start, 0, 1);
    set(f, l, start, 0, 1);
    apply(f, w, SMOOTH_ROTATE_WORLD, d1, MSG_MODE_DEFAULT, false, 0, 2);
    apply(f, w, SMOOTH_ROTATE_WORLD, d2, MSG_MODE_DEFAULT, false, 0, 2);
    apply(f, l, SMOOTH_ROTATE_LOCAL, d1, MSG_MODE_DEFAULT, false, 0, 2);
    apply(f, l, SMOOTH_ROTATE_LOCAL, d2, MSG_MODE_DEFAULT, false, 0, 2);
    assert_rot_near(w->target, quat_mul(d2, quat_mul(d1, start)), 1e-12);
    assert_rot_near(l->target, quat_mul(quat_mul(start, d1), d2), 1e-12);
    assert_true(fabs(quat_norm(w->target) - 1) < 1e-15);
}

static void a_rotate_of_a_new_object_starts_from_identity(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    apply(f, o, SMOOTH_ROTATE_LOCAL, quat_z(0.7), MSG_MODE_DEFAULT, false, 0, 1);
    assert_rot_near(o->target, quat_z(0.7), 1e-15);
    assert_rot_near(o->shown, quat_z(0.7), 1e-15);
    assert_false(store_is_moving(o));
}

static void a_new_object_takes_the_configured_default_mode(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    f->c.default_mode = MSG_MODE_SNAP;
    set(f, o, quat_identity(), 0, 1);
    assert_int_equal(o->mode, MSG_MODE_SNAP);
    apply(f, o, SMOOTH_SET, quat_z(1), MSG_MODE_FOLLOW, false, 0, 2);
    assert_int_equal(o->mode, MSG_MODE_FOLLOW); /* a mode in the request sticks */
    assert_true(store_is_moving(o));
    set(f, o, quat_z(2), 0, 2);
    assert_int_equal(o->mode, MSG_MODE_FOLLOW);
}

static void a_step_in_snap_mode_settles_a_moving_object(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    set(f, o, quat_identity(), 0, 1);
    set(f, o, quat_z(1), 0, 1);
    smooth_step(&f->c, &f->s, o, 0, 0.01, 2);
    apply(f, o, SMOOTH_SET, quat_z(1), MSG_MODE_SNAP, false, 0.01, 3);
    assert_true(same_components(o->shown, quat_z(1)));
    assert_false(store_is_moving(o));
}

static void interp_shows_the_slerp_at_now_minus_the_delay(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    apply(f, o, SMOOTH_SET, quat_z(0), MSG_MODE_INTERP, false, 1.0, 1);
    apply(f, o, SMOOTH_SET, quat_z(1), MSG_MODE_DEFAULT, false, 1.5, 2);
    assert_int_equal(o->mode, MSG_MODE_INTERP);
    assert_true(store_is_moving(o));
    assert_rot_near(o->target, quat_z(1), 1e-15); /* target: the newest sample */
    /* At now = 1.3 the render time is 1.2: 40 % of the way from 1.0 to 1.5. */
    assert_true(smooth_step(&f->c, &f->s, o, 1.3, 1 / 60.0, 3));
    assert_rot_near(o->shown, quat_z(0.4), 1e-12);
    assert_int_equal(o->shown_tick, 3);
    /* Once the render time reaches the newest sample it holds there and settles. */
    assert_false(smooth_step(&f->c, &f->s, o, 1.6, 1 / 60.0, 4));
    assert_rot_near(o->shown, quat_z(1), 1e-15);
    assert_false(store_is_moving(o));
}

static void interp_renders_a_fast_sender_at_the_configured_delay(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    struct smooth_update u = {.op = SMOOTH_SET, .has_q = true, .mode = MSG_MODE_INTERP};
    uint64_t tick = 1;
    double next_tick = 1.0 / 60;
    for (int i = 0; i < 2000; i++) { /* 1 kHz, 1 rad/s about z, ticks at 60 Hz */
        double now = i * 0.001;
        u.q = quat_z(now);
        u.sample_t = now;
        assert_int_equal(smooth_apply(&f->c, &f->s, o, &u, now, tick + 1), 0);
        if (now >= next_tick) {
            smooth_step(&f->c, &f->s, o, now, 1.0 / 60, ++tick);
            next_tick += 1.0 / 60;
            if (now > 0.2)
                assert_rot_near(o->shown, quat_z(now - f->c.interp_delay_s), 1e-9);
        }
    }
}

static void interp_uses_the_samples_time_not_the_arrival_order(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    struct smooth_update u = {.op = SMOOTH_SET, .has_q = true, .mode = MSG_MODE_INTERP};
    const double t[] = {1.0, 3.0, 2.0}; /* the third arrives late */
    for (int i = 0; i < 3; i++) {
        u.q = quat_z(t[i]);
        u.sample_t = t[i];
        assert_int_equal(smooth_apply(&f->c, &f->s, o, &u, 3.0, 1), 0);
    }
    assert_int_equal(interp_count(o->history), 3);
    assert_rot_near(o->target, quat_z(3.0), 1e-15);
    smooth_step(&f->c, &f->s, o, 2.6, 0.01, 2); /* render time 2.5 */
    assert_rot_near(o->shown, quat_z(2.5), 1e-12);
}

static void interp_extrapolates_up_to_its_cap_then_settles(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    f->c.max_extrapolate_s = 0.05;
    apply(f, o, SMOOTH_SET, quat_z(0), MSG_MODE_INTERP, false, 1.0, 1);
    apply(f, o, SMOOTH_SET, quat_z(1), MSG_MODE_DEFAULT, false, 2.0, 1);
    assert_true(smooth_step(&f->c, &f->s, o, 2.13, 0.01, 2)); /* render 2.03 */
    assert_rot_near(o->shown, quat_z(1.03), 1e-12);
    assert_false(smooth_step(&f->c, &f->s, o, 2.5, 0.01, 3));
    assert_rot_near(o->shown, quat_z(1.05), 1e-12);
}

static void switching_to_interp_blends_from_the_shown_orientation(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    set(f, o, quat_z(0.5), 0, 1);
    apply(f, o, SMOOTH_SET, quat_z(1.5), MSG_MODE_INTERP, false, 10.0, 2);
    /* The history was seeded with shown at render time 9.9, the new sample sits at 10. */
    assert_int_equal(interp_count(o->history), 2);
    smooth_step(&f->c, &f->s, o, 10.0, 0.01, 3);
    assert_rot_near(o->shown, quat_z(0.5), 1e-12);
    smooth_step(&f->c, &f->s, o, 10.05, 0.01, 4);
    assert_rot_near(o->shown, quat_z(1.0), 1e-12);
}

static void teleport_in_interp_restarts_the_ring(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    apply(f, o, SMOOTH_SET, quat_z(0), MSG_MODE_INTERP, false, 1.0, 1);
    apply(f, o, SMOOTH_SET, quat_z(1), MSG_MODE_DEFAULT, false, 1.1, 1);
    apply(f, o, SMOOTH_SET, quat_z(-2), MSG_MODE_DEFAULT, true, 1.2, 2);
    assert_int_equal(interp_count(o->history), 1);
    assert_true(same_components(o->shown, quat_z(-2)));
    assert_false(store_is_moving(o));
}

static void a_teleport_in_interp_is_not_undone_by_a_reordered_older_sample(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    apply(f, o, SMOOTH_SET, quat_z(0), MSG_MODE_INTERP, false, 1.0, 1);
    apply(f, o, SMOOTH_SET, quat_z(3), MSG_MODE_DEFAULT, true, 2.0, 2); /* respawn at t = 2 */
    struct smooth_update late = {
        .op = SMOOTH_SET, .has_q = true, .q = quat_z(0.5), .sample_t = 1.9};
    assert_int_equal(smooth_apply(&f->c, &f->s, o, &late, 2.01, 2), UV_EALREADY);
    assert_int_equal(interp_count(o->history), 1);
    smooth_step(&f->c, &f->s, o, 2.02, 0.01, 3); /* render time 1.92: before the teleport */
    assert_rot_near(o->shown, quat_z(3), 1e-15);
    assert_rot_near(o->target, quat_z(3), 1e-15);
}

/* What a dropped sample must leave alone: everything an update would touch. */
struct snapshot {
    quat target, shown;
    double updated;
    uint64_t updates;
    uint32_t samples;
    enum msg_mode mode;
    bool moving;
    uint64_t shown_tick;
};

static struct snapshot snapshot_of(const struct store_object *o)
{
    struct snapshot n = {.target = o->target,
                         .shown = o->shown,
                         .updated = o->updated,
                         .updates = o->updates,
                         .samples = o->history ? interp_count(o->history) : 0,
                         .mode = o->mode,
                         .moving = store_is_moving(o),
                         .shown_tick = o->shown_tick};
    return n;
}

static void assert_same_snapshot(struct snapshot a, struct snapshot b)
{
    assert_true(same_components(a.target, b.target));
    assert_true(same_components(a.shown, b.shown));
    assert_true(a.updated == b.updated);
    assert_int_equal(a.updates, b.updates);
    assert_int_equal(a.samples, b.samples);
    assert_int_equal(a.mode, b.mode);
    assert_int_equal(a.moving, b.moving);
    assert_int_equal(a.shown_tick, b.shown_tick);
}

static void a_duplicate_time_interp_sample_is_stale_and_does_not_touch_the_object(void **state)
{
    struct fixture *f = *state;
    struct store_object *a = object(f, "a"), *b = object(f, "b");
    apply(f, a, SMOOTH_SET, quat_z(0), MSG_MODE_INTERP, false, 1.0, 1);
    apply(f, a, SMOOTH_SET, quat_z(1), MSG_MODE_DEFAULT, false, 1.5, 2);
    set(f, b, quat_z(2), 2.0, 3);
    assert_ptr_equal(store_oldest(&f->s), a);
    struct snapshot before = snapshot_of(a);
    struct smooth_update dup = {.op = SMOOTH_SET, .has_q = true, .q = quat_z(-1), .sample_t = 1.5};
    assert_int_equal(smooth_apply(&f->c, &f->s, a, &dup, 3.0, 4), UV_EALREADY);
    assert_same_snapshot(snapshot_of(a), before);
    assert_ptr_equal(store_oldest(&f->s), a); /* not moved to the LRU's newest end: no TTL reset */
    /* a rotate at a held time composes nothing either */
    struct smooth_update rot = {
        .op = SMOOTH_ROTATE_WORLD, .has_q = true, .q = quat_z(0.5), .sample_t = 1.0};
    assert_int_equal(smooth_apply(&f->c, &f->s, a, &rot, 3.0, 4), UV_EALREADY);
    assert_same_snapshot(snapshot_of(a), before);
}

static void
a_sample_older_than_a_full_interp_history_is_stale_and_does_not_touch_the_object(void **state)
{
    struct fixture *f = *state;
    struct store_object *o = object(f, "a");
    struct smooth_update u = {.op = SMOOTH_SET, .has_q = true, .mode = MSG_MODE_INTERP};
    for (int i = 0; i < INTERP_CAP; i++) { /* render time 0.9: every sample is still needed */
        u.q = quat_z(i);
        u.sample_t = 1.0 + 0.01 * i;
        assert_int_equal(smooth_apply(&f->c, &f->s, o, &u, 1.0, 1), 0);
    }
    assert_int_equal(interp_count(o->history), INTERP_CAP);
    struct snapshot before = snapshot_of(o);
    u.q = quat_z(9);
    u.sample_t = 0.95;
    assert_int_equal(smooth_apply(&f->c, &f->s, o, &u, 1.05, 2), UV_EALREADY);
    assert_same_snapshot(snapshot_of(o), before);
}

static void a_tick_steps_only_the_moving_objects(void **state)
{
    struct fixture *f = *state;
    char name[16];
    for (int i = 0; i < 100; i++) {
        snprintf(name, sizeof name, "o%d", i);
        struct store_object *o = object(f, name);
        set(f, o, quat_identity(), 0, 1);
        if (i % 10 == 0)
            set(f, o, quat_z(1), 0, 1); /* 10 of them move */
    }
    assert_int_equal(store_moving_count(&f->s), 10);
    assert_int_equal(smooth_tick(&f->c, &f->s, 1 / 60.0, 1 / 60.0, 2, NULL), 10);
    for (uint32_t i = 0; i < store_count(&f->s); i++) {
        struct store_object *o = store_at(&f->s, i);
        assert_int_equal(o->shown_tick, store_is_moving(o) ? 2 : 1); /* settled ones untouched */
    }
    /* Run until all settle: each leaves the list, none is stepped again. */
    uint64_t tick = 2;
    while (store_moving_count(&f->s) > 0)
        smooth_tick(&f->c, &f->s, 0, 1 / 60.0, ++tick, NULL);
    assert_int_equal(smooth_tick(&f->c, &f->s, 0, 1 / 60.0, ++tick, NULL), 0);
    int newest = 0;
    for (struct store_object *o = store_changed_newest(&f->s); o && o->shown_tick >= tick - 1;
         o = store_changed_older(&f->s, o))
        newest++;
    assert_int_equal(newest, 10); /* the settling snaps were the last changes */
}

/* A seeded random mix of sets, rotates, mode switches, teleports and ticks over a few objects.
 * After every tick: an object off the MOVING list shows exactly its target (no extrapolation
 * configured), every orientation is unit, and the CHANGED list is ordered by tick. */
static void random_updates_and_ticks_keep_every_invariant(void **state)
{
    struct fixture *f = *state;
    struct rng g = {0xd1ce};
    const enum msg_mode modes[] = {MSG_MODE_DEFAULT, MSG_MODE_SNAP, MSG_MODE_FOLLOW,
                                   MSG_MODE_INTERP};
    char name[8];
    double now = 0;
    uint64_t tick = 1;
    for (int step = 0; step < 20000; step++) {
        if (step % 2000 == 1999) { /* a quiet spell: everything settles on its target */
            for (int i = 0; i < 300; i++)
                smooth_tick(&f->c, &f->s, now += 0.02, 0.02, ++tick, NULL);
            assert_int_equal(store_moving_count(&f->s), 0);
        }
        if (rng_below(&g, 4) == 0) {
            double dt = 0.001 + 0.03 * rng_unit(&g);
            now += dt;
            smooth_tick(&f->c, &f->s, now, dt, ++tick, NULL);
            uint32_t moving = 0;
            for (uint32_t i = 0; i < store_count(&f->s); i++) {
                const struct store_object *o = store_at(&f->s, i);
                moving += store_is_moving(o);
                if (!store_is_moving(o))
                    assert_true(same_components(o->shown, o->target));
                assert_true(fabs(quat_norm(o->shown) - 1) < 1e-12);
                assert_true(fabs(quat_norm(o->target) - 1) < 1e-12);
                assert_true(o->shown_tick <= tick + 1);
            }
            assert_int_equal(moving, store_moving_count(&f->s));
            uint64_t last = UINT64_MAX;
            for (const struct store_object *o = store_changed_newest(&f->s); o;
                 o = store_changed_older(&f->s, o)) {
                assert_true(o->shown_tick <= last);
                last = o->shown_tick;
            }
            continue;
        }
        snprintf(name, sizeof name, "o%u", rng_below(&g, 8));
        struct store_object *o = object(f, name);
        if (rng_below(&g, 50) == 0) {
            store_remove(&f->s, o);
            continue;
        }
        struct smooth_update u = {
            .op = (enum smooth_op)rng_below(&g, 3),
            .has_q = true,
            .q = rng_quat(&g),
            .mode = modes[rng_below(&g, 4)],
            .teleport = rng_below(&g, 10) == 0,
            .sample_t = now - 0.2 * rng_unit(&g), /* late and reordered samples too */
        };
        struct snapshot before = snapshot_of(o);
        int e = smooth_apply(&f->c, &f->s, o, &u, now, tick + 1);
        if (e == UV_EALREADY) { /* a reordered interp sample the history dropped */
            assert_int_equal(o->mode, MSG_MODE_INTERP);
            assert_same_snapshot(snapshot_of(o), before);
        } else {
            assert_int_equal(e, 0);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_defaults_are_the_daemons_flags),
        cmocka_unit_test(a_request_becomes_an_update),
#define T(name) cmocka_unit_test_setup_teardown(name, setup, teardown)
        T(a_new_object_starts_at_its_first_target),
        T(a_new_object_at_identity_is_still_announced),
        T(follow_shrinks_the_angle_by_exp_of_minus_dt_over_tau_each_step),
        T(a_follow_step_is_the_slerp_of_the_decay_fraction),
        T(follow_steps_are_exact_at_every_angle_size),
        T(follow_is_frame_rate_independent),
        T(follow_never_overshoots_and_stays_on_the_shorter_arc),
        T(follow_settles_on_the_target_within_settle_rad),
        T(a_target_within_settle_rad_snaps_on_the_next_step),
        T(the_same_target_again_does_not_move_the_object),
        T(the_same_rotation_in_the_other_hemisphere_settles_at_once),
        T(the_speed_cap_limits_each_step_to_max_rad_per_s_times_dt),
        T(a_zero_tau_follows_like_snap),
        T(a_zero_negative_or_non_finite_dt_changes_nothing),
        T(snap_shows_the_target_at_once),
        T(teleport_jumps_in_follow_mode),
        T(rotate_composes_in_the_world_and_the_local_frame_as_quat_mul),
        T(a_rotate_of_a_new_object_starts_from_identity),
        T(a_new_object_takes_the_configured_default_mode),
        T(a_step_in_snap_mode_settles_a_moving_object),
        T(interp_shows_the_slerp_at_now_minus_the_delay),
        T(interp_renders_a_fast_sender_at_the_configured_delay),
        T(interp_uses_the_samples_time_not_the_arrival_order),
        T(interp_extrapolates_up_to_its_cap_then_settles),
        T(switching_to_interp_blends_from_the_shown_orientation),
        T(teleport_in_interp_restarts_the_ring),
        T(a_teleport_in_interp_is_not_undone_by_a_reordered_older_sample),
        T(a_duplicate_time_interp_sample_is_stale_and_does_not_touch_the_object),
        T(a_sample_older_than_a_full_interp_history_is_stale_and_does_not_touch_the_object),
        T(a_tick_steps_only_the_moving_objects),
        T(random_updates_and_ticks_keep_every_invariant),
#undef T
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
