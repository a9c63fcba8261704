/* tests/lib/installed/consumer.c: a program outside the source tree, built only with
 * `cc consumer.c $(pkg-config --cflags --libs liborient)` against an installed prefix
 * (test_installed.py): it publishes a pose with its own smoothing, subscribes, and reads the pose
 * back from the world and from the daemon, the smoothing too. Prints "ok" and exits 0, or says what
 * failed and exits 1. */
#include <math.h>
#include <orient/orient.h>
#include <orient/orient_uv.h> /* found too: the libuv integration's header */
#include <orient/quat.h>
#include <stdio.h>

static int fail(const char *what, int rc)
{
    fprintf(stderr, "consumer: %s: %s\n", what, orient_strerror(rc));
    return 1;
}

int main(int argc, char **argv)
{
    int err = 0, rc;
    orient_client *c = orient_open("127.0.0.1", argc > 1 ? argv[1] : NULL, NULL, &err);
    if (!c)
        return fail("open", err);
    quat q = quat_from_axis_angle((vec3){0, 0, 1}, 1.0); /* <orient/quat.h> links too */
    orient_pose p = {.q = {q.w, q.x, q.y, q.z}, .p = {1, 2, 3}, .flags = ORIENT_POSE_P};
    struct orient_update u = {.flags = ORIENT_UPDATE_ACK | ORIENT_UPDATE_TELEPORT |
                                       ORIENT_UPDATE_TAU | ORIENT_UPDATE_DELAY,
                              .mode = ORIENT_MODE_SNAP,
                              .tau_ms = 250,
                              .delay = ORIENT_SETTING_AUTO};
    if ((rc = orient_set(c, "installed/thing", &p, &u)) != 0)
        return fail("set", rc);
    if ((rc = orient_subscribe(c, (const char *const[]){"installed/*"}, 1, 0)) != 0)
        return fail("subscribe", rc);
    const orient_pose *seen = NULL;
    for (int i = 0; i < 100 && !seen; i++) {
        if ((rc = orient_poll(c, 50)) < 0)
            return fail("poll", rc);
        seen = orient_find(c, "installed/thing");
    }
    if (!seen || fabs(seen->p[2] - 3) > 1e-9 || fabs(seen->q[3] - q.z) > 1e-9)
        return fail("the world's pose", ORIENT_EPROTO);
    orient_pose back;
    if ((rc = orient_get(c, "installed/thing", &back)) != 0)
        return fail("get", rc);
    if (fabs(back.p[1] - 2) > 1e-9)
        return fail("get's pose", ORIENT_EPROTO);
    orient_object_info info;
    if ((rc = orient_get_info(c, "installed/thing", &info)) != 0)
        return fail("get_info", rc);
    if (info.tau_ms != 250 || !info.delay_auto || info.mode != ORIENT_MODE_SNAP)
        return fail("get_info's smoothing", ORIENT_EPROTO);
    printf("ok %s\n", orient_version());
    orient_close(c);
    return 0;
}
