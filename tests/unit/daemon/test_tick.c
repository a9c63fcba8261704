/* tests/unit/daemon/test_tick.c: the tick (daemon/tick.h) through its frame interface, with time
 * passed in: full first frames, deltas that carry only changes and removals, a joining member's
 * own full frame, keyframes, per-group rates, frames split into parts, TTL and subscription
 * expiry, and the full frame that replaces a removal the log could not record. */
#include "daemontest.h"

#include <uv.h>

/* What one frame carried to one subscriber: its parts put together. */
struct frame {
    int parts;
    bool full;
    uint64_t tick;
    size_t n_objects, n_removed;
    char objects[256][MSG_NAME_MAX + 1];
    char removed[64][MSG_NAME_MAX + 1];
};

static void on_object(void *ctx, const struct msg_frame_entry *fe)
{
    const char *name = fe->name;
    size_t len = fe->name_len;
    struct frame *f = ctx;
    assert_true(f->n_objects < 256);
    memcpy(f->objects[f->n_objects], name, len);
    f->objects[f->n_objects++][len] = '\0';
}

static void on_removed(void *ctx, const char *name, size_t len)
{
    struct frame *f = ctx;
    assert_true(f->n_removed < 64);
    memcpy(f->removed[f->n_removed], name, len);
    f->removed[f->n_removed++][len] = '\0';
}

/* The frame sent to `to` among the datagrams from index `from` on; parts must agree. */
static struct frame frame_to(const struct dt *t, size_t from, const struct netaddr *to)
{
    struct frame f;
    memset(&f, 0, sizeof f);
    struct msg_reply_handlers h = {.ctx = &f, .object = on_object, .removed = on_removed};
    uint32_t parts = 0;
    for (size_t i = from; i < t->sent.n; i++) {
        const struct dt_datagram *d = &t->sent.d[i];
        if (!netaddr_equal(&d->to, to))
            continue;
        assert_true(d->len <= t->st.cfg.payload_size);
        struct msg_reply r;
        assert_int_equal(msg_parse_reply(d->data, d->len, &r, &h, NULL), MSG_OK);
        assert_int_equal(r.op, MSG_REPLY_STATE);
        assert_int_equal(r.part, (uint32_t)f.parts);
        if (f.parts == 0) {
            f.full = r.full;
            f.tick = r.tick;
            parts = r.parts;
        }
        assert_int_equal(r.parts, parts);
        assert_true(r.full == f.full && r.tick == f.tick);
        f.parts++;
    }
    assert_int_equal((uint32_t)f.parts, parts);
    return f;
}

static bool has(char (*names)[MSG_NAME_MAX + 1], size_t n, const char *name)
{
    for (size_t i = 0; i < n; i++) {
        if (strcmp(names[i], name) == 0)
            return true;
    }
    return false;
}

static void set(struct dt *t, const char *name, double angle, double now)
{
    struct netaddr a = dt_addr(1);
    char req[160];
    snprintf(req, sizeof req,
             "{\"op\":\"set\",\"name\":\"%s\",\"rotvec\":[0,0,%.17g],\"mode\":\"snap\"}", name,
             angle);
    assert_int_equal(dt_send(t, &a, req, now), 0);
}

static void del(struct dt *t, const char *name, double now)
{
    struct netaddr a = dt_addr(1);
    char req[160];
    snprintf(req, sizeof req, "{\"op\":\"delete\",\"name\":\"%s\"}", name);
    assert_int_equal(dt_send(t, &a, req, now), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_ACK);
}

/* Subscribes `port` through a transport that proves addresses (no handshake needed here). */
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

static void a_first_frame_is_full_then_deltas_carry_only_changes(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    set(t, "a", 0.1, 0);
    set(t, "b", 0.2, 0);
    set(t, "c", 0.3, 0);
    struct netaddr s = subscribe(t, 100, "", 0);
    size_t from = t->sent.n;
    assert_int_equal(dt_tick(t, 0.01, 0.01), 1);
    struct frame f = frame_to(t, from, &s);
    assert_true(f.full);
    assert_int_equal(f.n_objects, 3);
    assert_int_equal(f.tick, 1);
    set(t, "b", 0.5, 0.015);
    from = t->sent.n;
    dt_tick(t, 0.02, 0.01);
    f = frame_to(t, from, &s);
    assert_false(f.full);
    assert_int_equal(f.n_objects, 1);
    assert_string_equal(f.objects[0], "b");
    from = t->sent.n;
    dt_tick(t, 0.03, 0.01); /* nothing changed: an empty delta still marks the tick */
    f = frame_to(t, from, &s);
    assert_false(f.full);
    assert_int_equal(f.n_objects + f.n_removed, 0);
    assert_int_equal(f.tick, 3);
    assert_int_equal(t->st.stats.frames, 3);
    assert_int_equal(t->st.stats.frame_datagrams, 3);
    assert_true(t->flushes >= 3); /* flushed before the arena was reused */
    dt_free(t);
}

static void a_removal_is_announced_once_and_a_recreated_name_is_not_removed(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    set(t, "a", 0.1, 0);
    set(t, "b", 0.2, 0);
    struct netaddr s = subscribe(t, 100, "", 0);
    dt_tick(t, 0.01, 0.01);
    del(t, "a", 0.012);
    del(t, "b", 0.013);
    set(t, "b", 0.4, 0.014); /* back before the next frame: alive, so not removed */
    size_t from = t->sent.n;
    dt_tick(t, 0.02, 0.01);
    struct frame f = frame_to(t, from, &s);
    assert_int_equal(f.n_removed, 1);
    assert_string_equal(f.removed[0], "a");
    assert_true(has(f.objects, f.n_objects, "b"));
    from = t->sent.n;
    dt_tick(t, 0.03, 0.01);
    f = frame_to(t, from, &s);
    assert_int_equal(f.n_removed, 0);
    assert_int_equal(removed_count(&t->st.removed), 0); /* every group announced it: trimmed */
    dt_free(t);
}

static void a_joining_member_gets_its_own_full_frame_and_the_others_the_delta(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    set(t, "a", 0.1, 0);
    set(t, "b", 0.2, 0);
    struct netaddr old = subscribe(t, 100, "", 0);
    dt_tick(t, 0.01, 0.01);
    set(t, "a", 0.3, 0.012);
    struct netaddr joined = subscribe(t, 101, "", 0.013); /* same group: same filter, rate */
    assert_int_equal(sub_group_count(&t->st.subs), 1);
    size_t from = t->sent.n;
    dt_tick(t, 0.02, 0.01);
    struct frame fo = frame_to(t, from, &old), fj = frame_to(t, from, &joined);
    assert_false(fo.full);
    assert_int_equal(fo.n_objects, 1);
    assert_true(fj.full);
    assert_int_equal(fj.n_objects, 2);
    assert_int_equal(fo.tick, fj.tick);
    from = t->sent.n;
    dt_tick(t, 0.03, 0.01); /* from now on both get the same deltas */
    assert_false(frame_to(t, from, &joined).full);
    dt_free(t);
}

static void keyframes_come_every_keyframe_interval(void **state)
{
    (void)state;
    struct config cfg;
    config_defaults(&cfg);
    cfg.rate_limit = 0;
    cfg.keyframe_ms = 100;
    struct dt *t = dt_new(&cfg);
    set(t, "a", 0.1, 0);
    struct netaddr s = subscribe(t, 100, "", 0);
    int full = 0;
    for (int i = 1; i <= 100; i++) { /* one second at 100 Hz */
        size_t from = t->sent.n;
        dt_tick(t, i * 0.01, 0.01);
        struct frame f = frame_to(t, from, &s);
        full += f.full;
        if (f.full)
            assert_int_equal(f.n_objects, 1); /* a settled object is in every keyframe */
        else
            assert_int_equal(f.n_objects, 0); /* ...and in no delta */
    }
    assert_true(full >= 10 && full <= 11);
    dt_free(t);
}

static void each_group_frames_at_its_own_rate(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL); /* 60 Hz ticks */
    set(t, "a", 0.1, 0);
    struct netaddr fast = subscribe(t, 100, "", 0);
    struct netaddr slow = subscribe(t, 101, "\"hz\":20", 0); /* every 3 ticks */
    assert_int_equal(sub_group_count(&t->st.subs), 2);
    int nfast = 0, nslow = 0;
    uint64_t last_slow = 0;
    for (int i = 1; i <= 30; i++) {
        size_t from = t->sent.n;
        dt_tick(t, i / 60.0, 1 / 60.0);
        nfast += frame_to(t, from, &fast).parts > 0;
        struct frame fs = frame_to(t, from, &slow);
        if (fs.parts > 0) {
            if (last_slow != 0)
                assert_int_equal(fs.tick - last_slow, 3);
            last_slow = fs.tick;
            nslow++;
        }
    }
    assert_int_equal(nfast, 30);
    assert_int_equal(nslow, 10);
    dt_free(t);
}

static void a_removal_the_log_could_not_record_makes_the_next_frame_full(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    set(t, "a", 0.1, 0);
    struct netaddr s = subscribe(t, 100, "", 0);
    dt_tick(t, 0.01, 0.01);
    dt_tick(t, 0.02, 0.01);
    /* What running out of memory in removed_add leaves behind (a length the log refuses fails
     * the same way). */
    assert_false(removed_add(&t->st.removed, t->st.tick + 1, "x", 0));
    size_t from = t->sent.n;
    dt_tick(t, 0.03, 0.01);
    assert_true(frame_to(t, from, &s).full);
    from = t->sent.n;
    dt_tick(t, 0.04, 0.01);
    assert_false(frame_to(t, from, &s).full); /* once */
    dt_free(t);
}

static void a_frame_bigger_than_a_payload_is_split_into_parts_that_each_fit(void **state)
{
    (void)state;
    struct config cfg;
    config_defaults(&cfg);
    cfg.rate_limit = 0;
    cfg.payload_size = MSG_PAYLOAD_MIN;
    struct dt *t = dt_new(&cfg);
    for (int i = 0; i < 200; i++) {
        char name[64];
        snprintf(name, sizeof name, "obj/%03d-with-a-name-long-enough-to-fill-parts", i);
        set(t, name, 0.001 * i, 0);
    }
    struct netaddr s = subscribe(t, 100, "", 0);
    size_t from = t->sent.n;
    dt_tick(t, 0.01, 0.01);
    struct frame f = frame_to(t, from, &s);          /* every part within the payload, numbered */
    assert_true(f.parts > TICK_ARENA_PARTS_INITIAL); /* the arena grew */
    assert_int_equal(f.n_objects, 200);
    dt_free(t);
}

static void objects_idle_past_the_ttl_are_removed_and_announced(void **state)
{
    (void)state;
    struct config cfg;
    config_defaults(&cfg);
    cfg.rate_limit = 0;
    cfg.object_ttl_s = 1.0;
    struct dt *t = dt_new(&cfg);
    set(t, "old", 0.1, 0);
    set(t, "new", 0.1, 0.9);
    struct netaddr s = subscribe(t, 100, "", 0);
    dt_tick(t, 0.95, 0.01);
    size_t from = t->sent.n;
    dt_tick(t, 1.05, 0.1);
    struct frame f = frame_to(t, from, &s);
    assert_int_equal(f.n_removed, 1);
    assert_string_equal(f.removed[0], "old");
    assert_int_equal(store_count(&t->st.store), 1);
    assert_int_equal(t->st.stats.expired, 1);
    dt_free(t);
}

static void an_expired_subscription_gets_no_more_frames(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    struct netaddr s = subscribe(t, 100, "", 0);
    size_t from = t->sent.n;
    dt_tick(t, 1.0, 0.01);
    assert_true(frame_to(t, from, &s).parts > 0);
    from = t->sent.n;
    dt_tick(t, t->st.cfg.sub_timeout_s + 0.001, 0.01);
    assert_int_equal(t->sent.n, from);
    assert_int_equal(sub_count(&t->st.subs), 0);
    assert_int_equal(t->st.stats.sub_expired, 1);
    dt_free(t);
}

static void a_filter_selects_what_its_group_receives(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    set(t, "arm/wrist", 0.1, 0);
    set(t, "leg/knee", 0.1, 0);
    struct netaddr arm = subscribe(t, 100, "\"filter\":\"arm/*\"", 0);
    size_t from = t->sent.n;
    dt_tick(t, 0.01, 0.01);
    struct frame f = frame_to(t, from, &arm);
    assert_int_equal(f.n_objects, 1);
    assert_string_equal(f.objects[0], "arm/wrist");
    set(t, "leg/knee", 0.2, 0.015);
    del(t, "leg/knee", 0.016);
    from = t->sent.n;
    dt_tick(t, 0.02, 0.01);
    f = frame_to(t, from, &arm);
    assert_int_equal(f.n_objects + f.n_removed, 0); /* neither the change nor the removal */
    dt_free(t);
}

/* A filtered group with fewer objects than move each tick frames its deltas from its own
 * membership bits instead of the CHANGED list: the same entries, and nothing of the crowd. */
static void a_small_group_among_many_moving_gets_only_its_changes(void **state)
{
    (void)state;
    struct config c;
    config_defaults(&c);
    c.rate_limit = 0;
    c.smoothing_ms = 3600e3; /* the crowd follows its targets for an hour: it keeps moving */
    struct dt *t = dt_new(&c);
    struct netaddr a = dt_addr(1);
    char req[160];
    for (int round = 0; round < 2; round++) {
        for (int i = 0; i < 200; i++) {
            snprintf(req, sizeof req,
                     "{\"op\":\"set\",\"name\":\"crowd/%03d\",\"rotvec\":[0,0,%d]}", i, round + 1);
            dt_send(t, &a, req, 0);
        }
    }
    set(t, "arm/a", 0.1, 0);
    set(t, "arm/b", 0.1, 0);
    set(t, "arm/c", 0.1, 0);
    struct netaddr arm = subscribe(t, 100, "\"filter\":\"arm/*\"", 0);
    dt_tick(t, 0.01, 0.01);
    assert_true(store_moving_count(&t->st.store) >= 200);
    set(t, "arm/b", 0.7, 0.015);
    size_t from = t->sent.n;
    dt_tick(t, 0.02, 0.01);
    struct frame f = frame_to(t, from, &arm);
    assert_false(f.full);
    assert_int_equal(f.n_objects, 1);
    assert_string_equal(f.objects[0], "arm/b");
    del(t, "arm/c", 0.025);
    from = t->sent.n;
    dt_tick(t, 0.03, 0.01);
    f = frame_to(t, from, &arm);
    assert_int_equal(f.n_objects, 0);
    assert_int_equal(f.n_removed, 1);
    assert_string_equal(f.removed[0], "arm/c");
    dt_free(t);
}

/* Sends text from port 1 and expects no reply. */
static void quiet(struct dt *t, const char *text, double now)
{
    struct netaddr a = dt_addr(1);
    if (dt_send(t, &a, text, now) != 0)
        fail_msg("%s: %s", text, dt_last_raw(t)->data);
}

/* World frames: world poses, p only for objects with a position or a parent, the parent in full
 * frames, and in deltas only when it changed ("parent":null once detached). */
static void world_frames_carry_world_poses_and_parents_when_needed(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    quiet(t, "{\"op\":\"set\",\"name\":\"plain\",\"q\":[1,0,0,0],\"mode\":\"snap\"}", 0);
    quiet(t,
          "{\"op\":\"set\",\"name\":\"base\",\"rotvec\":[0,0,1.5707963267948966],"
          "\"p\":[1,0,0],\"mode\":\"snap\"}",
          0);
    quiet(t,
          "{\"op\":\"set\",\"name\":\"arm\",\"p\":[2,0,0],\"parent\":\"base\",\"mode\":\"snap\"}",
          0);
    struct netaddr s = subscribe(t, 300, "", 0);
    size_t from = t->sent.n;
    dt_tick(t, 0.01, 0.01);
    struct dt_frame f;
    dt_frame_to(t, from, &s, &f);
    assert_true(f.full);
    const struct dt_entry *plain = dt_entry_of(&f, "plain"), *base = dt_entry_of(&f, "base"),
                          *arm = dt_entry_of(&f, "arm");
    assert_true(plain && base && arm);
    assert_false(plain->has_p);
    assert_int_equal(plain->parent, MSG_PARENT_KEEP);
    assert_true(base->has_p && base->parent == MSG_PARENT_KEEP);
    assert_true(arm->has_p && arm->parent == MSG_PARENT_NAME);
    assert_string_equal(arm->parent_name, "base");
    /* world: base at (1,0,0) turned 90 degrees about z, arm 2 along base's x: (1,2,0) */
    assert_true(fabs(arm->p.x - 1) < 1e-9 && fabs(arm->p.y - 2) < 1e-9 && fabs(arm->p.z) < 1e-9);
    assert_rot_near(arm->q, quat_z(QUAT_PI / 2), 1e-9);
    /* a delta after moving the base carries the arm (its world pose changed), without parent */
    quiet(t, "{\"op\":\"set\",\"name\":\"base\",\"p\":[0,0,5]}", 0.02);
    from = t->sent.n;
    dt_tick(t, 0.03, 0.02);
    dt_frame_to(t, from, &s, &f);
    assert_false(f.full);
    arm = dt_entry_of(&f, "arm");
    assert_non_null(arm);
    assert_int_equal(arm->parent, MSG_PARENT_KEEP);
    assert_true(fabs(arm->p.z - 5) < 1e-9);
    assert_null(dt_entry_of(&f, "plain"));
    /* detached: the next delta says so, and keeps the world pose */
    quiet(t, "{\"op\":\"set\",\"name\":\"arm\",\"parent\":null}", 0.04);
    from = t->sent.n;
    dt_tick(t, 0.05, 0.02);
    dt_frame_to(t, from, &s, &f);
    arm = dt_entry_of(&f, "arm");
    assert_non_null(arm);
    assert_int_equal(arm->parent, MSG_PARENT_NONE);
    assert_true(fabs(arm->p.x - 0) < 1e-9 && fabs(arm->p.y - 2) < 1e-9 &&
                fabs(arm->p.z - 5) < 1e-9);
    dt_free(t);
}

/* Local frames: local poses, and the parent of every object that has one, in deltas too. */
static void local_frames_carry_local_poses_and_every_parent(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    quiet(t, "{\"op\":\"set\",\"name\":\"base\",\"p\":[1,0,0],\"mode\":\"snap\"}", 0);
    quiet(t,
          "{\"op\":\"set\",\"name\":\"arm\",\"p\":[2,0,0],\"parent\":\"base\",\"mode\":\"snap\"}",
          0);
    struct netaddr s = subscribe(t, 301, "\"space\":\"local\"", 0);
    dt_tick(t, 0.01, 0.01);
    quiet(t, "{\"op\":\"set\",\"name\":\"arm\",\"p\":[3,0,0]}", 0.02);
    size_t from = t->sent.n;
    dt_tick(t, 0.03, 0.02);
    struct dt_frame f;
    dt_frame_to(t, from, &s, &f);
    assert_false(f.full);
    const struct dt_entry *arm = dt_entry_of(&f, "arm");
    assert_non_null(arm);
    assert_int_equal(arm->parent, MSG_PARENT_NAME);
    assert_string_equal(arm->parent_name, "base");
    assert_true(fabs(arm->p.x - 3) < 1e-9); /* local, not 4 */
    /* the parent moves: in local space its child, whose local pose is the same, is left out */
    quiet(t, "{\"op\":\"set\",\"name\":\"base\",\"p\":[7,0,0]}", 0.04);
    from = t->sent.n;
    dt_tick(t, 0.05, 0.02);
    dt_frame_to(t, from, &s, &f);
    assert_non_null(dt_entry_of(&f, "base"));
    assert_null(dt_entry_of(&f, "arm"));
    dt_free(t);
}

/* A lagging member (a WebSocket whose queue is filling) gets only its group's keyframes; once it
 * has caught up, a full frame of its own before any delta, while the others keep their deltas. */
static void a_lagging_subscriber_gets_keyframes_only_then_a_full_frame(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    set(t, "a", 0.1, 0);
    struct netaddr fast = subscribe(t, 100, "", 0), slow = subscribe(t, 101, "", 0);
    size_t from = t->sent.n;
    dt_tick(t, 0.01, 0.01);
    assert_true(frame_to(t, from, &fast).full && frame_to(t, from, &slow).full);
    t->lagging_port = 101;
    for (int i = 0; i < 3; i++) { /* deltas: the fast one only */
        set(t, "a", 0.2 + 0.1 * i, 0.015 + 0.01 * i);
        from = t->sent.n;
        dt_tick(t, 0.02 + 0.01 * i, 0.01);
        assert_false(frame_to(t, from, &fast).full);
        assert_int_equal(frame_to(t, from, &fast).n_objects, 1);
        assert_int_equal(frame_to(t, from, &slow).parts, 0);
    }
    assert_int_equal(t->st.stats.frames_deferred, 3);
    from = t->sent.n;
    dt_tick(t, 1.05, 0.01); /* the group's keyframe (--keyframe-ms 1000): to both */
    assert_true(frame_to(t, from, &fast).full && frame_to(t, from, &slow).full);
    set(t, "a", 0.9, 1.055);
    struct netaddr late = subscribe(t, 102, "", 1.056); /* a joiner: the two-pass frame */
    uint64_t deferred = t->st.stats.frames_deferred;
    from = t->sent.n;
    dt_tick(t, 1.06, 0.01);
    assert_int_equal(frame_to(t, from, &slow).parts, 0);
    assert_true(frame_to(t, from, &late).full);
    assert_int_equal(t->st.stats.frames_deferred, deferred + 1); /* once, though put off twice */
    t->lagging_port = 0;                                         /* caught up */
    set(t, "a", 1.0, 1.065);
    from = t->sent.n;
    dt_tick(t, 1.07, 0.01);
    assert_false(frame_to(t, from, &fast).full);
    struct frame f = frame_to(t, from, &slow);
    assert_true(f.full);
    assert_int_equal(f.n_objects, 1);
    from = t->sent.n;
    set(t, "a", 1.1, 1.075);
    dt_tick(t, 1.08, 0.01); /* and deltas again */
    assert_false(frame_to(t, from, &slow).full);
    assert_int_equal(frame_to(t, from, &slow).n_objects, 1);
    dt_free(t);
}

/* A subscription on a held transport (a WebSocket) never expires: it ends with its connection. */
static void a_held_subscription_outlives_the_timeout(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    set(t, "a", 0.1, 0);
    t->sink.held = true;
    struct netaddr s = subscribe(t, 100, "", 0);
    assert_true(dt_last(t).expires == 0); /* "until the connection closes" */
    t->sink.held = false;
    struct netaddr timed = subscribe(t, 101, "", 0);
    size_t from = t->sent.n;
    dt_tick(t, 3 * t->st.cfg.sub_timeout_s, 0.01);
    assert_true(frame_to(t, from, &s).full);
    assert_int_equal(frame_to(t, from, &timed).parts, 0); /* expired */
    assert_int_equal(sub_count(&t->st.subs), 1);
    t->sink.held = true;
    struct netaddr tapper = subscribe(t, 102, "\"tap\":true", 3 * t->st.cfg.sub_timeout_s);
    t->sink.held = false;
    assert_int_equal(t->st.taps.n, 1);
    state_forget_peer(&t->st, &timed); /* neither any more: nothing happens */
    state_forget_peer(&t->st, &s);     /* the connections close */
    state_forget_peer(&t->st, &tapper);
    assert_int_equal(sub_count(&t->st.subs), 0);
    assert_int_equal(t->st.taps.n, 0);
    dt_free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(world_frames_carry_world_poses_and_parents_when_needed),
        cmocka_unit_test(local_frames_carry_local_poses_and_every_parent),
        cmocka_unit_test(a_first_frame_is_full_then_deltas_carry_only_changes),
        cmocka_unit_test(a_lagging_subscriber_gets_keyframes_only_then_a_full_frame),
        cmocka_unit_test(a_held_subscription_outlives_the_timeout),
        cmocka_unit_test(a_removal_is_announced_once_and_a_recreated_name_is_not_removed),
        cmocka_unit_test(a_joining_member_gets_its_own_full_frame_and_the_others_the_delta),
        cmocka_unit_test(keyframes_come_every_keyframe_interval),
        cmocka_unit_test(each_group_frames_at_its_own_rate),
        cmocka_unit_test(a_removal_the_log_could_not_record_makes_the_next_frame_full),
        cmocka_unit_test(a_frame_bigger_than_a_payload_is_split_into_parts_that_each_fit),
        cmocka_unit_test(objects_idle_past_the_ttl_are_removed_and_announced),
        cmocka_unit_test(an_expired_subscription_gets_no_more_frames),
        cmocka_unit_test(a_filter_selects_what_its_group_receives),
        cmocka_unit_test(a_small_group_among_many_moving_gets_only_its_changes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
