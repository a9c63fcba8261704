/* client/cmd_tf.c: tf: the pose of TO in the frame of FROM (the daemon's lookup, tf2's
 * lookupTransform), printed once as 'key value' lines, or with --follow as one aligned line per
 * lookup, --hz times a second, like tf2_echo.
 *
 * --follow keeps at most one lookup in flight (conn's rule). Lookups are due at absolute times,
 * start + k / hz, so the rate does not drift with libuv's millisecond timers; one still
 * unanswered when the next is due makes the next one skipped, not queued. The first lookup must
 * be answered (a missing daemon is exit 3 at once, as for spin); a later one that times out is
 * reported and the follow goes on, as tf2_echo does through a gap. */
#include <stdio.h>
#include <string.h>

#include "cmd.h"
#include "conn.h"
#include "output.h"
#include "report.h"

/* Width of the key column, as get's. */
#define TF_KEY_WIDTH 16

struct tf {
    const struct cli_args *a;
    struct conn *c;
    struct msg_request req;
    uv_timer_t timer, duration;
    uv_signal_t sigint, sigterm;
    uint64_t start_ns;
    uint64_t due;     /* lookups that came due (sent or skipped) */
    uint64_t printed; /* replies printed */
    int status;
    bool done;
};

static void build_lookup(const struct cli_args *a, struct msg_request *req)
{
    memset(req, 0, sizeof *req);
    req->op = MSG_OP_LOOKUP;
    req->from_len = strlen(a->pos[0]); /* valid names: cli_parse checked both (n_names) */
    memcpy(req->from, a->pos[0], req->from_len + 1);
    req->to_len = strlen(a->pos[1]);
    memcpy(req->to, a->pos[1], req->to_len + 1);
}

static void print_key(const char *key)
{
    printf("%-*s", TF_KEY_WIDTH, key);
}

/* The human form of one reply (cli.c documents it). from and to are valid names (checked by
 * msg_parse_reply), so they print as they are. */
static void print_block(const struct msg_reply *r, const struct cli_args *a)
{
    char num[OUT_NUM_MAX];
    print_key("from");
    printf("%s\n", r->from);
    print_key("to");
    printf("%s\n", r->to);
    print_key("q");
    out_quat(stdout, r->q, 0);
    fputc('\n', stdout);
    print_key("q.axis");
    out_axis_angle(stdout, r->q, a->deg);
    fputc('\n', stdout);
    if (a->show_euler[0]) {
        print_key("q.euler");
        printf("%s ", a->show_euler);
        out_euler(stdout, a->show_euler, r->q, a->deg, 0);
        fputc('\n', stdout);
    }
    print_key("p");
    out_vec3(stdout, r->p, 0);
    fputc('\n', stdout);
    out_num(num, r->t);
    print_key("t");
    printf("%s\n", num);
}

/* --follow's line: T W X Y Z PX PY PZ [A B C], aligned like watch's. */
static void print_line(const struct msg_reply *r, const struct cli_args *a)
{
    char t[OUT_NUM_MAX];
    double q[4] = {r->q.w, r->q.x, r->q.y, r->q.z};
    double p[3] = {r->p.x, r->p.y, r->p.z};
    vec3 e;
    bool euler = a->show_euler[0] && quat_to_euler(a->show_euler, r->q, &e, NULL);
    out_num(t, r->t);
    printf("%-*s ", OUT_NUM_WIDTH, t);
    out_nums_padded(stdout, q, 4, OUT_NUM_WIDTH);
    fputc(' ', stdout);
    if (euler) {
        double k = a->deg ? args_rad_to_deg(1.0) : 1.0;
        double v[3] = {e.x * k, e.y * k, e.z * k};
        out_nums_padded(stdout, p, 3, OUT_NUM_WIDTH);
        fputc(' ', stdout);
        out_nums(stdout, v, 3, OUT_NUM_WIDTH);
    } else {
        out_nums(stdout, p, 3, OUT_NUM_WIDTH);
    }
    fputc('\n', stdout);
}

/* ---- once ------------------------------------------------------------------------------ */

static int tf_once(const struct cli_args *a, struct conn *c, const struct msg_request *req)
{
    char reply[CONN_DATAGRAM_MAX];
    size_t len = 0;
    struct msg_reply rep;
    enum conn_result r = conn_call(c, req, reply, sizeof reply, &len, &rep);
    if (r != CONN_REPLY) {
        report_no_reply(c, r, "lookup");
        return CLI_ENOREPLY;
    }
    if (rep.op != MSG_REPLY_TRANSFORM) {
        report_error(&rep);
        return CLI_EDAEMON;
    }
    if (a->json)
        out_raw_line(stdout, reply, len);
    else
        print_block(&rep, a);
    return CLI_OK;
}

/* ---- --follow -------------------------------------------------------------------------- */

static void tf_stop(struct tf *t, int status)
{
    if (t->done)
        return;
    t->done = true;
    t->status = status;
    uv_timer_stop(&t->timer);
    uv_timer_stop(&t->duration);
    uv_signal_stop(&t->sigint);
    uv_signal_stop(&t->sigterm);
    conn_cancel(t->c);    /* a reply now goes to no one */
    uv_stop(&t->c->loop); /* see session.c's finish: a turn of the loop must not block now */
}

static void tf_tick(uv_timer_t *timer);

static void tf_schedule(struct tf *t)
{
    double hz = t->a->hz > 0 ? t->a->hz : CLI_TF_DEFAULT_HZ;
    uint64_t due_ns = t->start_ns + (uint64_t)((double)t->due * 1e9 / hz);
    uint64_t now = uv_hrtime();
    uint64_t wait_ms = due_ns > now ? (due_ns - now + 999999) / 1000000 : 0;
    uv_timer_start(&t->timer, tf_tick, wait_ms, 0);
}

static void tf_on_reply(struct conn *c, enum conn_result r, const char *buf, size_t len,
                        const struct msg_reply *rep, void *ctx)
{
    struct tf *t = ctx;
    if (t->done)
        return;
    if (r == CONN_TIMEOUT && t->printed > 0) { /* a gap: say so, go on */
        fprintf(stderr, "orientctl: tf: no answer to a lookup within %u ms\n", c->timeout_ms);
        return;
    }
    if (r != CONN_REPLY) {
        report_no_reply(c, r, "lookup");
        tf_stop(t, CLI_ENOREPLY);
        return;
    }
    if (rep->op != MSG_REPLY_TRANSFORM) {
        report_error(rep);
        tf_stop(t, CLI_EDAEMON);
        return;
    }
    if (t->a->json)
        out_raw_line(stdout, buf, len);
    else
        print_line(rep, t->a);
    t->printed++;
    bool gone = fflush(stdout) != 0 || ferror(stdout); /* the reader is gone: end cleanly */
    if (gone || (t->a->count && t->printed >= t->a->count))
        tf_stop(t, CLI_OK);
}

static void tf_tick(uv_timer_t *timer)
{
    struct tf *t = timer->data;
    t->due++;
    if (t->c->pend.active) {
        if (t->a->verbose)
            fprintf(stderr, "orientctl: tf: lookup %llu skipped (the last is unanswered)\n",
                    (unsigned long long)t->due);
    } else {
        int rc = conn_start(t->c, &t->req, tf_on_reply, t);
        if (rc != 0) {
            t->c->last_error = rc;
            report_no_reply(t->c, CONN_FAILED, "lookup");
            tf_stop(t, CLI_ENOREPLY);
            return;
        }
    }
    tf_schedule(t);
}

static void tf_on_duration(uv_timer_t *timer)
{
    tf_stop(timer->data, CLI_OK);
}

static void tf_on_signal(uv_signal_t *sig, int signum)
{
    (void)signum;
    tf_stop(sig->data, CLI_OK);
}

static int tf_follow(struct tf *t)
{
    uv_loop_t *loop = &t->c->loop;
    uv_timer_init(loop, &t->timer);
    uv_timer_init(loop, &t->duration);
    uv_signal_init(loop, &t->sigint);
    uv_signal_init(loop, &t->sigterm);
    t->timer.data = t->duration.data = t->sigint.data = t->sigterm.data = t;
    uv_signal_start(&t->sigint, tf_on_signal, SIGINT);
    uv_signal_start(&t->sigterm, tf_on_signal, SIGTERM);
    if (t->a->duration > 0)
        uv_timer_start(&t->duration, tf_on_duration, (uint64_t)(t->a->duration * 1e3 + 0.5), 0);
    t->start_ns = uv_hrtime();
    tf_schedule(t);
    while (!t->done)
        uv_run(loop, UV_RUN_ONCE);
    if (t->a->verbose)
        fprintf(stderr, "orientctl: tf printed %llu of %llu lookups\n",
                (unsigned long long)t->printed, (unsigned long long)t->due);
    return t->status;
}

int cmd_tf(const struct cli_args *args)
{
    struct conn c;
    struct tf t = {.a = args, .c = &c, .status = CLI_OK};
    build_lookup(args, &t.req);
    int rc = cli_connect(args, &c);
    if (rc == CLI_OK)
        rc = args->follow ? tf_follow(&t) : tf_once(args, &c, &t.req);
    conn_close(&c);
    return rc;
}
