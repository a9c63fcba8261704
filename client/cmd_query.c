/* client/cmd_query.c: the one-request commands: get, list (following pages), delete, stats,
 * ping, and send (one raw datagram). Each opens a connection, asks, prints, closes. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cmd.h"
#include "conn.h"
#include "nameset.h"
#include "output.h"
#include "report.h"

/* Width of the key column of get and stats. */
#define KEY_WIDTH 16
/* Stats rows kept to size the key column; a daemon with more gets the rest unsorted. */
#define STATS_ROWS_MAX 512
#define STATS_KEY_MAX  96

/* One command's connection and reply buffer, kept off the stack of the callers' callers. */
struct query {
    struct conn c;
    char reply[CONN_DATAGRAM_MAX];
    size_t len;
    struct msg_reply rep;
};

static int query_open(struct query *q, const struct cli_args *a)
{
    return cli_connect(a, &q->c);
}

/* Sends req and checks the reply is `want`: the exit status, with its message printed. */
static int query_call(struct query *q, const struct msg_request *req, enum msg_reply_op want)
{
    enum conn_result r = conn_call(&q->c, req, q->reply, sizeof q->reply, &q->len, &q->rep);
    if (r != CONN_REPLY) {
        report_no_reply(&q->c, r, msg_op_name(req->op));
        return CLI_ENOREPLY;
    }
    if (q->rep.op != want) {
        report_error(&q->rep);
        return CLI_EDAEMON;
    }
    return CLI_OK;
}

static struct query *query_new(void)
{
    struct query *q = calloc(1, sizeof *q);
    if (!q)
        fprintf(stderr, "orientctl: out of memory\n");
    return q;
}

static void query_free(struct query *q)
{
    if (!q)
        return;
    conn_close(&q->c);
    free(q);
}

/* Copies NAME into req: a valid name, which cli_parse checked (n_names). */
static void set_name(struct msg_request *req, const char *name)
{
    size_t n = strlen(name);
    memcpy(req->u.name, name, n + 1);
    req->u.name_len = n;
}

/* Runs one request whose reply is `want`; on success the reply is in q. *qp is to be freed. */
static int one_request(const struct cli_args *a, struct msg_request *req, enum msg_reply_op want,
                       struct query **qp)
{
    struct query *q = *qp = query_new();
    if (!q)
        return CLI_ENOREPLY;
    int rc = query_open(q, a);
    return rc == CLI_OK ? query_call(q, req, want) : rc;
}

/* ---- get ------------------------------------------------------------------------------- */

static void print_key(const char *key)
{
    printf("%-*s", KEY_WIDTH, key);
}

static void print_orientation(const char *key, quat q, const struct cli_args *a)
{
    char k[KEY_WIDTH + 16];
    print_key(key);
    out_quat(stdout, q, 0);
    snprintf(k, sizeof k, "%s.axis", key);
    printf("\n");
    print_key(k);
    out_axis_angle(stdout, q, a->deg);
    printf("\n");
    if (a->show_euler[0]) {
        snprintf(k, sizeof k, "%s.euler", key);
        print_key(k);
        printf("%s ", a->show_euler);
        out_euler(stdout, a->show_euler, q, a->deg, 0);
        printf("\n");
    }
}

static void print_vec3(const char *key, vec3 v)
{
    print_key(key);
    out_vec3(stdout, v, 0);
    printf("\n");
}

/* A smoothing number of get (ms), left out when the reply lacks it (NaN: msg_parse_reply). */
static void print_ms(const char *key, double ms)
{
    char num[OUT_NUM_MAX];
    if (!isfinite(ms))
        return;
    out_num(num, ms);
    print_key(key);
    printf("%s\n", num);
}

/* get's human form (cli.c documents it): local pose, world pose, place in the tree, motion,
 * smoothing. */
static void print_object(const struct msg_reply *r, const struct cli_args *a)
{
    char num[OUT_NUM_MAX];
    print_key("name");
    printf("%s\n", r->name);
    print_orientation("q", r->q, a);
    print_vec3("p", r->p);
    print_orientation("target", r->target, a);
    print_vec3("target_p", r->target_p);
    print_orientation("world_q", r->world_q, a);
    print_vec3("world_p", r->world_p);
    print_key("parent");
    printf("%s\n", r->has_parent ? r->parent : "-"); /* a valid name: msg_parse_reply checked */
    print_key("children");
    printf("%u\n", (unsigned)r->children);
    print_vec3("omega", r->omega);
    print_vec3("vel", r->vel);
    out_num(num, r->age);
    print_key("age");
    printf("%s\n", num);
    print_key("updates");
    printf("%llu\n", (unsigned long long)r->updates);
    print_key("mode");
    printf("%s\n", msg_mode_name(r->mode));
    print_ms("tau_ms", r->tau_ms);
    print_ms("delay_ms", r->delay_ms);
    if (isfinite(r->delay_ms)) {
        print_key("delay");
        printf("%s\n", r->delay_auto ? "auto" : "fixed");
    }
    print_ms("interval_ms", r->interval_ms);
    print_ms("spread_ms", r->spread_ms);
}

int cmd_get(const struct cli_args *args)
{
    struct msg_request req = {.op = MSG_OP_GET};
    set_name(&req, args->pos[0]);
    struct query *q = NULL;
    int rc = one_request(args, &req, MSG_REPLY_OBJECT, &q);
    if (rc == CLI_OK && args->json)
        out_raw_line(stdout, q->reply, q->len);
    else if (rc == CLI_OK)
        print_object(&q->rep, args);
    query_free(q);
    return rc;
}

/* ---- list ------------------------------------------------------------------------------ */

/* Paging follows the reply's "next" (msg_reply.next; docs/PROTOCOL.md: the name to send as
 * "after", given with more even when a page has few names or none, since the daemon examines a
 * bounded number of objects per request), or the page's last name from a daemon without it.
 * If the cursor is deleted before the next page is asked for, the daemon answers unknown_name:
 * list then starts over once, and `seen` keeps the names printed from being printed again. */

struct list_ctx {
    cJSON *names;                /* --json: every name; NULL otherwise */
    struct nameset seen;         /* every name printed (or put in names) */
    char last[MSG_NAME_MAX + 1]; /* the current page's last name */
    size_t count;                /* names in the current page */
    bool oom;
};

static void list_on_name(void *ctx, const char *name, size_t len)
{
    struct list_ctx *l = ctx;
    if (len == 0 || len > MSG_NAME_MAX)
        return;
    memcpy(l->last, name, len);
    l->last[len] = '\0';
    l->count++;
    int added = nameset_add(&l->seen, name, len);
    if (added < 0)
        l->oom = true;
    if (added <= 0)
        return;
    if (l->names)
        cJSON_AddItemToArray(l->names, cJSON_CreateString(l->last));
    else
        printf("%s\n", l->last);
}

/* Sets req's "after" for the page following rep; false (message printed) if rep gives no
 * usable cursor. */
static bool list_advance(struct msg_request *req, const struct msg_reply *rep,
                         const struct list_ctx *l)
{
    const char *next = rep->next; /* checked by msg_parse_reply: empty or a valid name */
    size_t n = rep->next_len;
    if (n == 0) { /* a daemon without "next": the page's last name */
        if (l->count == 0) {
            fprintf(stderr, "orientctl: list: the daemon said more but gave no cursor\n");
            return false;
        }
        next = l->last;
        n = strlen(l->last);
    }
    if (req->has_after && n == req->after_len && memcmp(next, req->after, n) == 0) {
        fprintf(stderr, "orientctl: list: the daemon's cursor did not move (%.*s)\n", (int)n,
                next); /* a valid name (msg_parse_reply checked it): printable */
        return false;  /* asking again would loop for ever */
    }
    req->has_after = true;
    req->after_len = n;
    memcpy(req->after, next, n);
    req->after[n] = '\0';
    return true;
}

/* Asks for pages until one says more = false, starting over once if the cursor vanished, and
 * giving up after CLI_LIST_PAGES_MAX pages or CLI_LIST_SECONDS_MAX seconds: a daemon that keeps
 * saying more (a lying one) cannot keep list running for ever. */
static int list_pages(struct query *q, struct msg_request *req, struct list_ctx *l, int verbose)
{
    struct msg_reply_handlers h = {.ctx = l, .name = list_on_name};
    bool restarted = false;
    uint64_t start = uv_hrtime();
    for (unsigned long pages = 0;; pages++) {
        if (pages >= CLI_LIST_PAGES_MAX ||
            (double)(uv_hrtime() - start) / 1e9 > CLI_LIST_SECONDS_MAX) {
            fprintf(stderr,
                    "orientctl: list: still more after %lu pages and %.0f s; stopping (a daemon "
                    "of the largest size needs at most %lu)\n",
                    pages, (double)(uv_hrtime() - start) / 1e9, (unsigned long)CLI_LIST_PAGES_MAX);
            return CLI_EDAEMON;
        }
        enum conn_result r = conn_call(&q->c, req, q->reply, sizeof q->reply, &q->len, &q->rep);
        if (r != CONN_REPLY) {
            report_no_reply(&q->c, r, "list");
            return CLI_ENOREPLY;
        }
        if (q->rep.op == MSG_REPLY_ERROR && q->rep.code == MSG_ERR_UNKNOWN_NAME && req->has_after &&
            !restarted) {
            if (verbose)
                fprintf(stderr, "orientctl: list: %s was deleted; listing again from the start\n",
                        req->after);
            restarted = true;
            req->has_after = false;
            continue;
        }
        if (q->rep.op != MSG_REPLY_NAMES) {
            report_error(&q->rep);
            return CLI_EDAEMON;
        }
        const char *detail = NULL;
        l->count = 0;
        if (msg_parse_reply(q->reply, q->len, &q->rep, &h, &detail) != MSG_OK) {
            fprintf(stderr, "orientctl: list: malformed names reply: %s\n", detail);
            return CLI_EDAEMON;
        }
        if (l->oom) {
            fprintf(stderr, "orientctl: out of memory\n");
            return CLI_ENOREPLY;
        }
        if (!q->rep.more)
            return CLI_OK;
        if (!list_advance(req, &q->rep, l))
            return CLI_EDAEMON;
    }
}

int cmd_list(const struct cli_args *args)
{
    struct msg_request req = {.op = MSG_OP_LIST};
    if (args->npos == 1) {
        size_t n = strlen(args->pos[0]);
        if (n == 0 || n > MSG_GLOB_MAX)
            return cli_usage_error(args, "GLOB must be 1 to %d bytes", MSG_GLOB_MAX);
        memcpy(req.filters[0].text, args->pos[0], n + 1);
        req.filters[0].len = (uint8_t)n;
        req.n_filters = 1;
    }
    struct list_ctx l = {0};
    nameset_init(&l.seen);
    if (args->json && !(l.names = cJSON_CreateArray())) {
        fprintf(stderr, "orientctl: out of memory\n");
        return CLI_ENOREPLY;
    }
    struct query *q = query_new();
    int rc = q ? query_open(q, args) : CLI_ENOREPLY;
    if (rc == CLI_OK)
        rc = list_pages(q, &req, &l, args->verbose);
    if (rc == CLI_OK && l.names) {
        cJSON *o = cJSON_CreateObject();
        if (o && cJSON_AddItemToObject(o, "names", l.names)) {
            l.names = NULL;
            out_json_line(stdout, o);
        } else {
            cJSON_Delete(o);
        }
    }
    cJSON_Delete(l.names);
    nameset_close(&l.seen);
    query_free(q);
    return rc;
}

/* ---- delete ---------------------------------------------------------------------------- */

int cmd_delete(const struct cli_args *args)
{
    struct msg_request req = {.op = MSG_OP_DELETE};
    set_name(&req, args->pos[0]);
    struct query *q = NULL;
    int rc = one_request(args, &req, MSG_REPLY_ACK, &q);
    if (rc == CLI_OK && args->json)
        out_raw_line(stdout, q->reply, q->len);
    if (rc == CLI_OK && args->verbose)
        fprintf(stderr, "orientctl: deleted %s\n", req.u.name);
    query_free(q);
    return rc;
}

/* ---- stats ----------------------------------------------------------------------------- */

struct stat_row {
    char key[STATS_KEY_MAX];
    double value;
    const char *text; /* a string or boolean (version, settings.mode): into the reply; else NULL */
};

struct stats_ctx {
    struct stat_row rows[STATS_ROWS_MAX];
    char texts[MSG_DATAGRAM_MAX]; /* the texts, NUL-terminated one after the other */
    size_t n, texts_len;
    size_t dropped;
};

static struct stat_row *stats_row(struct stats_ctx *s, const char *key)
{
    if (s->n == STATS_ROWS_MAX) {
        s->dropped++;
        return NULL;
    }
    struct stat_row *r = &s->rows[s->n++];
    snprintf(r->key, STATS_KEY_MAX, "%s", key);
    r->text = NULL;
    return r;
}

static void stats_on_stat(void *ctx, const char *key, double value)
{
    struct stat_row *r = stats_row(ctx, key);
    if (r)
        r->value = value;
}

static void stats_on_text(void *ctx, const char *key, const char *value)
{
    struct stats_ctx *s = ctx;
    size_t n = strlen(value) + 1;
    if (s->texts_len + n > sizeof s->texts) { /* cannot happen: the texts come from one reply */
        s->dropped++;
        return;
    }
    struct stat_row *r = stats_row(s, key);
    if (r == NULL)
        return;
    r->text = memcpy(s->texts + s->texts_len, value, n);
    s->texts_len += n;
}

static void print_stat_value(const struct stat_row *r)
{
    char num[OUT_NUM_MAX];
    double v = r->value;
    if (r->text) {
        out_text(stdout, r->text, strlen(r->text));
        fputc('\n', stdout);
    } else if (isnan(v)) {
        printf("-\n");                                          /* null: unset */
    } else if (v == floor(v) && fabs(v) < 9007199254740992.0) { /* exact integer: no exponent */
        printf("%.0f\n", v);
    } else {
        out_num(num, v);
        printf("%s\n", num);
    }
}

/* stats --config: the settings in force as orientd reads a --config file, "key = value"; a
 * setting that is unset (null) is left out, so the file means what the daemon runs with. */
static void print_config(const struct stats_ctx *s)
{
    static const char prefix[] = "settings.";
    printf("# orientd settings in force, from orientctl stats --config\n");
    for (size_t i = 0; i < s->n; i++) {
        const struct stat_row *r = &s->rows[i];
        if (strncmp(r->key, prefix, sizeof prefix - 1) != 0 || (!r->text && isnan(r->value)))
            continue;
        if (strcmp(r->key + sizeof prefix - 1, "config") == 0)
            continue; /* the file itself: not a setting a file can hold */
        printf("%s = ", r->key + sizeof prefix - 1);
        print_stat_value(r);
    }
}

static void print_table(const struct stats_ctx *s)
{
    int width = KEY_WIDTH;
    for (size_t i = 0; i < s->n; i++) {
        int n = (int)strlen(s->rows[i].key) + 2;
        width = n > width ? n : width;
    }
    for (size_t i = 0; i < s->n; i++) {
        printf("%-*s", width, s->rows[i].key);
        print_stat_value(&s->rows[i]);
    }
}

int cmd_stats(const struct cli_args *args)
{
    struct msg_request req = {.op = MSG_OP_STATS};
    struct query *q = NULL;
    int rc = one_request(args, &req, MSG_REPLY_STATS, &q);
    if (rc == CLI_OK && args->json && !args->show_config) {
        out_raw_line(stdout, q->reply, q->len);
    } else if (rc == CLI_OK) {
        struct stats_ctx *s = calloc(1, sizeof *s);
        struct msg_reply_handlers h = {.ctx = s, .stat = stats_on_stat, .stat_text = stats_on_text};
        const char *detail = NULL;
        if (!s || msg_parse_reply(q->reply, q->len, &q->rep, &h, &detail) != MSG_OK) {
            fprintf(stderr, "orientctl: stats: cannot read the reply: %s\n",
                    s ? detail : "out of memory");
            rc = CLI_EDAEMON;
        } else if (args->show_config) {
            print_config(s);
        } else {
            print_table(s);
        }
        if (s && s->dropped)
            fprintf(stderr, "orientctl: stats: %zu more counters not shown\n", s->dropped);
        free(s);
    }
    query_free(q);
    return rc;
}

/* ---- ping ------------------------------------------------------------------------------ */

static void print_pong(const struct cli_args *a, const struct conn *c, double rtt_ms, double t)
{
    if (a->json) {
        cJSON *o = cJSON_CreateObject();
        if (o) {
            cJSON_AddStringToObject(o, "op", "pong");
            cJSON_AddStringToObject(o, "host", c->host);
            cJSON_AddNumberToObject(o, "port", c->port);
            cJSON_AddNumberToObject(o, "rtt_ms", rtt_ms);
            cJSON_AddNumberToObject(o, "t", t);
        }
        out_json_line(stdout, o);
        return;
    }
    char rtt[OUT_NUM_MAX], tt[OUT_NUM_MAX];
    snprintf(rtt, sizeof rtt, "%.3f", rtt_ms);
    out_num(tt, t);
    printf("pong %s %u rtt_ms=%s t=%s\n", c->host, (unsigned)c->port, rtt, tt);
}

int cmd_ping(const struct cli_args *args)
{
    struct msg_request req = {.op = MSG_OP_PING};
    struct query *q = query_new();
    int rc = q ? query_open(q, args) : CLI_ENOREPLY;
    uint64_t count = args->count ? args->count : 1;
    for (uint64_t i = 0; rc == CLI_OK && i < count; i++) {
        rc = query_call(q, &req, MSG_REPLY_PONG);
        if (rc == CLI_OK) {
            print_pong(args, &q->c, conn_elapsed(&q->c) * 1e3, q->rep.t);
            fflush(stdout);
        }
    }
    query_free(q);
    return rc;
}

/* ---- send ------------------------------------------------------------------------------ */

/* A set, rotate or batch that parses and does not ask for an ack gets no reply when it
 * succeeds (a batch, when none of its items fails for another reason than stale). */
static bool expects_no_reply(const char *json, size_t len)
{
    struct msg_request req;
    struct msg_update *items = malloc(MSG_BATCH_MAX * sizeof *items); /* once per command */
    enum msg_err e = msg_parse_request(json, len, MSG_DATAGRAM_MAX, &req, items,
                                       items != NULL ? MSG_BATCH_MAX : 0, NULL);
    bool no_ack = e == MSG_OK && !req.ack;
    bool failing = false;
    for (size_t i = 0; no_ack && items != NULL && i < req.n_items; i++)
        failing |= items[i].err != MSG_OK;
    free(items);
    return no_ack && !failing &&
           (req.op == MSG_OP_SET || req.op == MSG_OP_ROTATE || req.op == MSG_OP_BATCH);
}

/* The user's JSON object with the connection's cookie added and signed (auth_sign) into the
 * connection's send buffer; returns its length, or 0 if it is not an object ending in '}' or
 * does not fit. A "cookie" the user wrote is replaced by the member added last: the daemon
 * refuses duplicate keys, so the user should not write one. */
static size_t sign_raw(struct conn *c, const char *json, size_t len)
{
    char *buf = c->send_buf;
    size_t cap = sizeof c->send_buf;
    while (len > 0 && (json[len - 1] == ' ' || json[len - 1] == '\n' || json[len - 1] == '\t' ||
                       json[len - 1] == '\r'))
        len--;
    if (len < 2 || json[len - 1] != '}' || len + c->cookie_len + 16 > cap)
        return 0;
    size_t open = len - 1;
    while (open > 0 && (json[open - 1] == ' ' || json[open - 1] == '\n'))
        open--;
    bool empty = json[open - 1] == '{';
    memcpy(buf, json, len - 1);
    int n = snprintf(buf + len - 1, cap - (len - 1), "%s\"cookie\":\"%s\"}", empty ? "" : ",",
                     c->cookie);
    if (n < 0 || (size_t)n >= cap - (len - 1))
        return 0;
    return auth_sign(buf, len - 1 + (size_t)n, cap, c->key_name, c->secret, conn_next_ctr(c));
}

int cmd_send(const struct cli_args *args)
{
    const char *json = args->pos[0];
    size_t len = strlen(json);
    if (len == 0 || len > MSG_DATAGRAM_MAX)
        return cli_usage_error(args, "JSON must be 1 to %d bytes", MSG_DATAGRAM_MAX);
    struct query *q = query_new();
    int rc = q ? query_open(q, args) : CLI_ENOREPLY;
    if (rc != CLI_OK) {
        query_free(q);
        return rc;
    }
    size_t padded;
    if (q->c.keyed) {
        /* Signed: a fresh cookie goes in (a signed request needs one), then key, ctr and tag. */
        enum conn_result got = conn_fetch_cookie(&q->c);
        if (got != CONN_REPLY) {
            report_no_reply(&q->c, got, "send");
            query_free(q);
            return CLI_ENOREPLY;
        }
        padded = sign_raw(&q->c, json, len);
        if (padded == 0) {
            query_free(q);
            return cli_usage_error(args, "JSON must be an object ending in '}' to be signed");
        }
    } else {
        /* Padded like every request orientctl sends without a cookie (msg_pad: unknown fields
         * are ignored), so that a challenge or an error fits the daemon's 3x budget. */
        memcpy(q->c.send_buf, json, len);
        padded = msg_pad(q->c.send_buf, len, sizeof q->c.send_buf, MSG_PAD_MIN);
    }
    enum conn_result r =
        conn_call_raw(&q->c, q->c.send_buf, padded, q->reply, sizeof q->reply, &q->len, &q->rep);
    if (r == CONN_REPLY) {
        out_raw_line(stdout, q->reply, q->len);
        if (q->rep.op == MSG_REPLY_ERROR) {
            report_error(&q->rep);
            rc = CLI_EDAEMON;
        }
    } else if (r == CONN_TIMEOUT && expects_no_reply(json, len)) {
        if (args->verbose)
            fprintf(stderr, "orientctl: no reply (none is sent for an update without ack)\n");
    } else {
        report_no_reply(&q->c, r, "send");
        rc = CLI_ENOREPLY;
    }
    query_free(q);
    return rc;
}
