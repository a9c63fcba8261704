/* client/cmd_monitor.c: monitor: a live table of a subscription, refreshed once a second, as
 * tf2_monitor and top are: the daemon's own counters from stats, then per object its publish
 * rate (updates a second the daemon applied), the frames a second that carried it, frames lost,
 * age and orientation (or Euler angles; with, below its row, the position, parent and
 * velocities when it has them or they were asked for), and a summary row with the totals. Rows
 * fit 80 columns; on a terminal every line is cut at its width, as top does.
 *
 * Losses are gaps in the tick numbers: frames come every `every` ticks (the subscribed reply
 * says), so a jump of k * every ticks means k - 1 frames did not arrive. They are charged to
 * the objects the frame before the gap carried (the ones that were moving, hence would have
 * been in the missing frames too).
 *
 * Probes: a frame says nothing of how often an object is updated or when it last was, so
 * monitor asks: a get of each object in turn, at most MONITOR_PROBES_PER_S a second, one
 * request at a time after the stats (renewals are never starved). The publish rate is the
 * growth of the get's "updates" counter between two probes of the object over the time between
 * them (so over about a second when there are up to MONITOR_PROBES_PER_S objects, longer with
 * more); unknown ("-", null) until the second probe, and again after the object is recreated.
 * The age is the time since the orientation last changed in the frames received; for one not
 * seen changing yet (a settled object in the first full frame) the daemon's age from a probe.
 * Until then, and for good if the daemon's age is out of range (negative, over
 * MONITOR_AGE_MAX_S, infinite), the age is unknown. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include "cmd.h"
#include "objtab.h"
#include "output.h"
#include "session.h"

#define MONITOR_REFRESH_MS   1000
#define MONITOR_STATS_MAX    128
#define MONITOR_STAT_KEY_MAX 64
/* gets for the rates and ages, per refresh: ~0.2 ms each on loopback */
#define MONITOR_PROBES_PER_S 32
/* The width rows are laid out for, and a terminal's when it does not say. */
#define MONITOR_COLUMNS 80
/* The name column: longer names push their row to the right (a terminal cuts it). */
#define MONITOR_NAME_WIDTH 20
/* The oldest age taken from a get (s): ~31 years. A negative, larger or infinite one (the reply
 * parser accepts any JSON number) stays unknown instead of reaching a conversion to integer
 * nanoseconds, which would be undefined behaviour. */
#define MONITOR_AGE_MAX_S 1e9

/* The daemon counters of the summary row, when its stats reply has them. */
static const char *const summary_keys[] = {
    "objects", "moving", "subscribers", "ticks", "overruns", "send_drops", "uptime",
};

/* What monitor tracks per object (an objtab entry). Counters "sec" are for the current
 * one-second window. */
struct mon_obj {
    struct objtab_key key;         /* the name: objtab's part of the entry */
    quat q;                        /* the last orientation received */
    bool has_p;                    /* a frame carried its position */
    vec3 p;                        /* ...the last one */
    char parent[MSG_NAME_MAX + 1]; /* the parent a local frame gave; "" for a root */
    vec3 omega, vel;               /* the last velocities (--velocity; zero when not carried) */
    uint64_t changed_ns;           /* uv_hrtime when q last changed (or was last updated) */
    bool age_known;                /* changed_ns is known: a change seen, or the daemon's age */
    bool probed;                   /* a probe answered: probe_ns and probe_updates hold */
    uint64_t probe_ns;             /* uv_hrtime of the last probe's answer */
    uint64_t probe_updates;        /* ...and the daemon's "updates" counter then */
    bool rate_known;               /* pub_rate holds: two probes answered */
    double pub_rate;               /* updates a second the daemon applied, between two probes */
    uint64_t frames_sec;           /* frames that carried it */
    uint64_t changes_sec;          /* frames that changed q */
    uint64_t lost;                 /* frames it missed since the start */
    uint64_t last_tick;            /* the tick of the last frame that carried it */
    bool removed;                  /* announced in "removed" since */
};

struct monitor_stat {
    char key[MONITOR_STAT_KEY_MAX];
    double value;
};

struct monitor {
    const struct cli_args *a;
    struct session *s;
    struct conn *c;
    struct objtab tab;
    uv_timer_t refresh;
    uint64_t start_ns, window_ns; /* uv_hrtime at the start and of the current window */
    uint64_t frames_sec, frames_total, lost_total;
    bool have_tick;
    uint64_t tick;
    struct monitor_stat stats[MONITOR_STATS_MAX]; /* the last complete stats reply */
    struct monitor_stat fresh[MONITOR_STATS_MAX]; /* the one being parsed */
    size_t n_stats, n_fresh;
    bool tty;
    void **sorted; /* objtab_sorted: struct mon_obj entries */
    size_t sorted_cap;
    size_t probe_cursor;  /* next slot to probe (the probes go round the table) */
    size_t scan_left;     /* slots this pass may still look at (a pass: once round) */
    unsigned probes_left; /* this second's budget of gets */
    int columns;          /* the terminal's width; 0: not a terminal, lines are not cut */
    bool oom;
};

/* ---- Frames ---------------------------------------------------------------------------- */

static void ask_stats(struct monitor *m);
static void ask_probe(struct monitor *m);

static void charge_gap(struct monitor *m, uint64_t missed)
{
    m->lost_total += missed;
    for (size_t i = 0; i < m->tab.cap; i++) {
        struct mon_obj *e = objtab_slot(&m->tab, i);
        if (e && !e->removed && e->last_tick == m->tick)
            e->lost += missed;
    }
}

/* The first datagram of a frame: count it, and any frames missed since the last one. */
static void new_frame(struct monitor *m, uint64_t tick)
{
    uint32_t every = m->s->st.every ? m->s->st.every : 1;
    if (m->have_tick && tick > m->tick && (tick - m->tick) / every > 1)
        charge_gap(m, (tick - m->tick) / every - 1);
    m->have_tick = true;
    m->tick = tick;
    m->frames_sec++;
    m->frames_total++;
}

static bool same_pose(const struct mon_obj *e, const struct msg_frame_entry *fe)
{
    quat q = fe->q;
    vec3 p = fe->p;
    if (e->q.w != q.w || e->q.x != q.x || e->q.y != q.y || e->q.z != q.z)
        return false;
    return !fe->has_p || (e->has_p && e->p.x == p.x && e->p.y == p.y && e->p.z == p.z);
}

/* What an entry says of the tree and of motion: the parent (a local frame names it for every
 * object that has one, so no "parent" is a root there), and the velocities (carried for a
 * moving object only, so none is zero). */
static void take_extras(struct monitor *m, struct mon_obj *e, const struct msg_frame_entry *fe)
{
    static const vec3 zero = {0, 0, 0};
    if (fe->parent == MSG_PARENT_NAME) {
        memcpy(e->parent, fe->parent_name, fe->parent_len); /* valid: at most MSG_NAME_MAX */
        e->parent[fe->parent_len] = '\0';
    } else if (fe->parent == MSG_PARENT_NONE || m->a->local) {
        e->parent[0] = '\0';
    }
    e->omega = fe->has_velocity ? fe->omega : zero;
    e->vel = fe->has_velocity ? fe->vel : zero;
}

static void monitor_on_object(void *ctx, const struct msg_frame_entry *fe)
{
    struct monitor *m = ctx;
    bool created;
    struct mon_obj *e = objtab_get(&m->tab, fe->name, fe->name_len, &created);
    if (!e) {
        m->oom = true;
        return;
    }
    e->frames_sec++;
    if (created || !same_pose(e, fe)) {
        e->changes_sec++;
        e->changed_ns = uv_hrtime();
        e->age_known = !created; /* first sight: when it last changed is not known yet */
        e->q = fe->q;
        if (fe->has_p) {
            e->has_p = true;
            e->p = fe->p;
        }
    }
    take_extras(m, e, fe);
    e->last_tick = m->tick;
    e->removed = false;
}

static void monitor_on_removed(void *ctx, const char *name, size_t len)
{
    struct monitor *m = ctx;
    bool created;
    struct mon_obj *e = objtab_get(&m->tab, name, len, &created);
    if (e) {
        e->removed = true;
        e->probed = e->rate_known = false; /* a new object of that name counts from 0 */
    }
}

static void monitor_on_frame(struct session *s, const char *buf, size_t len,
                             const struct msg_reply *hdr, void *ctx)
{
    struct monitor *m = ctx;
    (void)s;
    if (!m->have_tick) /* the first frame: counters for the first table too */
        ask_stats(m);
    if (!m->have_tick || hdr->tick != m->tick)
        new_frame(m, hdr->tick);
    struct msg_reply rep;
    struct msg_reply_handlers h = {
        .ctx = m, .object = monitor_on_object, .removed = monitor_on_removed};
    (void)msg_parse_reply(buf, len, &rep, &h, NULL); /* conn already parsed it once */
}

/* ---- The daemon's counters, then the ages ---------------------------------------------- */

static void monitor_on_stat(void *ctx, const char *key, double value)
{
    struct monitor *m = ctx;
    if (m->n_fresh == MONITOR_STATS_MAX)
        return;
    struct monitor_stat *st = &m->fresh[m->n_fresh++];
    snprintf(st->key, sizeof st->key, "%s", key);
    st->value = value;
}

static void on_stats(struct conn *c, enum conn_result r, const char *buf, size_t len,
                     const struct msg_reply *rep, void *ctx)
{
    struct monitor *m = ctx;
    (void)c;
    if (r == CONN_REPLY && rep->op == MSG_REPLY_STATS) {
        struct msg_reply parsed;
        struct msg_reply_handlers h = {.ctx = m, .stat = monitor_on_stat};
        m->n_fresh = 0;
        if (msg_parse_reply(buf, len, &parsed, &h, NULL) == MSG_OK) {
            memcpy(m->stats, m->fresh, m->n_fresh * sizeof m->fresh[0]);
            m->n_stats = m->n_fresh;
        }
    }
    session_request_finished(m->s);
    m->scan_left = m->tab.cap; /* a pass of probes over the objects known now */
    ask_probe(m);
}

static void ask_stats(struct monitor *m)
{
    struct msg_request req = {.op = MSG_OP_STATS};
    if (m->s->stopping || m->c->pend.active)
        return; /* a renewal is in flight: next second's row uses the last counters */
    (void)conn_start(m->c, &req, on_stats, m);
}

static const struct monitor_stat *find_stat(const struct monitor *m, const char *key)
{
    for (size_t i = 0; i < m->n_stats; i++) {
        if (strcmp(m->stats[i].key, key) == 0)
            return &m->stats[i];
    }
    return NULL;
}

/* ---- Probes: publish rates and ages ---------------------------------------------------- */

static void take_probe(struct mon_obj *e, const struct msg_reply *rep)
{
    uint64_t now = uv_hrtime();
    if (!e->age_known && rep->age >= 0 && rep->age <= MONITOR_AGE_MAX_S) {
        uint64_t age_ns = (uint64_t)(rep->age * 1e9);
        e->changed_ns = now > age_ns ? now - age_ns : 0;
        e->age_known = true;
    }
    if (e->probed && now > e->probe_ns && rep->updates >= e->probe_updates) {
        e->pub_rate =
            (double)(rep->updates - e->probe_updates) / ((double)(now - e->probe_ns) / 1e9);
        e->rate_known = true;
    }
    e->probed = true;
    e->probe_ns = now;
    e->probe_updates = rep->updates;
}

static void on_probe(struct conn *c, enum conn_result r, const char *buf, size_t len,
                     const struct msg_reply *rep, void *ctx)
{
    struct monitor *m = ctx;
    (void)c, (void)buf, (void)len;
    if (r == CONN_REPLY && rep->op == MSG_REPLY_OBJECT) {
        struct mon_obj *e = objtab_find(&m->tab, rep->name, rep->name_len);
        if (e && !e->removed)
            take_probe(e, rep);
    }
    session_request_finished(m->s);
    ask_probe(m);
}

/* The next object to probe, going round the table from the cursor; NULL when this pass has
 * looked at every slot. */
static struct mon_obj *next_probe(struct monitor *m)
{
    while (m->scan_left > 0) {
        m->scan_left--;
        if (m->probe_cursor >= m->tab.cap)
            m->probe_cursor = 0;
        struct mon_obj *e = objtab_slot(&m->tab, m->probe_cursor++);
        if (e && !e->removed)
            return e;
    }
    return NULL;
}

static void ask_probe(struct monitor *m)
{
    if (m->probes_left == 0 || m->s->stopping || m->c->pend.active)
        return;
    struct mon_obj *e = next_probe(m);
    if (!e)
        return;
    struct msg_request req = {.op = MSG_OP_GET,
                              .u = {.op = MSG_OP_GET, .name_len = e->key.name_len}};
    memcpy(req.u.name, e->key.name, e->key.name_len + 1);
    m->probes_left--;
    (void)conn_start(m->c, &req, on_probe, m);
}

/* ---- Output ---------------------------------------------------------------------------- */

static double rate(uint64_t n, double secs)
{
    return secs > 0 ? (double)n / secs : 0.0;
}

/* A line of the table: cut at the terminal's width (as top does), else whole. */
/* len is snprintf's: what it would have written, which may pass the buffer (cap bytes) when a
 * hostile frame sends absurd numbers; only what the buffer holds is written. */
static void put_line(const struct monitor *m, const char *line, int len, size_t cap)
{
    if (len < 0)
        return;
    if ((size_t)len >= cap)
        len = (int)cap - 1;
    if (m->columns > 0 && len > m->columns)
        len = m->columns;
    fwrite(line, 1, (size_t)len, stdout);
    fputc('\n', stdout);
}

/* An indented line below an object's row, "  KEY    X Y Z" (a vector) or "  KEY    TEXT". */
static void print_extra(const struct monitor *m, const char *key, const vec3 *v, const char *text)
{
    char line[256];
    FILE *f = fmemopen(line, sizeof line, "w");
    if (f == NULL)
        return;
    fprintf(f, "  %-6s ", key);
    if (v)
        out_vec3(f, *v, 0);
    else
        fputs(text, f);
    long len = ftell(f);
    fclose(f);
    put_line(m, line, len < (long)sizeof line ? (int)len : (int)sizeof line - 1, sizeof line);
}

/* The indented lines below an object's row (cli.c documents them): each at most 80 columns
 * for numbers of up to 14 characters (a frame's 9 decimals below 10,000) and any name. */
static void print_extras(const struct monitor *m, const struct mon_obj *e)
{
    if (e->has_p)
        print_extra(m, "p", &e->p, NULL);
    if (m->a->local)
        print_extra(m, "parent", NULL, e->parent[0] ? e->parent : "-");
    if (m->a->velocity) {
        print_extra(m, "omega", &e->omega, NULL);
        print_extra(m, "vel", &e->vel, NULL);
    }
}

/* The 4 orientation columns: W X Y Z, or with --euler the angles A B C (degrees with --deg). */
static int orientation_cols(const struct monitor *m, quat q, char *dst, size_t cap)
{
    vec3 e;
    const char *seq = m->a->show_euler;
    if (seq[0] && quat_to_euler(seq, q, &e, NULL)) {
        double k = m->a->deg ? QUAT_RAD_TO_DEG : 1.0;
        return snprintf(dst, cap, m->a->deg ? " %8.2f %8.2f %8.2f" : " %8.4f %8.4f %8.4f", e.x * k,
                        e.y * k, e.z * k);
    }
    return snprintf(dst, cap, " %6.3f %6.3f %6.3f %6.3f", q.w, q.x, q.y, q.z);
}

static void fmt_rate(char *dst, size_t cap, bool known, double v)
{
    if (!known)
        snprintf(dst, cap, "-");
    else
        snprintf(dst, cap, v < 1e5 ? "%.1f" : "%.0f", v);
}

/* The daemon's counters, first, as top's summary lines are: "daemon: key=value ...", wrapped
 * at MONITOR_COLUMNS onto lines indented under the first value. */
static void print_daemon_lines(const struct monitor *m)
{
    static const char lead[] = "daemon:";
    char line[MONITOR_COLUMNS + 1], item[2 * OUT_NUM_MAX], num[OUT_NUM_MAX];
    int len = snprintf(line, sizeof line, "%s", lead);
    for (size_t i = 0; i < sizeof summary_keys / sizeof summary_keys[0]; i++) {
        const struct monitor_stat *st = find_stat(m, summary_keys[i]);
        if (!st)
            continue;
        if (strcmp(st->key, "uptime") == 0)
            snprintf(num, sizeof num, "%.1f", st->value);
        else
            out_num(num, st->value);
        int n = snprintf(item, sizeof item, " %s=%s", st->key, num);
        if (len > (int)sizeof lead - 1 && len + n > MONITOR_COLUMNS) {
            put_line(m, line, len, sizeof line);
            len = snprintf(line, sizeof line, "%*s", (int)sizeof lead - 1, "");
        }
        len += snprintf(line + len, sizeof line - (size_t)len, "%s", item);
        if (len >= (int)sizeof line)
            len = (int)sizeof line - 1; /* one absurd value: cut, as the terminal would */
    }
    put_line(m, line, len, sizeof line);
}

static void print_header(const struct monitor *m)
{
    char line[256];
    const char *seq = m->a->show_euler;
    int len = snprintf(line, sizeof line, "%-*s %7s %7s %6s %7s", MONITOR_NAME_WIDTH, "NAME",
                       "UPD/S", "FRM/S", "LOST", "AGE");
    if (seq[0])
        len +=
            snprintf(line + len, sizeof line - (size_t)len, " %8c %8c %8c", seq[0], seq[1], seq[2]);
    else
        len +=
            snprintf(line + len, sizeof line - (size_t)len, " %6s %6s %6s %6s", "W", "X", "Y", "Z");
    put_line(m, line, len, sizeof line);
}

static void print_row(const struct monitor *m, const struct mon_obj *e, double secs, uint64_t now)
{
    char line[256], upd[16], age[16] = "-";
    fmt_rate(upd, sizeof upd, e->rate_known, e->pub_rate);
    if (e->age_known) {
        double a = (double)(now - e->changed_ns) / 1e9;
        snprintf(age, sizeof age, a < 1000 ? "%.3f" : "%.0f", a);
    }
    int len =
        snprintf(line, sizeof line, "%-*s %7s %7.1f %6llu %7s", MONITOR_NAME_WIDTH, e->key.name,
                 upd, rate(e->frames_sec, secs), (unsigned long long)e->lost, age);
    len += orientation_cols(m, e->q, line + len, sizeof line - (size_t)len);
    put_line(m, line, len, sizeof line);
}

static void print_human(struct monitor *m, size_t n, double secs, uint64_t now)
{
    char line[256], upd[16];
    struct winsize ws;
    m->columns = 0;
    if (m->tty) {
        fputs("\033[H\033[J", stdout); /* home, clear: a refreshed screen, not a scroll */
        bool sized = ioctl(STDOUT_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0;
        m->columns = sized ? ws.ws_col : MONITOR_COLUMNS;
    }
    print_daemon_lines(m);
    print_header(m);
    double total = 0;
    bool known = false;
    for (size_t i = 0; i < n; i++) {
        const struct mon_obj *e = m->sorted[i];
        total += e->rate_known ? e->pub_rate : 0;
        known |= e->rate_known;
        print_row(m, e, secs, now);
        print_extras(m, e);
    }
    fmt_rate(upd, sizeof upd, known, total);
    int len = snprintf(line, sizeof line, "%-*s %7s %7.1f %6llu", MONITOR_NAME_WIDTH, "(all)", upd,
                       rate(m->frames_sec, secs), (unsigned long long)m->lost_total);
    put_line(m, line, len, sizeof line);
    if (!m->tty)
        fputc('\n', stdout);
}

static cJSON *json_row(const struct monitor *m, const struct mon_obj *e, double secs, uint64_t now)
{
    cJSON *o = cJSON_CreateObject();
    if (!o)
        return NULL;
    cJSON_AddStringToObject(o, "name", e->key.name);
    if (e->rate_known)
        cJSON_AddNumberToObject(o, "updates_per_s", e->pub_rate);
    else
        cJSON_AddNullToObject(o, "updates_per_s");
    cJSON_AddNumberToObject(o, "changes_per_s", rate(e->changes_sec, secs));
    cJSON_AddNumberToObject(o, "frames_per_s", rate(e->frames_sec, secs));
    cJSON_AddNumberToObject(o, "lost", (double)e->lost);
    if (e->age_known)
        cJSON_AddNumberToObject(o, "age", (double)(now - e->changed_ns) / 1e9);
    else
        cJSON_AddNullToObject(o, "age");
    cJSON_AddItemToObject(o, "q", out_json_quat(e->q));
    vec3 a;
    if (m->a->show_euler[0] && quat_to_euler(m->a->show_euler, e->q, &a, NULL)) {
        double k = m->a->deg ? QUAT_RAD_TO_DEG : 1.0;
        cJSON_AddItemToObject(o, "euler", out_json_vec3(vec3_scale(a, k)));
    }
    if (e->has_p)
        cJSON_AddItemToObject(o, "p", out_json_vec3(e->p));
    if (m->a->local && e->parent[0])
        cJSON_AddStringToObject(o, "parent", e->parent);
    else if (m->a->local)
        cJSON_AddNullToObject(o, "parent");
    if (m->a->velocity) {
        cJSON_AddItemToObject(o, "omega", out_json_vec3(e->omega));
        cJSON_AddItemToObject(o, "vel", out_json_vec3(e->vel));
    }
    return o;
}

static void print_json(struct monitor *m, size_t n, double secs, uint64_t now)
{
    cJSON *o = cJSON_CreateObject();
    cJSON *objs = cJSON_CreateArray();
    cJSON *stats = cJSON_CreateObject();
    if (!o || !objs || !stats) {
        cJSON_Delete(o), cJSON_Delete(objs), cJSON_Delete(stats);
        m->oom = true;
        return;
    }
    cJSON_AddNumberToObject(o, "t", (double)(now - m->start_ns) / 1e9);
    cJSON_AddNumberToObject(o, "frames_per_s", rate(m->frames_sec, secs));
    cJSON_AddNumberToObject(o, "frames", (double)m->frames_total);
    cJSON_AddNumberToObject(o, "tick", (double)m->tick);
    cJSON_AddNumberToObject(o, "lost", (double)m->lost_total);
    for (size_t i = 0; i < n; i++)
        cJSON_AddItemToArray(objs, json_row(m, m->sorted[i], secs, now));
    cJSON_AddItemToObject(o, "objects", objs);
    for (size_t i = 0; i < m->n_stats; i++)
        cJSON_AddNumberToObject(stats, m->stats[i].key, m->stats[i].value);
    cJSON_AddItemToObject(o, "stats", stats);
    out_json_line(stdout, o);
}

/* The visible rows: every object not removed, sorted by name. */
static size_t visible_rows(struct monitor *m)
{
    if (m->sorted_cap < m->tab.count) {
        free(m->sorted);
        m->sorted_cap = m->tab.count * 2;
        m->sorted = malloc(m->sorted_cap * sizeof *m->sorted);
        if (!m->sorted) {
            m->sorted_cap = 0;
            m->oom = true;
            return 0;
        }
    }
    size_t n = objtab_sorted(&m->tab, m->sorted), k = 0;
    for (size_t i = 0; i < n; i++) {
        if (!((const struct mon_obj *)m->sorted[i])->removed)
            m->sorted[k++] = m->sorted[i];
    }
    return k;
}

static void reset_window(struct monitor *m, uint64_t now)
{
    m->window_ns = now;
    m->frames_sec = 0;
    for (size_t i = 0; i < m->tab.cap; i++) {
        struct mon_obj *e = objtab_slot(&m->tab, i);
        if (e)
            e->frames_sec = e->changes_sec = 0;
    }
}

static void on_refresh(uv_timer_t *t)
{
    struct monitor *m = t->data;
    if (m->s->done) /* the session has ended: its last table is out */
        return;
    uint64_t now = uv_hrtime();
    double secs = (double)(now - m->window_ns) / 1e9;
    size_t n = visible_rows(m);
    if (m->a->json)
        print_json(m, n, secs, now);
    else
        print_human(m, n, secs, now);
    if (fflush(stdout) != 0 || ferror(stdout)) { /* the reader is gone: end cleanly */
        session_stop(m->s, CLI_OK);
        return;
    }
    reset_window(m, now);
    m->probes_left = MONITOR_PROBES_PER_S;
    if (m->oom) {
        fprintf(stderr, "orientctl: monitor: out of memory\n");
        session_stop(m->s, CLI_ENOREPLY);
        return;
    }
    ask_stats(m);
}

int cmd_monitor(const struct cli_args *args)
{
    struct conn c;
    struct session s;
    struct monitor *m = calloc(1, sizeof *m);
    if (!m) {
        fprintf(stderr, "orientctl: out of memory\n");
        return CLI_ENOREPLY;
    }
    m->a = args;
    m->s = &s;
    m->c = &c;
    m->tty = isatty(STDOUT_FILENO) && !args->json;
    m->probes_left = MONITOR_PROBES_PER_S;
    objtab_init(&m->tab, sizeof(struct mon_obj));
    int rc = cli_connect(args, &c);
    if (rc == CLI_OK) {
        uv_timer_init(&c.loop, &m->refresh);
        m->refresh.data = m;
        m->start_ns = m->window_ns = uv_hrtime();
        uv_timer_start(&m->refresh, on_refresh, MONITOR_REFRESH_MS, MONITOR_REFRESH_MS);
        rc = session_run(&s, &c, args, monitor_on_frame, m);
        uv_close((uv_handle_t *)&m->refresh, NULL);
    }
    conn_close(&c);
    objtab_close(&m->tab);
    free(m->sorted);
    free(m);
    return rc;
}
