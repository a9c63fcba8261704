/* client/cmd_update.c: the commands that change poses: set and rotate (one update of the
 * orientation, the position or the parent, acknowledged) and spin (a steady rotation at a fixed
 * rate, a source for demos and tests). */
#include <stdio.h>
#include <string.h>

#include "cmd.h"
#include "conn.h"
#include "output.h"
#include "report.h"

/* The end of a command that waited for one reply: the exit status, with the message. */
/* Fills the tree move of an update: --parent NAME (a valid name: cli_parse checked it),
 * --detach, or neither (the parent stays). */
static void build_parent(const struct cli_args *a, struct msg_update *u)
{
    if (a->detach) {
        u->parent = MSG_PARENT_NONE;
    } else if (a->parent) {
        size_t n = strlen(a->parent);
        u->parent = MSG_PARENT_NAME;
        memcpy(u->parent_name, a->parent, n + 1);
        u->parent_len = n;
    }
}

/* Fills a set/rotate request from the command line; CLI_EUSAGE (message printed) if the
 * orientation cannot be sent. Without one (cli_parse allows that only with a position, a
 * translation or a move in the tree) the request carries none and the orientation stays. */
static int build_update(const struct cli_args *a, enum msg_op op, struct msg_request *req)
{
    char err[ARGS_ERR_MAX];
    memset(req, 0, sizeof *req);
    req->op = op;
    size_t n = strlen(a->pos[0]); /* a valid name: cli_parse checked it */
    memcpy(req->u.name, a->pos[0], n + 1);
    req->u.name_len = n;
    req->u.q = quat_identity();
    if (a->orient.form != ARGS_ORIENT_NONE) {
        if (!args_orient_to_quat(&a->orient, &req->u.q, err, sizeof err))
            return cli_usage_error(a, "%s", err);
        req->u.form = MSG_ORIENT_Q;
    }
    req->u.has_p = a->has_p;
    req->u.p = a->p;
    build_parent(a, &req->u);
    req->u.has_seq = a->has_seq;
    req->u.seq = a->seq;
    req->ack = true;
    req->u.teleport = a->teleport;
    req->u.mode = a->mode;
    req->u.smoothing = a->smoothing;
    req->u.space = a->local ? MSG_SPACE_LOCAL : MSG_SPACE_WORLD;
    return CLI_OK;
}

/* " tau_ms 250", " delay_ms auto", " tau_ms default": one setting an update carried. */
static void log_setting(const char *key, enum msg_setting kind, double ms)
{
    char num[OUT_NUM_MAX];
    const char *text = kind == MSG_SETTING_AUTO ? "auto" : "default";
    if (kind == MSG_SETTING_KEEP)
        return;
    if (kind == MSG_SETTING_VALUE) {
        out_num(num, ms);
        text = num;
    }
    fprintf(stderr, " %s %s", key, text);
}

/* -v's confirmation: "orientctl: set NAME q W X Y Z p X Y Z parent P tau_ms T delay_ms D:
 * acknowledged", with only the parts the update carried ("dp" for a rotate's translation,
 * "(local)" for --local). */
static void log_update(const struct msg_request *req)
{
    const struct msg_update *u = &req->u;
    bool rotate = req->op == MSG_OP_ROTATE;
    fprintf(stderr, "orientctl: %s %s", msg_op_name(req->op), u->name);
    if (u->form != MSG_ORIENT_NONE) {
        fputs(" q ", stderr);
        out_quat(stderr, u->q, 0);
    }
    if (u->has_p) {
        double v[3] = {u->p.x, u->p.y, u->p.z};
        fputs(rotate ? " dp " : " p ", stderr);
        out_nums(stderr, v, 3, 0);
    }
    if (u->parent == MSG_PARENT_NAME)
        fprintf(stderr, " parent %s", u->parent_name);
    else if (u->parent == MSG_PARENT_NONE)
        fputs(" detached", stderr);
    log_setting("tau_ms", u->smoothing.tau, u->smoothing.tau_ms);
    log_setting("delay_ms", u->smoothing.delay, u->smoothing.delay_ms);
    fprintf(stderr, "%s: acknowledged\n", rotate && u->space == MSG_SPACE_LOCAL ? " (local)" : "");
}

static int run_update(const struct cli_args *a, enum msg_op op)
{
    struct msg_request req;
    int rc = build_update(a, op, &req);
    if (rc != CLI_OK)
        return rc;
    struct conn c;
    if ((rc = cli_connect(a, &c)) != CLI_OK) {
        conn_close(&c);
        return rc;
    }
    char reply[CONN_DATAGRAM_MAX];
    size_t len = 0;
    struct msg_reply rep;
    enum conn_result r = conn_call(&c, &req, reply, sizeof reply, &len, &rep);
    rc = report_ack(&c, r, &rep, msg_op_name(op));
    if (rc == CLI_OK && a->json)
        out_raw_line(stdout, reply, len);
    if (rc == CLI_OK && a->verbose)
        log_update(&req);
    conn_close(&c);
    return rc;
}

int cmd_set(const struct cli_args *args)
{
    return run_update(args, MSG_OP_SET);
}

int cmd_rotate(const struct cli_args *args)
{
    return run_update(args, MSG_OP_ROTATE);
}

/* ---- spin ------------------------------------------------------------------------------ */

/* A spin in progress: a one-shot timer per update, aimed at absolute times so the rate does
 * not drift with libuv's millisecond timer resolution. */
struct spin {
    struct conn *c;
    const struct cli_args *a;
    struct msg_request req;
    uv_timer_t timer;
    uv_signal_t sigint, sigterm;
    uint64_t start_ns;
    uint64_t sent;
    int status;
    bool done;
};

static void spin_stop(struct spin *s, int status)
{
    if (s->done)
        return;
    s->done = true;
    s->status = status;
    uv_timer_stop(&s->timer);
    uv_signal_stop(&s->sigint);
    uv_signal_stop(&s->sigterm);
    uv_udp_recv_stop(&s->c->udp);
}

/* The update for time t seconds after the start: angle = dps * t about the axis. */
static void spin_fill(struct spin *s, double t)
{
    double angle = args_deg_to_rad(s->a->dps * t);
    s->req.u.q = quat_from_axis_angle(s->a->axis, angle);
    s->req.u.has_t = true;
    s->req.u.t = t;
    s->req.u.has_seq = true;
    s->req.u.seq = (uint32_t)s->sent + 1;
}

static void spin_tick(uv_timer_t *t);

static void spin_log(const struct spin *s)
{
    if (!s->a->verbose)
        return;
    fprintf(stderr, "orientctl: spin %s seq %u t %.6f q ", s->req.u.name, (unsigned)s->req.u.seq,
            s->req.u.t);
    out_quat(stderr, s->req.u.q, 0);
    fputc('\n', stderr);
}

static void spin_schedule(struct spin *s)
{
    double hz = s->a->hz > 0 ? s->a->hz : CLI_SPIN_DEFAULT_HZ;
    uint64_t due_ns = s->start_ns + (uint64_t)((double)s->sent * 1e9 / hz);
    uint64_t now = uv_hrtime();
    uint64_t wait_ms = due_ns > now ? (due_ns - now + 999999) / 1000000 : 0;
    uv_timer_start(&s->timer, spin_tick, wait_ms, 0);
}

static void spin_send(struct spin *s)
{
    double t = (double)(uv_hrtime() - s->start_ns) / 1e9;
    if (s->a->duration > 0 && t >= s->a->duration) {
        spin_stop(s, CLI_OK);
        return;
    }
    spin_fill(s, t);
    int rc = conn_send_only(s->c, &s->req);
    if (rc == UV_EAGAIN) { /* the socket buffer is full: skip this one, like a lost datagram */
        if (s->a->verbose)
            fprintf(stderr, "orientctl: spin: socket buffer full, update %u skipped\n",
                    (unsigned)s->req.u.seq);
        s->sent++;
        spin_schedule(s);
        return;
    }
    if (rc != 0) {
        fprintf(stderr, "orientctl: spin: send failed: %s\n", uv_strerror(rc));
        spin_stop(s, CLI_ENOREPLY);
        return;
    }
    spin_log(s);
    s->sent++;
    spin_schedule(s);
}

static void spin_tick(uv_timer_t *t)
{
    spin_send(t->data);
}

static void spin_on_signal(uv_signal_t *sig, int signum)
{
    (void)signum;
    spin_stop(sig->data, CLI_OK);
}

/* Errors the daemon sends back while spinning (a bad name, rate_limited, stale) end it. */
static void spin_on_datagram(struct conn *c, const char *buf, size_t len,
                             const struct msg_reply *rep, void *ctx)
{
    struct spin *s = ctx;
    (void)c, (void)buf, (void)len;
    if (rep->op == MSG_REPLY_ERROR) {
        report_error(rep);
        spin_stop(s, CLI_EDAEMON);
    }
}

/* The first update asks for an ack, so a missing daemon or a bad name is noticed at once. */
static void spin_on_first_ack(struct conn *c, enum conn_result r, const char *buf, size_t len,
                              const struct msg_reply *rep, void *ctx)
{
    struct spin *s = ctx;
    (void)buf, (void)len;
    int rc = report_ack(c, r, rep, "spin");
    if (rc != CLI_OK) {
        spin_stop(s, rc);
        return;
    }
    s->req.ack = false;
    s->req.id.len = 0; /* fire-and-forget from here on: no reply traffic */
    s->req.id.text[0] = '\0';
    spin_schedule(s);
}

static int spin_start(struct spin *s)
{
    struct conn *c = s->c;
    uv_timer_init(&c->loop, &s->timer);
    uv_signal_init(&c->loop, &s->sigint);
    uv_signal_init(&c->loop, &s->sigterm);
    s->timer.data = s->sigint.data = s->sigterm.data = s;
    uv_signal_start(&s->sigint, spin_on_signal, SIGINT);
    uv_signal_start(&s->sigterm, spin_on_signal, SIGTERM);
    conn_set_datagram_handler(c, spin_on_datagram, s);
    s->start_ns = uv_hrtime();
    spin_fill(s, 0.0);
    s->req.ack = true;
    spin_log(s);
    int rc = conn_start(c, &s->req, spin_on_first_ack, s);
    if (rc != 0) {
        s->c->last_error = rc;
        report_no_reply(c, CONN_FAILED, "spin");
        return CLI_ENOREPLY;
    }
    s->sent = 1;
    return CLI_OK;
}

int cmd_spin(const struct cli_args *args)
{
    struct conn c;
    struct spin s = {.c = &c, .a = args, .status = CLI_OK};
    s.req.op = MSG_OP_SET;
    s.req.u.mode = args->mode;
    size_t n = strlen(args->pos[0]); /* a valid name: cli_parse checked it */
    memcpy(s.req.u.name, args->pos[0], n + 1);
    s.req.u.name_len = n;
    s.req.u.form = MSG_ORIENT_Q;
    int rc = cli_connect(args, &c);
    if (rc != CLI_OK) {
        conn_close(&c);
        return rc;
    }
    if (c.keyed && conn_fetch_cookie(&c) != CONN_REPLY) { /* signed updates need one */
        report_no_reply(&c, CONN_TIMEOUT, "spin");
        conn_close(&c);
        return CLI_ENOREPLY;
    }
    rc = spin_start(&s);
    if (rc == CLI_OK) {
        while (!s.done)
            uv_run(&c.loop, UV_RUN_ONCE);
        rc = s.status;
    }
    if (args->verbose)
        fprintf(stderr, "orientctl: spin sent %llu updates\n", (unsigned long long)s.sent);
    conn_close(&c);
    return rc;
}
