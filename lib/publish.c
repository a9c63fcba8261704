/* lib/publish.c: orient_set, orient_rotate, orient_delete and batches: updates checked here
 * (the same rules as the daemon's: proto/msg.h) and sent fire and forget, or acknowledged. */
#include "client.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- Building an update ---------------------------------------------------------------- */

/* The public ranges of the smoothing settings are the codec's. */
_Static_assert(ORIENT_TAU_MS_MAX == MSG_TAU_MS_MAX, "ORIENT_TAU_MS_MAX and MSG_TAU_MS_MAX differ");
_Static_assert(ORIENT_DELAY_MS_MAX == MSG_DELAY_MS_MAX,
               "ORIENT_DELAY_MS_MAX and MSG_DELAY_MS_MAX differ");

static bool finite_all(const double *v, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(v[i]))
            return false;
    }
    return true;
}

static int put_name(char *dst, size_t *len, const char *name)
{
    size_t n = strnlen(name, MSG_NAME_MAX + 1);
    if (!msg_name_valid(name, n))
        return ORIENT_EBAD_NAME;
    memcpy(dst, name, n);
    dst[n] = '\0';
    *len = n;
    return 0;
}

/* q (4 numbers, w first) as the update's orientation; the daemon normalizes it. */
static int put_quat(struct msg_update *m, const double q[4])
{
    if (!finite_all(q, 4))
        return ORIENT_ENON_FINITE;
    quat v = {q[0], q[1], q[2], q[3]};
    if (quat_norm(v) < MSG_ZERO_NORM)
        return ORIENT_EZERO_QUATERNION;
    m->form = MSG_ORIENT_Q;
    m->q = v;
    return 0;
}

static int put_vec(struct msg_update *m, const double v[3])
{
    if (!finite_all(v, 3))
        return ORIENT_ENON_FINITE;
    m->has_p = true;
    m->p = (vec3){v[0], v[1], v[2]};
    return 0;
}

/* One of the object's own smoothing settings, with its flag: VALUE (ms in 0..max), DAEMON (null)
 * or, where auto_ok, AUTO; without its flag KEEP (absent). */
static int put_setting(bool given, enum orient_setting kind, double ms, double max, bool auto_ok,
                       enum msg_setting *out, double *out_ms)
{
    if (!given)
        return 0;
    switch (kind) {
    case ORIENT_SETTING_VALUE:
        if (!isfinite(ms))
            return ORIENT_ENON_FINITE;
        if (!(ms >= 0 && ms <= max))
            return ORIENT_EBAD_VALUE;
        *out = MSG_SETTING_VALUE;
        *out_ms = ms + 0.0; /* -0 is sent as 0 */
        return 0;
    case ORIENT_SETTING_DAEMON:
        *out = MSG_SETTING_DAEMON;
        return 0;
    case ORIENT_SETTING_AUTO:
        if (!auto_ok)
            break;
        *out = MSG_SETTING_AUTO;
        return 0;
    }
    return ORIENT_EINVAL;
}

/* The options every update may carry. */
static int put_options(struct msg_update *m, const struct orient_update *u)
{
    if (!u)
        return 0;
    if ((u->flags & ORIENT_UPDATE_T) && !isfinite(u->t))
        return ORIENT_ENON_FINITE;
    if ((unsigned)u->mode > ORIENT_MODE_INTERP)
        return ORIENT_EINVAL;
    struct msg_smoothing *s = &m->smoothing;
    int rc = put_setting(u->flags & ORIENT_UPDATE_TAU, u->tau, u->tau_ms, ORIENT_TAU_MS_MAX, false,
                         &s->tau, &s->tau_ms);
    if (rc == 0)
        rc = put_setting(u->flags & ORIENT_UPDATE_DELAY, u->delay, u->delay_ms, ORIENT_DELAY_MS_MAX,
                         true, &s->delay, &s->delay_ms);
    if (rc != 0)
        return rc;
    m->has_seq = (u->flags & ORIENT_UPDATE_SEQ) != 0;
    m->seq = u->seq;
    m->has_t = (u->flags & ORIENT_UPDATE_T) != 0;
    m->t = u->t;
    m->teleport = (u->flags & ORIENT_UPDATE_TELEPORT) != 0;
    m->mode = (enum msg_mode)u->mode; /* the same order: DEFAULT, SNAP, FOLLOW, INTERP */
    return 0;
}

static int build_set(struct msg_update *m, const char *name, const orient_pose *pose,
                     const struct orient_update *u)
{
    memset(m, 0, sizeof *m);
    m->op = MSG_OP_SET;
    m->q = quat_identity();
    if (!name || !pose)
        return ORIENT_EINVAL;
    int rc = put_name(m->name, &m->name_len, name);
    if (rc == 0 && !(pose->flags & ORIENT_POSE_NO_Q))
        rc = put_quat(m, pose->q);
    if (rc == 0 && (pose->flags & ORIENT_POSE_P))
        rc = put_vec(m, pose->p);
    if (rc == 0 && (pose->flags & ORIENT_POSE_PARENT)) {
        m->parent = pose->parent ? MSG_PARENT_NAME : MSG_PARENT_NONE;
        if (pose->parent)
            rc = put_name(m->parent_name, &m->parent_len, pose->parent);
    }
    if (rc == 0 && m->form == MSG_ORIENT_NONE && !m->has_p && m->parent == MSG_PARENT_KEEP)
        rc = ORIENT_EMISSING_FIELD; /* nothing to set */
    return rc == 0 ? put_options(m, u) : rc;
}

static int build_rotate(struct msg_update *m, const char *name, const double dq[4],
                        const struct orient_update *u)
{
    memset(m, 0, sizeof *m);
    m->op = MSG_OP_ROTATE;
    m->q = quat_identity();
    if (!name)
        return ORIENT_EINVAL;
    int rc = put_name(m->name, &m->name_len, name);
    if (rc == 0 && dq)
        rc = put_quat(m, dq);
    if (rc == 0 && u && (u->flags & ORIENT_UPDATE_DP))
        rc = put_vec(m, u->dp);
    if (rc == 0 && !dq && !m->has_p)
        rc = ORIENT_EMISSING_FIELD;
    if (rc == 0 && u && (u->flags & ORIENT_UPDATE_LOCAL))
        m->space = MSG_SPACE_LOCAL;
    return rc == 0 ? put_options(m, u) : rc;
}

/* ---- Sending one ----------------------------------------------------------------------- */

static int ack_result(orient_client *c, enum conn_result r, const struct msg_reply *rep)
{
    int rc = client_result(c, r, rep, MSG_REPLY_ACK);
    if (rc == 0 && rep->has_applied && rep->failures > 0)
        rc = ORIENT_EPROTO; /* the failures' codes came in "failed" (see batch_send) */
    return rc;
}

static int send_update(orient_client *c, const struct msg_update *m, bool ack)
{
    struct msg_request req = {.op = m->op, .u = *m, .ack = ack};
    if (!ack)
        return conn_send_only(&c->conn, &req);
    struct msg_reply rep;
    client_wait_idle(c);
    return ack_result(c, conn_call(&c->conn, &req, NULL, 0, NULL, &rep), &rep);
}

static int batch_add(orient_client *c, const struct msg_update *m);

static int publish(orient_client *c, int rc, const struct msg_update *m,
                   const struct orient_update *u)
{
    if (rc != 0)
        return rc;
    if (c->batch.open)
        return batch_add(c, m);
    return send_update(c, m, u && (u->flags & ORIENT_UPDATE_ACK));
}

ORIENT_EXTERN int orient_set(orient_client *c, const char *name, const orient_pose *pose,
                             const struct orient_update *u)
{
    struct msg_update m;
    return publish(c, build_set(&m, name, pose, u), &m, u);
}

ORIENT_EXTERN int orient_rotate(orient_client *c, const char *name, const double dq[4],
                                const struct orient_update *u)
{
    struct msg_update m;
    return publish(c, build_rotate(&m, name, dq, u), &m, u);
}

ORIENT_EXTERN int orient_delete(orient_client *c, const char *name)
{
    struct msg_update m = {.op = MSG_OP_DELETE};
    if (!name)
        return ORIENT_EINVAL;
    int rc = put_name(m.name, &m.name_len, name);
    if (rc != 0 || c->batch.open)
        return rc != 0 ? rc : batch_add(c, &m);
    struct msg_request req = {.op = MSG_OP_DELETE, .u = m};
    return conn_send_only(&c->conn, &req); /* its ack comes back and is dropped */
}

/* ---- Batches --------------------------------------------------------------------------- */

struct batch_ack {
    orient_client *c;
    int first;
};

static void on_failure(void *ctx, uint32_t index, enum msg_err code)
{
    struct batch_ack *k = ctx;
    (void)index;
    if (k->first == 0)
        k->first = client_err(code);
}

/* Sends the items collected as one datagram. */
static int batch_send(orient_client *c)
{
    struct client_batch *b = &c->batch;
    struct msg_request req = {.op = MSG_OP_BATCH, .items = b->items, .n_items = b->n};
    if (b->n == 0)
        return 0;
    b->sent += b->n;
    b->n = 0;
    b->bytes = 0;
    if (!(b->flags & ORIENT_UPDATE_ACK))
        return conn_send_only(&c->conn, &req);
    char reply[MSG_DATAGRAM_MAX];
    size_t len = 0;
    struct msg_reply rep;
    client_wait_idle(c);
    req.ack = true;
    int rc = client_result(c, conn_call(&c->conn, &req, reply, sizeof reply, &len, &rep), &rep,
                           MSG_REPLY_ACK);
    if (rc == 0 && rep.failures > 0) {
        struct batch_ack k = {.c = c};
        struct msg_reply_handlers h = {.ctx = &k, .failure = on_failure};
        (void)msg_parse_reply(reply, len, &rep, &h, NULL);
        rc = k.first ? k.first : ORIENT_EPROTO;
    }
    return rc;
}

static int batch_add(orient_client *c, const struct msg_update *m)
{
    struct client_batch *b = &c->batch;
    struct msg_request one = {.op = m->op, .u = *m};
    size_t n = msg_encode_request(c->scratch, sizeof c->scratch, &one);
    if (n == 0 || n + CLIENT_BATCH_OVERHEAD > c->batch_bytes)
        return ORIENT_EMSGSIZE;
    if (b->n == MSG_BATCH_MAX || b->bytes + n + 1 + CLIENT_BATCH_OVERHEAD > c->batch_bytes) {
        int rc = batch_send(c);
        if (rc != 0 && b->first_error == 0)
            b->first_error = rc;
    }
    if (b->n == b->cap) {
        size_t cap = b->cap ? b->cap * 2 : 64;
        struct msg_update *items = realloc(b->items, cap * sizeof *items);
        if (!items)
            return ORIENT_ENOMEM;
        b->items = items;
        b->cap = cap;
    }
    b->items[b->n++] = *m;
    b->bytes += n + 1;
    return 0;
}

ORIENT_EXTERN int orient_batch_begin(orient_client *c, unsigned flags)
{
    struct client_batch *b = &c->batch;
    if (b->open)
        return ORIENT_EALREADY;
    b->open = true;
    b->flags = flags & ORIENT_UPDATE_ACK;
    b->n = b->bytes = b->sent = 0;
    b->first_error = 0;
    return 0;
}

ORIENT_EXTERN int orient_batch_end(orient_client *c)
{
    struct client_batch *b = &c->batch;
    if (!b->open)
        return ORIENT_EINVAL;
    int rc = batch_send(c);
    b->open = false;
    if (b->first_error)
        rc = b->first_error;
    if (rc != 0)
        return rc;
    return b->sent > INT32_MAX ? INT32_MAX : (int)b->sent;
}
