/* lib/query.c: the BLOCKING questions: orient_get, orient_get_info, orient_lookup, orient_ping.
 * Each waits for a request in flight (a renewal) to end, then runs the client's loop until its
 * answer or the timeout; frames that arrive meanwhile are assembled as in orient_poll. */
#include "client.h"

#include <string.h>

static void pose_from(orient_pose *out, quat q, vec3 p)
{
    memset(out, 0, sizeof *out);
    out->q[0] = q.w, out->q[1] = q.x, out->q[2] = q.y, out->q[3] = q.z;
    out->p[0] = p.x, out->p[1] = p.y, out->p[2] = p.z;
    out->flags = ORIENT_POSE_P;
}

static int ask(orient_client *c, const struct msg_request *req, struct msg_reply *rep,
               enum msg_reply_op want)
{
    client_wait_idle(c);
    return client_result(c, conn_call(&c->conn, req, NULL, 0, NULL, rep), rep, want);
}

static int copy_name(char *dst, size_t *len, const char *name)
{
    size_t n = name ? strnlen(name, MSG_NAME_MAX + 1) : 0;
    if (!name)
        return ORIENT_EINVAL;
    if (!msg_name_valid(name, n))
        return ORIENT_EBAD_NAME;
    memcpy(dst, name, n + 1);
    *len = n;
    return 0;
}

/* The get reply of name in *rep; out is checked for NULL. */
static int get_object(orient_client *c, const char *name, const void *out, struct msg_reply *rep)
{
    struct msg_request req = {.op = MSG_OP_GET, .u = {.op = MSG_OP_GET}};
    int rc = copy_name(req.u.name, &req.u.name_len, name);
    if (rc == 0 && !out)
        rc = ORIENT_EINVAL;
    return rc == 0 ? ask(c, &req, rep, MSG_REPLY_OBJECT) : rc;
}

/* orient_get's pose of a get reply: the world pose, the parent (kept in c), the velocities. */
static void world_from(orient_client *c, const struct msg_reply *rep, orient_pose *out)
{
    pose_from(out, rep->world_q, rep->world_p);
    /* The parent's name lives in the client until the next call (orient.h, Memory). */
    memcpy(c->parent, rep->parent, sizeof c->parent);
    out->parent = c->parent[0] ? c->parent : NULL;
    out->omega[0] = rep->omega.x, out->omega[1] = rep->omega.y, out->omega[2] = rep->omega.z;
    out->vel[0] = rep->vel.x, out->vel[1] = rep->vel.y, out->vel[2] = rep->vel.z;
    out->flags |= ORIENT_POSE_PARENT | ORIENT_POSE_VELOCITY;
}

ORIENT_EXTERN int orient_get(orient_client *c, const char *name, orient_pose *out)
{
    struct msg_reply rep;
    int rc = get_object(c, name, out, &rep);
    if (rc == 0)
        world_from(c, &rep, out);
    return rc;
}

static void copy_quat(double out[4], quat q)
{
    out[0] = q.w, out[1] = q.x, out[2] = q.y, out[3] = q.z;
}

static void copy_vec3(double out[3], vec3 v)
{
    out[0] = v.x, out[1] = v.y, out[2] = v.z;
}

ORIENT_EXTERN int orient_get_info(orient_client *c, const char *name, orient_object_info *out)
{
    struct msg_reply rep;
    int rc = get_object(c, name, out, &rep);
    if (rc != 0)
        return rc;
    memset(out, 0, sizeof *out);
    world_from(c, &rep, &out->world);
    copy_quat(out->q, rep.q);
    copy_vec3(out->p, rep.p);
    copy_quat(out->target, rep.target);
    copy_vec3(out->target_p, rep.target_p);
    out->children = rep.children;
    out->age = rep.age;
    out->updates = rep.updates;
    out->mode = (enum orient_mode)rep.mode; /* the same order: DEFAULT, SNAP, FOLLOW, INTERP */
    out->tau_ms = rep.tau_ms;
    out->delay_ms = rep.delay_ms;
    out->delay_auto = rep.delay_auto;
    out->interval_ms = rep.interval_ms;
    out->spread_ms = rep.spread_ms;
    return 0;
}

ORIENT_EXTERN int orient_lookup(orient_client *c, const char *from, const char *to,
                                orient_pose *out)
{
    struct msg_request req = {.op = MSG_OP_LOOKUP};
    struct msg_reply rep;
    int rc = copy_name(req.from, &req.from_len, from);
    if (rc == 0)
        rc = copy_name(req.to, &req.to_len, to);
    if (rc == 0 && !out)
        rc = ORIENT_EINVAL;
    if (rc == 0)
        rc = ask(c, &req, &rep, MSG_REPLY_TRANSFORM);
    if (rc == 0)
        pose_from(out, rep.q, rep.p);
    return rc;
}

ORIENT_EXTERN int orient_ping(orient_client *c, double *rtt_s, double *daemon_t)
{
    struct msg_request req = {.op = MSG_OP_PING};
    struct msg_reply rep;
    int rc = ask(c, &req, &rep, MSG_REPLY_PONG);
    if (rc != 0)
        return rc;
    if (rtt_s)
        *rtt_s = conn_elapsed(&c->conn);
    if (daemon_t)
        *daemon_t = rep.t;
    return 0;
}
