/* client/cmd_replay.c: replay: sends the updates of a recording (cmd_tap.c's record) to a
 * daemon again, with the timing of their arrival, scaled by --speed, once or --loop.
 *
 * Each entry becomes a set of the target it made (a rotate's composition: the tap gives the
 * result, so a replay never depends on the state it finds) with the object's mode and its own
 * smoothing settings (tau_ms, delay_ms: those the entry gives, and null, the daemon's, for
 * those it does not, so that the object never keeps one the recording had dropped), or a
 * delete. What the receiving daemon needs to accept and place the samples is rewritten
 * consistently:
 *   - seq: an entry that carried one is sent with 1, 2, 3, ... per object over the whole
 *     replay, loops included (the replay is a new sender; its own sequence always advances);
 *   - t: an entry that carried one is sent with its sample time on the recording daemon's
 *     clock ("at": the mapping interp used) relative to the first entry's, divided by the
 *     speed, plus one loop period per loop; so interp spaces the samples as it did, even when
 *     they came from several senders with different clocks.
 * The first update asks for an ack (a missing daemon is exit 3); so does the last of a replay
 * without --loop, so the command ends once the daemon has applied everything. Errors the
 * daemon sends back are printed (the first REPLAY_ERRORS_SHOWN) and make the exit status 1.
 *
 * The recording is read whole before the first update is sent: a malformed line is an error
 * naming it, never half a replay. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cJSON.h>

#include "cmd.h"
#include "report.h"

/* The format version this orientctl reads (the header's "orientd_record"). */
#define REPLAY_FORMAT 1
/* Errors printed; the rest are counted. */
#define REPLAY_ERRORS_SHOWN 10
/* Updates sent early when due within this (ns): libuv's timers have millisecond resolution. */
#define REPLAY_EARLY_NS 500000
/* Updates sent per turn of the loop at most: one that falls behind (a fast recording at a high
 * --speed) still lets Ctrl-C, SIGTERM and --duration through. */
#define REPLAY_BURST_MAX 1000
/* The longest recording replay takes (s, from first to last arrival): beyond it the times are
 * absurd (a hostile or damaged file), and the timer arithmetic would overflow. */
#define REPLAY_SPAN_MAX 1e9

struct replay_item {
    double due;   /* seconds after the first entry, at speed 1 */
    double at;    /* the sample time on the recording daemon's clock */
    uint32_t obj; /* index of the name in the replay's objects, for its seq */
    struct msg_update u;
};

struct replay {
    const struct cli_args *a;
    struct conn *c;
    struct replay_item *items;
    size_t n, cap;
    uint32_t *seq; /* per object: the last seq sent */
    uint32_t n_objects;
    double period;   /* one loop at speed 1: the span and one mean interval (s) */
    double t_period; /* what t advances by per loop: at least period, and past the last at */
    size_t next;     /* the next item to send */
    uint64_t loop;   /* loops completed */
    uint64_t base_ns;
    uint64_t sent, errors;
    uv_timer_t timer, duration;
    uv_signal_t sigint, sigterm;
    int status;
    bool done;
};

/* ---- Reading the recording ------------------------------------------------------------- */

static int bad_line(const char *path, size_t line, const char *what)
{
    fprintf(stderr, "orientctl: replay: %s line %zu: %s\n", path, line, what);
    return CLI_EUSAGE;
}

static int check_header(const char *path, const char *text)
{
    cJSON *h = cJSON_Parse(text);
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(h, "orientd_record");
    int rc = CLI_OK;
    if (!cJSON_IsNumber(v))
        rc = bad_line(path, 1, "not an orientd recording (no \"orientd_record\" header)");
    else if (v->valuedouble != REPLAY_FORMAT)
        rc = bad_line(path, 1, "a recording format this orientctl does not read (it reads 1)");
    cJSON_Delete(h);
    return rc;
}

/* --rename: the first FROM that prefixes name[len] is replaced by its TO; false if the result
 * is not a valid name. */
static bool rename_name(const struct cli_args *a, char *name, size_t *len)
{
    for (int i = 0; i < a->n_rename; i++) {
        const char *from = a->rename[i], *to = strchr(from, '=') + 1;
        size_t nf = (size_t)(to - 1 - from), nt = strlen(to);
        if (*len < nf || memcmp(name, from, nf) != 0)
            continue;
        if (*len - nf + nt > MSG_NAME_MAX)
            return false;
        memmove(name + nt, name + nf, *len - nf + 1);
        memcpy(name, to, nt);
        *len = *len - nf + nt;
        return msg_name_valid(name, *len);
    }
    return true;
}

/* A setting of a set as the tap entry gives it: the object's own, or none of its own (KEEP in
 * the entry), which is sent as null so that the replayed object has the daemon's too. */
static enum msg_setting replayed_setting(enum msg_setting recorded)
{
    return recorded == MSG_SETTING_KEEP ? MSG_SETTING_DAEMON : recorded;
}

/* A tap entry as the update that reproduces it. */
static bool entry_to_update(const struct cli_args *a, const struct msg_reply *r,
                            struct msg_update *u)
{
    memset(u, 0, sizeof *u);
    u->op = r->entry.kind == MSG_OP_DELETE ? MSG_OP_DELETE : MSG_OP_SET;
    memcpy(u->name, r->name, r->name_len + 1);
    u->name_len = r->name_len;
    if (!rename_name(a, u->name, &u->name_len))
        return false;
    if (u->op == MSG_OP_DELETE)
        return true;
    u->form = MSG_ORIENT_Q;
    u->q = r->q;
    u->has_p = r->entry.has_p;
    u->p = r->p;
    u->parent = r->has_parent ? MSG_PARENT_NAME : MSG_PARENT_NONE;
    memcpy(u->parent_name, r->parent, r->parent_len + 1);
    u->parent_len = r->parent_len;
    u->has_seq = r->has_seq;
    u->has_t = r->entry.has_t;
    u->teleport = r->entry.teleport;
    u->mode = r->mode;
    u->smoothing = r->smoothing;
    u->smoothing.tau = replayed_setting(r->smoothing.tau);
    u->smoothing.delay = replayed_setting(r->smoothing.delay);
    return !r->has_parent || rename_name(a, u->parent_name, &u->parent_len);
}

static int add_entry(struct replay *rp, const char *path, size_t line, const char *text, size_t len)
{
    struct msg_reply r;
    const char *detail = NULL;
    if (msg_parse_reply(text, len, &r, NULL, &detail) != MSG_OK || r.op != MSG_REPLY_TAP)
        return bad_line(path, line, detail ? detail : "not a tap entry");
    if (rp->n == rp->cap) {
        size_t cap = rp->cap ? 2 * rp->cap : 1024;
        struct replay_item *items = realloc(rp->items, cap * sizeof *items);
        if (items == NULL)
            return bad_line(path, line, "out of memory");
        rp->items = items;
        rp->cap = cap;
    }
    struct replay_item *it = &rp->items[rp->n];
    if (!entry_to_update(rp->a, &r, &it->u))
        return bad_line(path, line, "--rename makes a name that is not valid");
    it->due = r.entry.arrival; /* made relative once all are read */
    it->at = r.entry.at;
    rp->n++;
    return CLI_OK;
}

static int read_recording(struct replay *rp, const char *path)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        fprintf(stderr, "orientctl: replay: %s: %s\n", path, strerror(errno));
        return CLI_EUSAGE;
    }
    char *text = NULL;
    size_t cap = 0, line = 0;
    ssize_t len;
    int rc = CLI_OK;
    while (rc == CLI_OK && (len = getline(&text, &cap, f)) >= 0) {
        line++;
        while (len > 0 && (text[len - 1] == '\n' || text[len - 1] == '\r'))
            text[--len] = '\0';
        if (line == 1)
            rc = check_header(path, text);
        else if (len > 0)
            rc = add_entry(rp, path, line, text, (size_t)len);
    }
    if (rc == CLI_OK && ferror(f))
        rc = bad_line(path, line + 1, strerror(errno));
    if (rc == CLI_OK && line == 0)
        rc = bad_line(path, 1, "empty file");
    free(text);
    fclose(f);
    return rc;
}

static int cmp_by_name(const void *a, const void *b)
{
    const struct replay_item *x = *(struct replay_item *const *)a;
    const struct replay_item *y = *(struct replay_item *const *)b;
    return strcmp(x->u.name, y->u.name);
}

/* Numbers the objects (for their seq), makes the times relative, sizes a loop. */
static int prepare(struct replay *rp)
{
    struct replay_item **by_name = malloc(rp->n * sizeof *by_name);
    if (by_name == NULL)
        return CLI_EDAEMON;
    for (size_t i = 0; i < rp->n; i++)
        by_name[i] = &rp->items[i];
    qsort(by_name, rp->n, sizeof *by_name, cmp_by_name);
    for (size_t i = 0; i < rp->n; i++) {
        if (i > 0 && strcmp(by_name[i]->u.name, by_name[i - 1]->u.name) != 0)
            rp->n_objects++;
        by_name[i]->obj = rp->n_objects;
    }
    rp->n_objects++;
    free(by_name);
    rp->seq = calloc(rp->n_objects, sizeof *rp->seq);
    if (rp->seq == NULL)
        return CLI_EDAEMON;
    double first = rp->items[0].due, at0 = rp->items[0].at;
    for (size_t i = 0; i < rp->n; i++) {
        rp->items[i].due -= first;
        rp->items[i].at -= at0;
    }
    double span = 0, at_max = 0;
    bool sane = true;
    for (size_t i = 0; i < rp->n; i++) {
        const struct replay_item *it = &rp->items[i];
        sane &= it->due >= 0 && it->due <= REPLAY_SPAN_MAX && fabs(it->at) <= REPLAY_SPAN_MAX;
        span = fmax(span, it->due);
        at_max = fmax(at_max, it->at);
    }
    if (!sane) {
        fprintf(stderr,
                "orientctl: replay: the recording's times go backwards or span more than "
                "%g s\n",
                REPLAY_SPAN_MAX);
        return CLI_EUSAGE;
    }
    double gap = rp->n > 1 && span > 0 ? span / (double)(rp->n - 1) : 1.0;
    rp->period = span + gap;
    /* t must keep rising across loops: a first sample mapped before its arrival makes the at
     * span longer than the arrival span */
    rp->t_period = fmax(rp->period, at_max + gap);
    return CLI_OK;
}

/* ---- Sending --------------------------------------------------------------------------- */

static void finish(struct replay *rp, int status)
{
    if (rp->status == CLI_OK)
        rp->status = status;
    rp->done = true;
    uv_timer_stop(&rp->timer);
    uv_timer_stop(&rp->duration);
    uv_signal_stop(&rp->sigint);
    uv_signal_stop(&rp->sigterm);
    conn_cancel(rp->c);
    uv_stop(&rp->c->loop); /* see session.c's finish: a turn of the loop must not block now */
}

/* The request of item i in the current loop, with its seq and t rewritten. */
static void fill(struct replay *rp, const struct replay_item *it, struct msg_request *req)
{
    memset(req, 0, sizeof *req);
    req->op = it->u.op;
    req->u = it->u;
    if (it->u.has_seq)
        req->u.seq = ++rp->seq[it->obj];
    if (it->u.has_t)
        req->u.t = (it->at + (double)rp->loop * rp->t_period) / rp->a->speed;
}

static double due_ns(const struct replay *rp, const struct replay_item *it)
{
    return (it->due + (double)rp->loop * rp->period) / rp->a->speed * 1e9;
}

static void schedule(struct replay *rp);

static void on_last_ack(struct conn *c, enum conn_result r, const char *buf, size_t len,
                        const struct msg_reply *rep, void *ctx)
{
    struct replay *rp = ctx;
    (void)buf, (void)len;
    finish(rp, report_ack(c, r, rep, "replay"));
}

/* Sends item next; the last one of a replay without --loop waits for its ack. */
static int send_next(struct replay *rp)
{
    struct msg_request req;
    bool last = rp->next + 1 == rp->n && !rp->a->loop;
    fill(rp, &rp->items[rp->next], &req);
    req.ack = last;
    int rc = last ? conn_start(rp->c, &req, on_last_ack, rp) : conn_send_only(rp->c, &req);
    if (rc != 0) {
        fprintf(stderr, "orientctl: replay: send failed: %s\n", uv_strerror(rc));
        return rc;
    }
    rp->sent++;
    if (++rp->next == rp->n && rp->a->loop) {
        rp->next = 0;
        rp->loop++;
    }
    return 0;
}

static void on_timer(uv_timer_t *t)
{
    struct replay *rp = t->data;
    double now = (double)(uv_hrtime() - rp->base_ns);
    for (int burst = 0; burst < REPLAY_BURST_MAX && rp->next < rp->n &&
                        due_ns(rp, &rp->items[rp->next]) <= now + REPLAY_EARLY_NS;
         burst++) {
        bool last = rp->next + 1 == rp->n && !rp->a->loop;
        if (send_next(rp) != 0) {
            finish(rp, CLI_ENOREPLY);
            return;
        }
        if (last)
            return; /* its ack ends the replay */
    }
    schedule(rp);
}

static void schedule(struct replay *rp)
{
    double wait_ms = (due_ns(rp, &rp->items[rp->next]) - (double)(uv_hrtime() - rp->base_ns)) / 1e6;
    /* at least 1 ms: libuv runs a 0 ms timer again in the same pass, starving signals; at most
     * a day (the span is bounded, but --speed 0.001 stretches it) */
    wait_ms = wait_ms >= 1 ? fmin(ceil(wait_ms), 86400e3) : 1;
    uv_timer_start(&rp->timer, on_timer, (uint64_t)wait_ms, 0);
}

static void on_datagram(struct conn *c, const char *buf, size_t len, const struct msg_reply *rep,
                        void *ctx)
{
    struct replay *rp = ctx;
    (void)c, (void)buf, (void)len;
    if (rep->op != MSG_REPLY_ERROR)
        return;
    if (rp->errors++ < REPLAY_ERRORS_SHOWN)
        report_error(rep);
    rp->status = CLI_EDAEMON;
}

static void on_stop(uv_handle_t *h)
{
    finish(h->data, CLI_OK);
}

static void on_signal(uv_signal_t *s, int signum)
{
    (void)signum;
    on_stop((uv_handle_t *)s);
}

static void on_duration(uv_timer_t *t)
{
    on_stop((uv_handle_t *)t);
}

/* The first update, acked (blocking), then the loop sends the rest on time. */
static int run(struct replay *rp)
{
    struct conn *c = rp->c;
    struct msg_request req;
    struct msg_reply rep;
    uv_loop_t *loop = &c->loop;
    if (c->keyed && conn_fetch_cookie(c) != CONN_REPLY) { /* signed updates need one */
        report_no_reply(c, CONN_TIMEOUT, "replay");
        return CLI_ENOREPLY;
    }
    fill(rp, &rp->items[0], &req);
    req.ack = true;
    int rc = report_ack(c, conn_call(c, &req, NULL, 0, NULL, &rep), &rep, "replay");
    if (rc != CLI_OK)
        return rc;
    rp->base_ns = uv_hrtime();
    rp->sent = 1;
    if (++rp->next == rp->n) {
        if (!rp->a->loop)
            return CLI_OK;
        rp->next = 0;
        rp->loop++;
    }
    conn_set_datagram_handler(c, on_datagram, rp);
    uv_timer_init(loop, &rp->timer);
    uv_timer_init(loop, &rp->duration);
    uv_signal_init(loop, &rp->sigint);
    uv_signal_init(loop, &rp->sigterm);
    rp->timer.data = rp->duration.data = rp->sigint.data = rp->sigterm.data = rp;
    uv_signal_start(&rp->sigint, on_signal, SIGINT);
    uv_signal_start(&rp->sigterm, on_signal, SIGTERM);
    if (rp->a->duration > 0)
        uv_timer_start(&rp->duration, on_duration, (uint64_t)(rp->a->duration * 1e3 + 0.5), 0);
    schedule(rp);
    while (!rp->done)
        uv_run(loop, UV_RUN_ONCE);
    conn_set_datagram_handler(c, NULL, NULL);
    uv_close((uv_handle_t *)&rp->timer, NULL);
    uv_close((uv_handle_t *)&rp->duration, NULL);
    uv_close((uv_handle_t *)&rp->sigint, NULL);
    uv_close((uv_handle_t *)&rp->sigterm, NULL);
    uv_run(loop, UV_RUN_NOWAIT);
    return rp->status;
}

int cmd_replay(const struct cli_args *args)
{
    struct conn c;
    struct replay rp = {.a = args, .c = &c};
    int rc = read_recording(&rp, args->pos[0]);
    if (rc == CLI_OK && rp.n == 0) {
        fprintf(stderr, "orientctl: replay: %s holds no updates\n", args->pos[0]);
        rc = CLI_EUSAGE;
    }
    if (rc == CLI_OK)
        rc = prepare(&rp);
    if (rc == CLI_OK) {
        rc = cli_connect(args, &c);
        if (rc == CLI_OK)
            rc = run(&rp);
        conn_close(&c);
    }
    if (rp.errors > REPLAY_ERRORS_SHOWN)
        fprintf(stderr, "orientctl: replay: %llu errors in all\n", (unsigned long long)rp.errors);
    if (args->verbose)
        fprintf(stderr, "orientctl: replay sent %llu updates of %zu (%llu loops)\n",
                (unsigned long long)rp.sent, rp.n, (unsigned long long)rp.loop);
    free(rp.items);
    free(rp.seq);
    return rc;
}
