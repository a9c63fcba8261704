/* tests/unit/daemon/test_tree.c: the transform tree (daemon/tree.h) through the request path,
 * against an external reference: world poses, lookups and world velocities that scipy computed
 * for seeded random trees (tests/data/tree_reference.txt, made by
 * tests/data/gen_tree_reference.py; the format is in its docstring), read at run time, so no
 * scipy is needed here. In each smoothing mode, after the objects settle: the world pose get
 * encodes, the get reply itself, the frame cache (tree_frame_q/p) and lookup, each to 1e-9;
 * in interp between two samples, world poses and velocities to 1e-9. Then the world pose kept to
 * 1e-12 across reparenting and detaching (settled, in motion, undone, 500 times over) and the
 * deletion of a parent (whose frame carries the orphans with "parent":null); cycles, the depth
 * limit and unknown parents refused with nothing changed.
 *
 * Which numbers: get's world_q and world_p are tree_world_pose's (handle_get encodes what it
 * returns), so the 1e-9 check is made on tree_world_pose itself, at full precision, AND on the
 * parsed get reply: it prints quaternions with 10 decimals (at most 2e-10 rad of rounding, within
 * the budget) and positions and velocities exactly (17 digits). Lookup is checked as parsed,
 * the only way to see its numbers. Frames print positions with 9 decimals, so a frame's poses
 * are checked to 1e-9 plus that rounding.
 *
 * Errors are angles between quaternions (q and -q alike) in radians and distances in metres
 * (rad/s and m/s for velocities); positions up to 1e4 m share the same absolute 1e-9 m bound.
 * The worst error of each check is printed when its test ends. */
#include "daemontest.h"

#include <math.h>
#include <stdarg.h>
#include <uv.h>

#include "tree.h"

#ifndef TREE_REFERENCE
#error "TREE_REFERENCE must name tests/data/tree_reference.txt"
#endif

/* The reference file's limits: it has 361 objects and 300 lookups. */
#define REF_OBJ_MAX    1024
#define REF_LOOKUP_MAX 1024
#define LINE_MAX_LEN   1024

/* Against scipy: what the issue asks of get, lookup and the frame cache. */
static const double TOL_Q = 1e-9; /* rad */
static const double TOL_P = 1e-9; /* m */
/* A world pose kept across a change of the tree: one re-expression's rounding, a few ulps of
 * the metre-scale poses of t1 and t2. */
static const double TOL_KEEP = 1e-12;
/* A frame prints q with 10 decimals and p with MSG_POS_DECIMALS (9): rounding of at most
 * 5e-11 per component of q (about 2e-10 rad) and sqrt(3) * 5e-10 m of p. */
static const double FRAME_ROUND_Q = 2e-10;
static const double FRAME_ROUND_P = 8.7e-10;

/* Ticks at the default --tick-hz 60; settling is bounded (follow from a half turn to 1e-6 rad
 * takes about 90 ticks at the default tau of 0.1 s). */
static const double TICK_S = 1.0 / 60;
enum { SETTLE_TICKS_MAX = 2000 };

struct ref_obj {
    char name[MSG_NAME_MAX + 1];
    char parent[MSG_NAME_MAX + 1]; /* empty for a root */
    quat q, world_q;
    vec3 p, world_p;
    /* its motion record: interp sample A, and at fraction f from A to (q, p) its world pose
     * and velocity */
    bool has_motion;
    quat a_q, m_world_q;
    vec3 a_p, m_world_p, m_omega, m_vel;
    double f;
};

struct ref_lookup {
    char from[MSG_NAME_MAX + 1], to[MSG_NAME_MAX + 1];
    quat q;
    vec3 p;
};

struct ref {
    size_t n_obj, n_lookup;
    struct ref_obj obj[REF_OBJ_MAX];
    struct ref_lookup lookup[REF_LOOKUP_MAX];
};

/* ---- The reference --------------------------------------------------------------------- */

/* Reads up to max numbers from s; returns how many. */
static int read_numbers(const char *s, double *v, int max)
{
    int n = 0;
    for (;;) {
        char *end;
        double x = strtod(s, &end);
        if (end == s)
            return n;
        if (n == max)
            return max + 1;
        v[n++] = x;
        s = end;
    }
}

static quat q_at(const double *v)
{
    return (quat){v[0], v[1], v[2], v[3]};
}

static vec3 v_at(const double *v)
{
    return (vec3){v[0], v[1], v[2]};
}

/* The index of the reference object called name; fails the test if there is none. */
static size_t ref_index(const struct ref *ref, const char *name)
{
    for (size_t i = 0; i < ref->n_obj; i++) {
        if (strcmp(ref->obj[i].name, name) == 0)
            return i;
    }
    fail_msg("%s is not in the reference", name);
    return 0;
}

static const struct ref_obj *ref_find(const struct ref *ref, const char *name)
{
    return &ref->obj[ref_index(ref, name)];
}

static int load_reference(void **state)
{
    struct ref *ref = calloc(1, sizeof *ref);
    assert_non_null(ref);
    FILE *f = fopen(TREE_REFERENCE, "r");
    assert_non_null(f);
    char line[LINE_MAX_LEN];
    while (fgets(line, sizeof line, f)) {
        if (line[0] == '#' || line[0] == '\n')
            continue;
        char kind[16], a[MSG_NAME_MAX + 1], b[MSG_NAME_MAX + 1];
        int off = 0;
        assert_int_equal(sscanf(line, "%15s %64s %64s%n", kind, a, b, &off), 3);
        double v[24];
        int n = read_numbers(line + off, v, 24);
        if (strcmp(kind, "obj") == 0) {
            assert_int_equal(n, 14);
            assert_true(ref->n_obj < REF_OBJ_MAX);
            struct ref_obj *o = &ref->obj[ref->n_obj++];
            strcpy(o->name, a);
            strcpy(o->parent, strcmp(b, "-") == 0 ? "" : b);
            o->q = q_at(v);
            o->p = v_at(v + 4);
            o->world_q = q_at(v + 7);
            o->world_p = v_at(v + 11);
        } else if (strcmp(kind, "motion") == 0) {
            /* one word fewer: b is sample A's w */
            off = 0;
            assert_int_equal(sscanf(line, "%15s %64s%n", kind, a, &off), 2);
            n = read_numbers(line + off, v, 24);
            assert_int_equal(n, 21);
            struct ref_obj *o = &ref->obj[ref_index(ref, a)];
            o->has_motion = true;
            o->a_q = q_at(v);
            o->a_p = v_at(v + 4);
            o->f = v[7];
            o->m_world_q = q_at(v + 8);
            o->m_world_p = v_at(v + 12);
            o->m_omega = v_at(v + 15);
            o->m_vel = v_at(v + 18);
        } else {
            assert_string_equal(kind, "lookup");
            assert_int_equal(n, 7);
            assert_true(ref->n_lookup < REF_LOOKUP_MAX);
            struct ref_lookup *l = &ref->lookup[ref->n_lookup++];
            strcpy(l->from, a);
            strcpy(l->to, b);
            l->q = q_at(v);
            l->p = v_at(v + 4);
        }
    }
    fclose(f);
    assert_true(ref->n_obj > 300 && ref->n_lookup >= 300); /* the file is the one documented */
    for (size_t i = 0; i < ref->n_obj; i++)
        assert_true(ref->obj[i].has_motion);
    *state = ref;
    return 0;
}

static int free_reference(void **state)
{
    free(*state);
    return 0;
}

/* ---- Errors ---------------------------------------------------------------------------- */

/* The angle between the rotations of a and b (any norm; q and -q alike), written out here
 * rather than taken from quat.h, which is part of what is under test: 2 atan2(|v|, |w|) of
 * conj(a) b, accurate at small and large angles. */
static double angle_between(quat a, quat b)
{
    double w = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
    double x = a.w * b.x - a.x * b.w - a.y * b.z + a.z * b.y;
    double y = a.w * b.y + a.x * b.z - a.y * b.w - a.z * b.x;
    double z = a.w * b.z - a.x * b.y + a.y * b.x - a.z * b.w;
    return 2.0 * atan2(sqrt(x * x + y * y + z * z), fabs(w));
}

static double distance(vec3 a, vec3 b)
{
    double x = a.x - b.x, y = a.y - b.y, z = a.z - b.z;
    return sqrt(x * x + y * y + z * z);
}

/* The worst errors of one check, and where they were. */
struct worst {
    const char *what;
    const char *unit_q, *unit_p; /* NULL: rad and m */
    double q, p;
    char q_at[2 * MSG_NAME_MAX + 8], p_at[2 * MSG_NAME_MAX + 8];
    size_t n;
};

/* Records the errors of (q, p) against (want_q, want_p) at `at`, and fails beyond tol_q, tol_p. */
static void check_pose(struct worst *w, const char *at, quat q, vec3 p, quat want_q, vec3 want_p,
                       double tol_q, double tol_p)
{
    double eq = angle_between(q, want_q), ep = distance(p, want_p);
    w->n++;
    if (!(eq <= w->q) || w->n == 1) {
        w->q = eq;
        snprintf(w->q_at, sizeof w->q_at, "%s", at);
    }
    if (!(ep <= w->p) || w->n == 1) {
        w->p = ep;
        snprintf(w->p_at, sizeof w->p_at, "%s", at);
    }
    if (!(eq <= tol_q) || !(ep <= tol_p)) {
        fail_msg("%s: %s is %.3g rad and %.3g m away: q [%.17g %.17g %.17g %.17g] p [%.17g "
                 "%.17g %.17g], expected q [%.17g %.17g %.17g %.17g] p [%.17g %.17g %.17g]",
                 w->what, at, eq, ep, q.w, q.x, q.y, q.z, p.x, p.y, p.z, want_q.w, want_q.x,
                 want_q.y, want_q.z, want_p.x, want_p.y, want_p.z);
    }
}

/* Records the errors of velocities (omega, vel) against (want_omega, want_vel) at `at` in w's
 * q and p slots (rad/s and m/s), and fails beyond tol times max(1, |want|). */
static void check_motion(struct worst *w, const char *at, vec3 omega, vec3 vel, vec3 want_omega,
                         vec3 want_vel, double tol)
{
    double eo = distance(omega, want_omega), ev = distance(vel, want_vel);
    w->n++;
    if (!(eo <= w->q) || w->n == 1) {
        w->q = eo;
        snprintf(w->q_at, sizeof w->q_at, "%s", at);
    }
    if (!(ev <= w->p) || w->n == 1) {
        w->p = ev;
        snprintf(w->p_at, sizeof w->p_at, "%s", at);
    }
    if (!(eo <= tol * fmax(1.0, vec3_norm(want_omega))) ||
        !(ev <= tol * fmax(1.0, vec3_norm(want_vel)))) {
        fail_msg("%s: %s: omega [%.17g %.17g %.17g] vel [%.17g %.17g %.17g], expected omega "
                 "[%.17g %.17g %.17g] vel [%.17g %.17g %.17g]",
                 w->what, at, omega.x, omega.y, omega.z, vel.x, vel.y, vel.z, want_omega.x,
                 want_omega.y, want_omega.z, want_vel.x, want_vel.y, want_vel.z);
    }
}

static void report(const struct worst *w)
{
    print_message("  %-44s %4zu checked, worst %.3g %s (%s), %.3g %s (%s)\n", w->what, w->n, w->q,
                  w->unit_q ? w->unit_q : "rad", w->q_at, w->p, w->unit_p ? w->unit_p : "m",
                  w->p_at);
}

/* ---- Requests -------------------------------------------------------------------------- */

/* Sends the request (a C string) from one address at now; returns the replies it caused. */
static size_t send_text(struct dt *t, double now, const char *req)
{
    struct netaddr a = dt_addr(4000);
    return dt_send(t, &a, req, now);
}

/* Formats a request into req (LINE_MAX_LEN bytes). */
static void format(char *req, const char *fmt, va_list ap)
{
    int n = vsnprintf(req, LINE_MAX_LEN, fmt, ap);
    assert_true(n > 0 && n < LINE_MAX_LEN);
}

/* Sends the formatted request; returns the replies it caused. */
__attribute__((format(printf, 3, 4))) static size_t request(struct dt *t, double now,
                                                            const char *fmt, ...)
{
    char req[LINE_MAX_LEN];
    va_list ap;
    va_start(ap, fmt);
    format(req, fmt, ap);
    va_end(ap);
    return send_text(t, now, req);
}

/* The formatted request must be answered with the error `want`. */
__attribute__((format(printf, 4, 5))) static void
expect_error(struct dt *t, double now, enum msg_err want, const char *fmt, ...)
{
    char req[LINE_MAX_LEN];
    va_list ap;
    va_start(ap, fmt);
    format(req, fmt, ap);
    va_end(ap);
    assert_int_equal(send_text(t, now, req), 1);
    struct msg_reply r = dt_last(t);
    if (r.op != MSG_REPLY_ERROR || r.code != want)
        fail_msg("%s: expected %s, got %s", req, msg_err_name(want), dt_last_raw(t)->data);
}

/* A set of name's local pose; parent NULL leaves it out (keep), "" is "parent":null; mode NULL
 * leaves it out. It must apply: a set without ack is answered only when it fails. */
static void set_pose(struct dt *t, double now, const char *name, const char *parent, quat q, vec3 p,
                     const char *mode)
{
    char extra[160] = "";
    size_t n = 0;
    if (parent != NULL && parent[0] != '\0')
        n += (size_t)snprintf(extra + n, sizeof extra - n, ",\"parent\":\"%s\"", parent);
    else if (parent != NULL)
        n += (size_t)snprintf(extra + n, sizeof extra - n, ",\"parent\":null");
    if (mode != NULL)
        snprintf(extra + n, sizeof extra - n, ",\"mode\":\"%s\"", mode);
    size_t replies = request(t, now,
                             "{\"op\":\"set\",\"name\":\"%s\",\"q\":[%.17g,%.17g,%.17g,%.17g],"
                             "\"p\":[%.17g,%.17g,%.17g]%s}",
                             name, q.w, q.x, q.y, q.z, p.x, p.y, p.z, extra);
    if (replies != 0)
        fail_msg("set %s was answered: %s", name, dt_last_raw(t)->data);
}

/* A set that only moves name in the tree (no pose): parent "" detaches. */
static void set_parent(struct dt *t, double now, const char *name, const char *parent)
{
    size_t replies =
        parent[0] != '\0'
            ? request(t, now, "{\"op\":\"set\",\"name\":\"%s\",\"parent\":\"%s\"}", name, parent)
            : request(t, now, "{\"op\":\"set\",\"name\":\"%s\",\"parent\":null}", name);
    if (replies != 0)
        fail_msg("moving %s under '%s' was answered: %s", name, parent, dt_last_raw(t)->data);
}

static struct store_object *obj(struct dt *t, const char *name)
{
    struct store_object *o = store_find(&t->st.store, name, strlen(name));
    if (o == NULL)
        fail_msg("no object %s", name);
    return o;
}

/* Ticks until nothing moves (at least one tick, which composes what changed since the last);
 * returns the ticks taken. */
static int settle(struct dt *t, double *now)
{
    int ticks = 0;
    do {
        *now += TICK_S;
        dt_tick(t, *now, TICK_S);
        ticks++;
        assert_true(ticks < SETTLE_TICKS_MAX);
    } while (store_moving_count(&t->st.store) > 0);
    return ticks;
}

/* ---- Building the reference trees ------------------------------------------------------- */

/* The pose each object starts from: its reference pose turned by 0.54 rad and shifted by
 * 1.08 m, so follow and interp have a way to go. */
static quat start_q(quat q)
{
    quat d = quat_from_rotvec((vec3){0.4, -0.3, 0.2});
    return quat_mul(q, d);
}

static vec3 start_p(vec3 p)
{
    return vec3_add(p, (vec3){0.5, -0.75, 0.6});
}

/* Creates every reference object through set (parents first, each with its parent, in `mode`)
 * at its start pose, lets them settle, then sets each to its reference local pose (half of them
 * naming their parent again, or null for a root, which must change nothing) and lets them settle
 * again: interp samples 0.5 s apart. Returns the ticks the second settling took. */
static int build(struct dt *t, const struct ref *ref, const char *mode, double *now)
{
    for (size_t i = 0; i < ref->n_obj; i++) {
        const struct ref_obj *o = &ref->obj[i];
        set_pose(t, *now, o->name, o->parent[0] ? o->parent : NULL, start_q(o->q), start_p(o->p),
                 mode);
    }
    assert_int_equal(store_count(&t->st.store), (uint32_t)ref->n_obj);
    settle(t, now);
    *now += 0.5;
    for (size_t i = 0; i < ref->n_obj; i++) {
        const struct ref_obj *o = &ref->obj[i];
        set_pose(t, *now, o->name, i % 2 ? o->parent : NULL, o->q, o->p, NULL);
    }
    return settle(t, now);
}

/* ---- World poses, get and the frame cache against scipy --------------------------------- */

static void check_world_poses(struct dt *t, const struct ref *ref, double now,
                              struct worst *composed, struct worst *got, struct worst *cached)
{
    for (size_t i = 0; i < ref->n_obj; i++) {
        const struct ref_obj *ro = &ref->obj[i];
        struct store_object *o = obj(t, ro->name);
        quat q;
        vec3 p;
        tree_world_pose(o, &q, &p); /* exactly what handle_get encodes as world_q, world_p */
        check_pose(composed, ro->name, q, p, ro->world_q, ro->world_p, TOL_Q, TOL_P);
        check_pose(cached, ro->name, tree_frame_q(o), tree_frame_p(o), ro->world_q, ro->world_p,
                   TOL_Q, TOL_P);
        assert_int_equal(request(t, now, "{\"op\":\"get\",\"name\":\"%s\"}", ro->name), 1);
        struct msg_reply r = dt_last(t);
        assert_int_equal(r.op, MSG_REPLY_OBJECT);
        assert_string_equal(r.parent, ro->parent);
        check_pose(got, ro->name, r.world_q, r.world_p, ro->world_q, ro->world_p, TOL_Q, TOL_P);
        /* settled: its local pose is the one it was sent, and it does not move */
        assert_true(angle_between(r.q, ro->q) <= TOL_Q && distance(r.p, ro->p) == 0);
        assert_true(vec3_norm(r.omega) == 0 && vec3_norm(r.vel) == 0);
    }
}

static void check_lookups(struct dt *t, const struct ref *ref, double now, struct worst *w)
{
    for (size_t i = 0; i < ref->n_lookup; i++) {
        const struct ref_lookup *l = &ref->lookup[i];
        assert_int_equal(
            request(t, now, "{\"op\":\"lookup\",\"from\":\"%s\",\"to\":\"%s\"}", l->from, l->to),
            1);
        struct msg_reply r = dt_last(t);
        assert_int_equal(r.op, MSG_REPLY_TRANSFORM);
        assert_string_equal(r.from, l->from);
        assert_string_equal(r.to, l->to);
        char at[2 * MSG_NAME_MAX + 8];
        snprintf(at, sizeof at, "%s -> %s", l->from, l->to);
        check_pose(w, at, r.q, r.p, l->q, l->p, TOL_Q, TOL_P);
    }
}

static void world_poses_match_scipy(const struct ref *ref, const char *mode)
{
    struct dt *t = dt_new(NULL);
    t->sink.proven = true; /* get and lookup are answered in full */
    double now = 0;
    int ticks = build(t, ref, mode, &now);
    struct worst composed = {.what = "tree_world_pose (what get encodes)"};
    struct worst got = {.what = "get's world_q, world_p (parsed)"};
    struct worst cached = {.what = "tree_frame_q/p (the frame cache)"};
    struct worst looked = {.what = "lookup (parsed)"};
    check_world_poses(t, ref, now, &composed, &got, &cached);
    check_lookups(t, ref, now, &looked);
    print_message("  %s: settled in %d ticks\n", mode, ticks);
    report(&composed);
    report(&got);
    report(&cached);
    report(&looked);
    dt_free(t);
}

static void in_snap_mode_world_poses_get_the_frame_cache_and_lookup_match_scipy(void **state)
{
    world_poses_match_scipy(*state, "snap");
}

static void in_follow_mode_world_poses_get_the_frame_cache_and_lookup_match_scipy(void **state)
{
    world_poses_match_scipy(*state, "follow");
}

static void in_interp_mode_world_poses_get_the_frame_cache_and_lookup_match_scipy(void **state)
{
    world_poses_match_scipy(*state, "interp");
}

/* ---- World velocities between interp samples, against scipy ----------------------------- */

/* Interp renders between two samples at a known fraction, so every object's local pose and
 * velocity there are scipy's Slerp and the samples' difference, and its world pose and
 * velocity follow from its ancestors' (the motion records of the reference): sample A at time
 * 0, sample B (the reference pose) at 1, one tick at 1.05 s rendering at 1.05 - 0.1 s. Poses
 * to 1e-9 rad and m, velocities to 1e-9 rad/s and m/s (relative above 1: world velocities of
 * the large tree reach 1e4 m/s). */
static void in_interp_mode_world_poses_and_velocities_in_motion_match_scipy(void **state)
{
    const struct ref *ref = *state;
    struct dt *t = dt_new(NULL);
    t->sink.proven = true;
    assert_true(t->st.smooth.interp_delay_s == 0.1);
    for (size_t i = 0; i < ref->n_obj; i++) {
        const struct ref_obj *o = &ref->obj[i];
        set_pose(t, 0.0, o->name, o->parent[0] ? o->parent : NULL, o->a_q, o->a_p, "interp");
    }
    for (size_t i = 0; i < ref->n_obj; i++)
        set_pose(t, 1.0, ref->obj[i].name, NULL, ref->obj[i].q, ref->obj[i].p, NULL);
    dt_tick(t, 1.05, 1.05);
    struct worst composed = {.what = "tree_world_pose in motion"};
    struct worst cached = {.what = "tree_frame_q/p in motion"};
    struct worst got = {.what = "get's world_q, world_p in motion"};
    struct worst motion = {
        .what = "get's omega, vel in motion", .unit_q = "rad/s", .unit_p = "m/s"};
    struct worst cached_motion = {
        .what = "tree_frame_omega/vel in motion", .unit_q = "rad/s", .unit_p = "m/s"};
    for (size_t i = 0; i < ref->n_obj; i++) {
        const struct ref_obj *ro = &ref->obj[i];
        assert_true(ro->f == 1.05 - 0.1);
        struct store_object *o = obj(t, ro->name);
        assert_true(store_is_moving(o));
        quat q;
        vec3 p;
        tree_world_pose(o, &q, &p);
        check_pose(&composed, ro->name, q, p, ro->m_world_q, ro->m_world_p, TOL_Q, TOL_P);
        check_pose(&cached, ro->name, tree_frame_q(o), tree_frame_p(o), ro->m_world_q,
                   ro->m_world_p, TOL_Q, TOL_P);
        check_motion(&cached_motion, ro->name, tree_frame_omega(o), tree_frame_vel(o), ro->m_omega,
                     ro->m_vel, TOL_P);
        assert_int_equal(request(t, 1.05, "{\"op\":\"get\",\"name\":\"%s\"}", ro->name), 1);
        struct msg_reply r = dt_last(t);
        check_pose(&got, ro->name, r.world_q, r.world_p, ro->m_world_q, ro->m_world_p, TOL_Q,
                   TOL_P);
        check_motion(&motion, ro->name, r.omega, r.vel, ro->m_omega, ro->m_vel, TOL_P);
    }
    report(&composed);
    report(&cached);
    report(&got);
    report(&motion);
    report(&cached_motion);
    dt_free(t);
}

/* ---- Subtrees and what a change of the tree must keep ----------------------------------- */

#define SUBTREE_MAX REF_OBJ_MAX

/* An object of a subtree and the world pose it had. */
struct kept {
    struct store_object *o;
    quat q;
    vec3 p;
};

struct subtree {
    size_t n;
    struct kept k[SUBTREE_MAX];
};

static void collect(struct subtree *s, struct store_object *o)
{
    assert_true(s->n < SUBTREE_MAX);
    struct kept *k = &s->k[s->n++];
    k->o = o;
    tree_world_pose(o, &k->q, &k->p);
    for (struct store_object *c = tree_first_child(o); c != NULL; c = tree_next_sibling(c))
        collect(s, c);
}

static uint32_t height(const struct store_object *o)
{
    uint32_t h = 0;
    for (const struct store_object *c = tree_first_child(o); c != NULL; c = tree_next_sibling(c)) {
        uint32_t hc = height(c) + 1;
        h = hc > h ? hc : h;
    }
    return h;
}

/* Every object of s is still where it was in the world: composed on demand, and (after a
 * tick, cached = true) in the frame cache too. */
static void check_kept(const struct subtree *s, struct worst *w, bool cached)
{
    for (size_t i = 0; i < s->n; i++) {
        const struct kept *k = &s->k[i];
        quat q;
        vec3 p;
        tree_world_pose(k->o, &q, &p);
        check_pose(w, k->o->name, q, p, k->q, k->p, TOL_KEEP, TOL_KEEP);
        if (cached) {
            check_pose(w, k->o->name, tree_frame_q(k->o), tree_frame_p(k->o), k->q, k->p, TOL_KEEP,
                       TOL_KEEP);
        }
    }
}

/* Every object's frame cache agrees with its pose composed on demand. The two compose in
 * different orders (the cache from the root down, tree_world_pose from the object up), so they
 * differ by rounding, which grows with the size of the positions: 1e-12 relative to |p| (or 1 m,
 * whichever is larger) here; chain/ and t3, t4 reach 1e3 m. */
static void check_cache_coherent(struct dt *t, struct worst *w)
{
    for (uint32_t i = 0; i < store_count(&t->st.store); i++) {
        const struct store_object *o = store_at(&t->st.store, i);
        quat q;
        vec3 p;
        tree_world_pose(o, &q, &p);
        check_pose(w, o->name, tree_frame_q(o), tree_frame_p(o), q, p, TOL_KEEP,
                   TOL_KEEP * fmax(1.0, vec3_norm(p)));
    }
}

/* The object of the metre-scale tree t1 with the most descendants, below its root, of a height
 * that leaves room for a deep new parent (at most half the depth limit). */
static struct store_object *biggest_inner_subtree(struct dt *t, const struct ref *ref)
{
    struct store_object *best = NULL;
    uint64_t best_n = 0;
    for (size_t i = 0; i < ref->n_obj; i++) {
        if (strncmp(ref->obj[i].name, "t1/", 3) != 0 || ref->obj[i].parent[0] == '\0')
            continue;
        struct store_object *o = obj(t, ref->obj[i].name);
        uint64_t n = tree_subtree_size(o, REF_OBJ_MAX);
        if (height(o) <= MSG_DEPTH_MAX / 2 && n > best_n) {
            best = o;
            best_n = n;
        }
    }
    assert_non_null(best);
    assert_true(best_n >= 3);
    return best;
}

/* The deepest object of t2 under which x's subtree still fits the depth limit. */
static struct store_object *deepest_fitting_parent(struct dt *t, const struct ref *ref,
                                                   const struct store_object *x)
{
    struct store_object *best = NULL;
    uint32_t h = height(x);
    for (size_t i = 0; i < ref->n_obj; i++) {
        if (strncmp(ref->obj[i].name, "t2/", 3) != 0)
            continue;
        struct store_object *o = obj(t, ref->obj[i].name);
        uint32_t d = tree_depth(o);
        if (d + 1 + h <= MSG_DEPTH_MAX && (best == NULL || d > tree_depth(best)))
            best = o;
    }
    assert_non_null(best);
    return best;
}

static void moved_and_detached_subtrees_keep_their_world_poses(const struct ref *ref,
                                                               const char *mode)
{
    struct dt *t = dt_new(NULL);
    t->sink.proven = true;
    double now = 0;
    build(t, ref, mode, &now);
    struct worst w = {.what = "world poses kept (on demand, then cached)"};
    struct store_object *x = biggest_inner_subtree(t, ref);
    struct store_object *y = deepest_fitting_parent(t, ref, x);
    struct store_object *old_parent = x->parent;
    char x_name[MSG_NAME_MAX + 1];
    strcpy(x_name, x->name);
    static struct subtree s;
    s.n = 0;
    collect(&s, x);
    uint32_t children = tree_children(x), old_siblings = tree_children(old_parent);

    /* moved under another tree's object: kept at once, and after the tick that composes it */
    set_parent(t, now, x_name, y->name);
    assert_ptr_equal(x->parent, y);
    assert_int_equal(tree_children(x), children);
    assert_int_equal(tree_children(old_parent), old_siblings - 1);
    check_kept(&s, &w, false);
    settle(t, &now);
    check_kept(&s, &w, true);
    assert_int_equal(request(t, now, "{\"op\":\"get\",\"name\":\"%s\"}", x_name), 1);
    assert_string_equal(dt_last(t).parent, y->name);

    /* detached: a root whose local pose is its world pose */
    set_parent(t, now, x_name, "");
    assert_null(x->parent);
    check_kept(&s, &w, false);
    settle(t, &now);
    check_kept(&s, &w, true);
    assert_true(angle_between(x->shown, s.k[0].q) <= TOL_KEEP &&
                distance(x->shown_p, s.k[0].p) <= TOL_KEEP);
    assert_int_equal(request(t, now, "{\"op\":\"get\",\"name\":\"%s\"}", x_name), 1);
    struct msg_reply r = dt_last(t);
    assert_false(r.parent_len > 0);
    assert_int_equal(r.children, children);

    /* and back where it was: every object of the subtree at its reference world pose again */
    set_parent(t, now, x_name, old_parent->name);
    settle(t, &now);
    struct worst back = {.what = "moved back: world poses against scipy"};
    for (size_t i = 0; i < s.n; i++) {
        const struct ref_obj *ro = ref_find(ref, s.k[i].o->name);
        quat q;
        vec3 p;
        tree_world_pose(s.k[i].o, &q, &p);
        check_pose(&back, ro->name, q, p, ro->world_q, ro->world_p, TOL_Q, TOL_P);
    }
    print_message("  %s: moved %s (%zu objects) under %s (depth %u), then detached it\n", mode,
                  x_name, s.n, y->name, tree_depth(y));
    report(&w);
    report(&back);
    dt_free(t);
}

static void in_snap_mode_a_moved_or_detached_subtree_keeps_its_world_poses(void **state)
{
    moved_and_detached_subtrees_keep_their_world_poses(*state, "snap");
}

static void in_follow_mode_a_moved_or_detached_subtree_keeps_its_world_poses(void **state)
{
    moved_and_detached_subtrees_keep_their_world_poses(*state, "follow");
}

static void in_interp_mode_a_moved_or_detached_subtree_keeps_its_world_poses(void **state)
{
    moved_and_detached_subtrees_keep_their_world_poses(*state, "interp");
}

/* Every move re-expresses the local poses of the object moved, with the rounding of one rigid
 * transform; moved away and back 500 times (every other time by way of a detach), the subtree
 * must not drift off its world poses (measured: 2.8e-13 m here, 4.9e-13 m after 1,000). */
static void a_subtree_moved_back_and_forth_500_times_does_not_drift(void **state)
{
    const struct ref *ref = *state;
    struct dt *t = dt_new(NULL);
    t->sink.proven = true;
    double now = 0;
    build(t, ref, "follow", &now);
    struct store_object *x = biggest_inner_subtree(t, ref);
    struct store_object *y = deepest_fitting_parent(t, ref, x);
    struct store_object *home = x->parent;
    static struct subtree s;
    s.n = 0;
    collect(&s, x);
    for (int i = 0; i < 500; i++) {
        set_parent(t, now, x->name, y->name);
        set_parent(t, now, x->name, i % 2 ? home->name : "");
        if (i % 2 == 0)
            set_parent(t, now, x->name, home->name);
    }
    settle(t, &now);
    assert_int_equal(store_moving_count(&t->st.store), 0);
    struct worst w = {.what = "world poses after 500 round trips"};
    check_kept(&s, &w, true);
    report(&w);
    dt_free(t);
}

/* While everything moves (follow and interp, 3 ticks after the reference poses were sent),
 * a moved subtree keeps the world pose it has at that instant, and once settled every cache
 * agrees with the poses composed on demand. */
static void moving_while_in_motion(const struct ref *ref, const char *mode)
{
    struct dt *t = dt_new(NULL);
    t->sink.proven = true;
    double now = 0;
    for (size_t i = 0; i < ref->n_obj; i++) {
        const struct ref_obj *o = &ref->obj[i];
        set_pose(t, now, o->name, o->parent[0] ? o->parent : NULL, start_q(o->q), start_p(o->p),
                 mode);
    }
    settle(t, &now);
    now += 0.5;
    for (size_t i = 0; i < ref->n_obj; i++)
        set_pose(t, now, ref->obj[i].name, NULL, ref->obj[i].q, ref->obj[i].p, NULL);
    for (int i = 0; i < 3; i++) { /* interp moves for its delay, 0.1 s: 6 ticks */
        now += TICK_S;
        dt_tick(t, now, TICK_S);
    }
    assert_true(store_moving_count(&t->st.store) > 0);
    /* the world velocities get composes on demand are the ones the frames carry (the cache) */
    struct worst motion = {
        .what = "get's omega, vel = the cache's", .unit_q = "rad/s", .unit_p = "m/s"};
    size_t moving = 0;
    for (uint32_t i = 0; i < store_count(&t->st.store); i++) {
        const struct store_object *o = store_at(&t->st.store, i);
        assert_int_equal(request(t, now, "{\"op\":\"get\",\"name\":\"%s\"}", o->name), 1);
        struct msg_reply r = dt_last(t);
        check_motion(&motion, o->name, r.omega, r.vel, tree_frame_omega(o), tree_frame_vel(o),
                     TOL_KEEP);
        moving += vec3_norm(r.omega) > 0 || vec3_norm(r.vel) > 0;
    }
    assert_true(moving > ref->n_obj / 2);
    report(&motion);
    struct worst w = {.what = "world poses kept in motion (on demand)"};
    struct worst coherent = {.what = "frame cache = composed, once settled"};
    struct store_object *x = biggest_inner_subtree(t, ref);
    struct store_object *y = deepest_fitting_parent(t, ref, x);
    static struct subtree s;
    s.n = 0;
    collect(&s, x);
    set_parent(t, now, x->name, y->name);
    check_kept(&s, &w, false);
    s.n = 0;
    collect(&s, x);
    set_parent(t, now, x->name, "");
    check_kept(&s, &w, false);
    settle(t, &now);
    check_cache_coherent(t, &coherent);
    report(&w);
    report(&coherent);
    dt_free(t);
}

static void in_follow_mode_a_subtree_moved_in_motion_keeps_its_world_poses(void **state)
{
    moving_while_in_motion(*state, "follow");
}

static void in_interp_mode_a_subtree_moved_in_motion_keeps_its_world_poses(void **state)
{
    moving_while_in_motion(*state, "interp");
}

/* A move whose update is then refused is undone (handle.c: the update applies whole or not at
 * all): interp refuses a second sample at the same sender time after the move under the new
 * parent was made, and the object must be back under its parent at its world pose. */
#define UNDO_SAMPLE                                                                                \
    "{\"op\":\"set\",\"name\":\"%s\",\"q\":[%.17g,%.17g,%.17g,%.17g],\"t\":100,\"ack\":true%s}"

static void a_move_undone_by_a_refused_sample_leaves_the_subtree_where_it_was(void **state)
{
    const struct ref *ref = *state;
    struct dt *t = dt_new(NULL);
    t->sink.proven = true;
    double now = 0;
    build(t, ref, "interp", &now);
    struct store_object *x = biggest_inner_subtree(t, ref);
    struct store_object *y = deepest_fitting_parent(t, ref, x);
    struct store_object *old_parent = x->parent;
    const struct ref_obj *rx = ref_find(ref, x->name);
    assert_int_equal(request(t, now, UNDO_SAMPLE, x->name, rx->q.w, rx->q.x, rx->q.y, rx->q.z, ""),
                     1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_ACK);
    settle(t, &now);
    static struct subtree s;
    s.n = 0;
    collect(&s, x);
    quat shown = x->shown, target = x->target;
    vec3 shown_p = x->shown_p, target_p = x->target_p;
    uint32_t y_children = tree_children(y);

    char with_parent[MSG_NAME_MAX + 16];
    snprintf(with_parent, sizeof with_parent, ",\"parent\":\"%s\"", y->name);
    assert_int_equal(
        request(t, now, UNDO_SAMPLE, x->name, rx->q.w, rx->q.x, rx->q.y, rx->q.z, with_parent), 1);
    struct msg_reply r = dt_last(t);
    assert_int_equal(r.op, MSG_REPLY_ERROR);
    assert_int_equal(r.code, MSG_ERR_STALE);
    assert_ptr_equal(x->parent, old_parent);
    assert_int_equal(tree_children(y), y_children);
    struct worst w = {.what = "world poses after the undone move"};
    check_kept(&s, &w, false);
    settle(t, &now);
    check_kept(&s, &w, true);
    struct worst local = {.what = "local pose after the undone move"};
    check_pose(&local, x->name, x->shown, x->shown_p, shown, shown_p, TOL_KEEP, TOL_KEEP);
    check_pose(&local, x->name, x->target, x->target_p, target, target_p, TOL_KEEP, TOL_KEEP);
    print_message("  local pose bit for bit as before: %s\n",
                  memcmp(&x->shown, &shown, sizeof shown) == 0 &&
                          memcmp(&x->shown_p, &shown_p, sizeof shown_p) == 0
                      ? "yes"
                      : "no (re-expressed there and back)");
    report(&w);
    report(&local);
    dt_free(t);
}

/* ---- Deleting an inner node -------------------------------------------------------------- */

/* What one frame carried, its parts put together. */
struct frame_entry {
    char name[MSG_NAME_MAX + 1];
    enum msg_parent parent;
    char parent_name[MSG_NAME_MAX + 1];
    quat q;
    vec3 p;
};

struct frame {
    bool full;
    size_t n, n_removed;
    struct frame_entry e[REF_OBJ_MAX];
    char removed[16][MSG_NAME_MAX + 1];
};

static void on_object(void *ctx, const struct msg_frame_entry *fe)
{
    struct frame *f = ctx;
    assert_true(f->n < REF_OBJ_MAX);
    struct frame_entry *e = &f->e[f->n++];
    memcpy(e->name, fe->name, fe->name_len);
    e->name[fe->name_len] = '\0';
    e->parent = fe->parent;
    e->parent_name[0] = '\0';
    if (fe->parent == MSG_PARENT_NAME) {
        memcpy(e->parent_name, fe->parent_name, fe->parent_len);
        e->parent_name[fe->parent_len] = '\0';
    }
    e->q = fe->q;
    e->p = fe->p;
}

static void on_removed(void *ctx, const char *name, size_t len)
{
    struct frame *f = ctx;
    assert_true(f->n_removed < 16);
    memcpy(f->removed[f->n_removed], name, len);
    f->removed[f->n_removed++][len] = '\0';
}

/* The frame sent since datagram `from` (one subscriber), its parts put together. */
static void frame_since(const struct dt *t, size_t from, struct frame *f)
{
    memset(f, 0, sizeof *f);
    struct msg_reply_handlers h = {.ctx = f, .object = on_object, .removed = on_removed};
    assert_true(t->sent.n > from);
    for (size_t i = from; i < t->sent.n; i++) {
        struct msg_reply r;
        assert_int_equal(msg_parse_reply(t->sent.d[i].data, t->sent.d[i].len, &r, &h, NULL),
                         MSG_OK);
        assert_int_equal(r.op, MSG_REPLY_STATE);
        assert_int_equal(r.part, (uint32_t)(i - from));
        assert_int_equal(r.parts, (uint32_t)(t->sent.n - from));
        f->full = r.full;
    }
}

static const struct frame_entry *frame_find(const struct frame *f, const char *name)
{
    for (size_t i = 0; i < f->n; i++) {
        if (strcmp(f->e[i].name, name) == 0)
            return &f->e[i];
    }
    return NULL;
}

/* The object of t1 with a parent and the most children. */
static struct store_object *busiest_inner_node(struct dt *t, const struct ref *ref)
{
    struct store_object *best = NULL;
    for (size_t i = 0; i < ref->n_obj; i++) {
        if (strncmp(ref->obj[i].name, "t1/", 3) != 0 || ref->obj[i].parent[0] == '\0')
            continue;
        struct store_object *o = obj(t, ref->obj[i].name);
        if (best == NULL || tree_children(o) > tree_children(best))
            best = o;
    }
    assert_non_null(best);
    assert_true(tree_children(best) >= 2);
    return best;
}

static void deleting_an_inner_node(const struct ref *ref, const char *mode)
{
    struct dt *t = dt_new(NULL);
    t->sink.proven = true;
    double now = 0;
    build(t, ref, mode, &now);
    struct netaddr sub = dt_addr(7000);
    assert_int_equal(dt_send(t, &sub, "{\"op\":\"subscribe\"}", now), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_SUBSCRIBED);
    now += TICK_S;
    dt_tick(t, now, TICK_S); /* the subscriber's first, full frame */

    struct store_object *n = busiest_inner_node(t, ref);
    struct store_object *grandparent = n->parent;
    char n_name[MSG_NAME_MAX + 1];
    strcpy(n_name, n->name);
    uint32_t siblings = tree_children(grandparent);
    /* its children, each with its subtree, and how many children each has */
    static struct subtree s;
    s.n = 0;
    struct store_object *orphans[REF_OBJ_MAX];
    uint32_t orphan_children[REF_OBJ_MAX];
    size_t n_orphans = 0;
    for (struct store_object *c = tree_first_child(n); c != NULL; c = tree_next_sibling(c)) {
        orphans[n_orphans] = c;
        orphan_children[n_orphans++] = tree_children(c);
        collect(&s, c);
    }

    assert_int_equal(request(t, now, "{\"op\":\"delete\",\"name\":\"%s\"}", n_name), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_ACK);
    struct worst w = {.what = "orphans' world poses kept"};
    check_kept(&s, &w, false);
    size_t from = t->sent.n;
    now += TICK_S;
    dt_tick(t, now, TICK_S);
    check_kept(&s, &w, true);
    assert_int_equal(tree_children(grandparent), siblings - 1);

    /* the frame that carries the removal carries the orphans: roots now, with "parent":null,
     * at their world poses (to the frame's printed precision) */
    static struct frame f;
    frame_since(t, from, &f);
    assert_false(f.full);
    assert_int_equal(f.n_removed, 1);
    assert_string_equal(f.removed[0], n_name);
    struct worst framed = {.what = "orphans in the removal's frame"};
    for (size_t i = 0; i < n_orphans; i++) {
        struct store_object *c = orphans[i];
        assert_null(c->parent);
        assert_int_equal(tree_children(c), orphan_children[i]);
        const struct frame_entry *e = frame_find(&f, c->name);
        if (e == NULL)
            fail_msg("the frame that removes %s does not carry its child %s", n_name, c->name);
        if (e->parent != MSG_PARENT_NONE)
            fail_msg("%s is carried without \"parent\":null", c->name);
        const struct ref_obj *ro = ref_find(ref, c->name);
        check_pose(&framed, c->name, e->q, e->p, ro->world_q, ro->world_p, TOL_Q + FRAME_ROUND_Q,
                   TOL_P + FRAME_ROUND_P);
        assert_int_equal(request(t, now, "{\"op\":\"get\",\"name\":\"%s\"}", c->name), 1);
        struct msg_reply r = dt_last(t);
        assert_int_equal(r.parent_len, 0);
        assert_int_equal(r.children, orphan_children[i]);
    }
    /* the orphans' descendants keep their parents */
    for (size_t i = 0; i < s.n; i++) {
        const struct ref_obj *ro = ref_find(ref, s.k[i].o->name);
        if (strcmp(ro->parent, n_name) != 0)
            assert_string_equal(s.k[i].o->parent->name, ro->parent);
    }
    print_message("  %s: deleted %s, %zu children (%zu objects below it)\n", mode, n_name,
                  n_orphans, s.n);
    report(&w);
    report(&framed);
    dt_free(t);
}

static void deleting_an_inner_node_makes_its_children_roots_in_the_same_frame(void **state)
{
    deleting_an_inner_node(*state, "snap");
    deleting_an_inner_node(*state, "follow");
    deleting_an_inner_node(*state, "interp");
}

/* ---- What is refused, and changes nothing ------------------------------------------------ */

/* Everything a refused request must leave as it was, of every object. */
struct snapshot_obj {
    const struct store_object *parent;
    quat shown, target;
    vec3 shown_p, target_p;
    uint64_t updates;
    uint32_t children, depth;
    quat world_q;
    vec3 world_p;
};

struct snapshot {
    uint32_t n;
    struct snapshot_obj o[REF_OBJ_MAX];
};

static void take(struct dt *t, struct snapshot *s)
{
    memset(s, 0, sizeof *s);
    s->n = store_count(&t->st.store);
    assert_true(s->n <= REF_OBJ_MAX);
    for (uint32_t i = 0; i < s->n; i++) {
        const struct store_object *o = store_at(&t->st.store, i);
        struct snapshot_obj *so = &s->o[i];
        so->parent = o->parent;
        so->shown = o->shown;
        so->target = o->target;
        so->shown_p = o->shown_p;
        so->target_p = o->target_p;
        so->updates = o->updates;
        so->children = tree_children(o);
        so->depth = tree_depth(o);
        tree_world_pose(o, &so->world_q, &so->world_p);
    }
}

static void assert_unchanged(struct dt *t, const struct snapshot *before, const char *why)
{
    static struct snapshot now;
    take(t, &now);
    assert_int_equal(now.n, before->n);
    for (uint32_t i = 0; i < now.n; i++) {
        if (memcmp(&now.o[i], &before->o[i], sizeof now.o[i]) != 0)
            fail_msg("%s changed %s", why, store_at(&t->st.store, i)->name);
    }
}

/* Creates a chain of n objects prefix/1 .. prefix/n at seeded poses (prefix/1 a root). */
static void chain(struct dt *t, double now, const char *prefix, int n)
{
    char name[MSG_NAME_MAX + 1], parent[MSG_NAME_MAX + 1] = "";
    for (int i = 1; i <= n; i++) {
        snprintf(name, sizeof name, "%s/%d", prefix, i);
        quat q = quat_from_rotvec((vec3){0.1 * i, -0.2, 0.05 * i * i});
        set_pose(t, now, name, parent[0] ? parent : NULL, q, (vec3){1.0 * i, 0.5, -0.25 * i},
                 "snap");
        strcpy(parent, name);
    }
}

static void cycles_of_one_two_five_and_thirty_three_are_refused_and_change_nothing(void **state)
{
    const struct ref *ref = *state;
    struct dt *t = dt_new(NULL);
    double now = 0;
    build(t, ref, "snap", &now);
    chain(t, now, "c", 5);
    settle(t, &now);
    static struct snapshot before;
    take(t, &before);
    uint64_t cycles = t->st.stats.rejected[MSG_ERR_CYCLE];
    static const struct {
        const char *name, *parent;
    } cycles_of[] = {
        {"c/3", "c/3"},          /* length 1: its own parent */
        {"c/1", "c/2"},          /* length 2 */
        {"c/1", "c/5"},          /* length 5 */
        {"chain/00", "chain/32"} /* length 33: the root under its deepest descendant */
    };
    for (size_t i = 0; i < sizeof cycles_of / sizeof cycles_of[0]; i++) {
        /* with a pose: the whole update is refused, not only the move */
        expect_error(t, now, MSG_ERR_CYCLE,
                     "{\"op\":\"set\",\"name\":\"%s\",\"parent\":\"%s\",\"q\":[0,1,0,0],"
                     "\"p\":[9,9,9],\"ack\":true}",
                     cycles_of[i].name, cycles_of[i].parent);
        assert_unchanged(t, &before, "a cycle");
        expect_error(t, now, MSG_ERR_CYCLE, "{\"op\":\"set\",\"name\":\"%s\",\"parent\":\"%s\"}",
                     cycles_of[i].name, cycles_of[i].parent);
        assert_unchanged(t, &before, "a cycle");
    }
    assert_int_equal(t->st.stats.rejected[MSG_ERR_CYCLE], cycles + 8);
    settle(t, &now);
    assert_unchanged(t, &before, "the tick after a cycle");
    dt_free(t);
}

static void thirty_two_ancestors_are_accepted_and_thirty_three_are_too_deep(void **state)
{
    const struct ref *ref = *state;
    struct dt *t = dt_new(NULL);
    double now = 0;
    build(t, ref, "snap", &now);
    assert_int_equal(tree_depth(obj(t, "chain/32")), MSG_DEPTH_MAX); /* the reference's chain */
    set_pose(t, now, "new/32", "chain/31", quat_identity(), (vec3){1, 2, 3}, NULL);
    assert_int_equal(tree_depth(obj(t, "new/32")), MSG_DEPTH_MAX);
    chain(t, now, "s", 3); /* s/1 with a chain of two below it: height 2 */
    settle(t, &now);
    static struct snapshot before;
    take(t, &before);
    uint32_t count = store_count(&t->st.store);

    /* a new object with 33 ancestors is refused and not created */
    expect_error(t, now, MSG_ERR_TOO_DEEP,
                 "{\"op\":\"set\",\"name\":\"new/33\",\"parent\":\"chain/32\",\"q\":[1,0,0,0]}");
    assert_null(store_find(&t->st.store, "new/33", 6));
    assert_int_equal(store_count(&t->st.store), count);
    /* an existing root, alone, likewise */
    expect_error(t, now, MSG_ERR_TOO_DEEP,
                 "{\"op\":\"set\",\"name\":\"roots/0\",\"parent\":\"chain/32\",\"p\":[1,1,1]}");
    assert_unchanged(t, &before, "too_deep");
    /* a subtree of height 2 under an object with 30 ancestors: s/3 would have 33 */
    expect_error(t, now, MSG_ERR_TOO_DEEP, "{\"op\":\"set\",\"name\":\"s/1\",\"parent\":\"%s\"}",
                 "chain/30");
    assert_unchanged(t, &before, "too_deep");
    /* ...and under one with 29, s/3 has exactly 32 */
    set_parent(t, now, "s/1", "chain/29");
    assert_int_equal(tree_depth(obj(t, "s/3")), MSG_DEPTH_MAX);
    set_parent(t, now, "s/1", "");

    /* the chain's own subtree: chain/01 (height 31) under a root keeps chain/32 at 32, under
     * an object with one ancestor it would push chain/32 to 33 */
    set_parent(t, now, "chain/01", "roots/0");
    assert_int_equal(tree_depth(obj(t, "chain/32")), MSG_DEPTH_MAX);
    set_pose(t, now, "r/1", "roots/1", quat_identity(), (vec3){0, 0, 1}, NULL);
    settle(t, &now);
    take(t, &before);
    expect_error(t, now, MSG_ERR_TOO_DEEP,
                 "{\"op\":\"set\",\"name\":\"chain/01\",\"parent\":\"r/1\",\"q\":[0,0,1,0]}");
    assert_unchanged(t, &before, "too_deep");
    settle(t, &now);
    assert_unchanged(t, &before, "the tick after too_deep");
    assert_int_equal(t->st.stats.rejected[MSG_ERR_TOO_DEEP], 4);
    dt_free(t);
}

static void an_unknown_parent_is_unknown_name_and_creates_nothing(void **state)
{
    const struct ref *ref = *state;
    struct dt *t = dt_new(NULL);
    double now = 0;
    build(t, ref, "snap", &now);
    static struct snapshot before;
    take(t, &before);
    expect_error(t, now, MSG_ERR_UNKNOWN_NAME,
                 "{\"op\":\"set\",\"name\":\"n/1\",\"parent\":\"ghost\",\"q\":[1,0,0,0]}");
    assert_null(store_find(&t->st.store, "n/1", 3));
    /* a new object naming itself: no such object yet */
    expect_error(t, now, MSG_ERR_UNKNOWN_NAME,
                 "{\"op\":\"set\",\"name\":\"n/2\",\"parent\":\"n/2\",\"p\":[0,0,0]}");
    assert_null(store_find(&t->st.store, "n/2", 3));
    /* an existing object keeps its parent and its pose */
    expect_error(t, now, MSG_ERR_UNKNOWN_NAME,
                 "{\"op\":\"set\",\"name\":\"t1/05\",\"parent\":\"ghost\",\"q\":[0,1,0,0]}");
    assert_unchanged(t, &before, "an unknown parent");
    settle(t, &now);
    assert_unchanged(t, &before, "the tick after an unknown parent");
    dt_free(t);
}

/* A flat world has no tree node, so tree_compose skips the CHANGED list; the first parent gives
 * two nodes, after which the frame cache of a child is composed as before. */
static void a_flat_world_is_not_walked_and_its_first_tree_is_composed(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    double now = 0;
    quat turn = quat_from_axis_angle((vec3){0, 0, 1}, 0.5);
    set_pose(t, now, "flat/a", NULL, turn, (vec3){1, 0, 0}, "snap");
    set_pose(t, now, "flat/b", NULL, quat_identity(), (vec3){0, 2, 0}, "snap");
    settle(t, &now);
    assert_int_equal(t->st.store.tree_nodes, 0);
    assert_int_equal(tree_compose(&t->st.store, &t->st.tree_work, t->st.tick), 0);
    struct store_object *b = store_find(&t->st.store, "flat/b", 6);
    assert_non_null(b);
    assert_true(tree_frame_p(b).y == 2 && tree_frame_q(b).w == 1); /* the local pose */

    set_parent(t, now, "flat/b", "flat/a"); /* b keeps its world pose, under a */
    settle(t, &now);
    assert_int_equal(t->st.store.tree_nodes, 2);
    quat q;
    vec3 p;
    tree_world_pose(b, &q, &p);
    assert_true(fabs(p.x) < 1e-12 && fabs(p.y - 2) < 1e-12 && fabs(q.w - 1) < 1e-12);
    set_pose(t, now, "flat/a", NULL, quat_identity(), (vec3){1, 0, 0}, NULL); /* a turns back */
    settle(t, &now);
    tree_world_pose(b, &q, &p);
    vec3 fp = tree_frame_p(b);
    quat fq = tree_frame_q(b);
    assert_true(fabs(fp.x - p.x) < 1e-12 && fabs(fp.y - p.y) < 1e-12 && fabs(fq.w - q.w) < 1e-12);
    /* b turned back with a by 0.5 rad about z around a's origin (1, 0, 0) */
    double c = cos(0.5), sn = sin(0.5);
    assert_true(fabs(p.x - (1 - c + 2 * sn)) < 1e-12 && fabs(p.y - (sn + 2 * c)) < 1e-12);
    assert_true(fabs(q.w - cos(0.25)) < 1e-12 && fabs(q.z + sin(0.25)) < 1e-12);
    dt_free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_flat_world_is_not_walked_and_its_first_tree_is_composed),
        cmocka_unit_test(in_snap_mode_world_poses_get_the_frame_cache_and_lookup_match_scipy),
        cmocka_unit_test(in_follow_mode_world_poses_get_the_frame_cache_and_lookup_match_scipy),
        cmocka_unit_test(in_interp_mode_world_poses_get_the_frame_cache_and_lookup_match_scipy),
        cmocka_unit_test(in_interp_mode_world_poses_and_velocities_in_motion_match_scipy),
        cmocka_unit_test(in_snap_mode_a_moved_or_detached_subtree_keeps_its_world_poses),
        cmocka_unit_test(in_follow_mode_a_moved_or_detached_subtree_keeps_its_world_poses),
        cmocka_unit_test(in_interp_mode_a_moved_or_detached_subtree_keeps_its_world_poses),
        cmocka_unit_test(a_subtree_moved_back_and_forth_500_times_does_not_drift),
        cmocka_unit_test(in_follow_mode_a_subtree_moved_in_motion_keeps_its_world_poses),
        cmocka_unit_test(in_interp_mode_a_subtree_moved_in_motion_keeps_its_world_poses),
        cmocka_unit_test(a_move_undone_by_a_refused_sample_leaves_the_subtree_where_it_was),
        cmocka_unit_test(deleting_an_inner_node_makes_its_children_roots_in_the_same_frame),
        cmocka_unit_test(cycles_of_one_two_five_and_thirty_three_are_refused_and_change_nothing),
        cmocka_unit_test(thirty_two_ancestors_are_accepted_and_thirty_three_are_too_deep),
        cmocka_unit_test(an_unknown_parent_is_unknown_name_and_creates_nothing),
    };
    return cmocka_run_group_tests(tests, load_reference, free_reference);
}
