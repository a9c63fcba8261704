/* client/cmd_monitor.c: monitor: a live table of a subscription, refreshed once a second: per
 * object the updates and frames per second seen, frames lost, age and orientation (with, below
 * its row, the position, parent and velocities when it has them or they were asked for), and a
 * summary row with the subscription's totals and the daemon's own counters from stats.
 *
 * Losses are gaps in the tick numbers: frames come every `every` ticks (the subscribed reply
 * says), so a jump of k * every ticks means k - 1 frames did not arrive. They are charged to
 * the objects the frame before the gap carried (the ones that were moving, hence would have
 * been in the missing frames too).
 *
 * Ages: a frame says nothing of when an object was last updated, so the age of an object is
 * the time since its orientation last changed in the frames received; for one not seen
 * changing yet (a settled object in the first full frame) it is the daemon's age from a get,
 * asked for at most MONITOR_PROBES_PER_S objects a second, one request at a time after the
 * stats, so renewals are never starved. Until then, and for good if the daemon's age is out
 * of range (negative, over MONITOR_AGE_MAX_S, infinite), the age is unknown ("-", null). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cmd.h"
#include "objtab.h"
#include "output.h"
#include "session.h"

#define MONITOR_REFRESH_MS   1000
#define MONITOR_STATS_MAX    128
#define MONITOR_STAT_KEY_MAX 64
/* gets for the age of objects not seen changing, per refresh: ~0.2 ms each on loopback */
#define MONITOR_PROBES_PER_S 32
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
    bool age_asked;                /* a get for its age was sent */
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
    size_t probe_cursor;  /* next slot to look at for an unknown age */
    unsigned probes_left; /* this second's budget of age gets */
    bool oom;
};

/* ---- Frames ---------------------------------------------------------------------------- */

static void ask_stats(struct monitor *m);
static void ask_age(struct monitor *m);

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
    if (e)
        e->removed = true;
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
    ask_age(m);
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

/* ---- Ages of objects not seen changing ---------------------------------------------------- */

static void on_age(struct conn *c, enum conn_result r, const char *buf, size_t len,
                   const struct msg_reply *rep, void *ctx)
{
    struct monitor *m = ctx;
    (void)c, (void)buf, (void)len;
    if (r == CONN_REPLY && rep->op == MSG_REPLY_OBJECT) {
        struct mon_obj *e = objtab_find(&m->tab, rep->name, rep->name_len);
        if (e && !e->age_known && rep->age >= 0 && rep->age <= MONITOR_AGE_MAX_S) {
            uint64_t now = uv_hrtime(), age_ns = (uint64_t)(rep->age * 1e9);
            e->changed_ns = now > age_ns ? now - age_ns : 0;
            e->age_known = true;
        }
    }
    session_request_finished(m->s);
    ask_age(m);
}

/* The next entry whose age is unknown and not yet asked for, from the cursor on; NULL at the
 * end of the table (the cursor starts over on the next refresh). */
static struct mon_obj *next_unknown_age(struct monitor *m)
{
    for (; m->probe_cursor < m->tab.cap; m->probe_cursor++) {
        struct mon_obj *e = objtab_slot(&m->tab, m->probe_cursor);
        if (e && !e->age_known && !e->age_asked && !e->removed)
            return e;
    }
    return NULL;
}

static void ask_age(struct monitor *m)
{
    if (m->probes_left == 0 || m->s->stopping || m->c->pend.active)
        return;
    struct mon_obj *e = next_unknown_age(m);
    if (!e)
        return;
    struct msg_request req = {.op = MSG_OP_GET,
                              .u = {.op = MSG_OP_GET, .name_len = e->key.name_len}};
    memcpy(req.u.name, e->key.name, e->key.name_len + 1);
    e->age_asked = true;
    m->probes_left--;
    (void)conn_start(m->c, &req, on_age, m);
}

/* ---- Output ---------------------------------------------------------------------------- */

static double rate(uint64_t n, double secs)
{
    return secs > 0 ? (double)n / secs : 0.0;
}

/* The indented lines below an object's row (cli.c documents them): each at most 80 columns
 * for numbers of up to 14 characters (a frame's 9 decimals below 10,000) and any name. */
static void print_extras(const struct monitor *m, const struct mon_obj *e)
{
    if (e->has_p) {
        printf("  %-6s ", "p");
        out_vec3(stdout, e->p, 0);
        fputc('\n', stdout);
    }
    if (m->a->local)
        printf("  %-6s %s\n", "parent", e->parent[0] ? e->parent : "-");
    if (m->a->velocity) {
        printf("  %-6s ", "omega");
        out_vec3(stdout, e->omega, 0);
        printf("\n  %-6s ", "vel");
        out_vec3(stdout, e->vel, 0);
        fputc('\n', stdout);
    }
}

static void print_human(struct monitor *m, size_t n, double secs, uint64_t now)
{
    char num[OUT_NUM_MAX];
    if (m->tty)
        fputs("\033[H\033[J", stdout); /* home, clear: a refreshed screen, not a scroll */
    printf("%-24s %7s %7s %6s %9s  %s\n", "NAME", "UPD/S", "FRM/S", "LOST", "AGE", "W X Y Z");
    uint64_t changes = 0;
    for (size_t i = 0; i < n; i++) {
        const struct mon_obj *e = m->sorted[i];
        changes += e->changes_sec;
        char age[16] = "-";
        if (e->age_known)
            snprintf(age, sizeof age, "%.3f", (double)(now - e->changed_ns) / 1e9);
        printf("%-24s %7.1f %7.1f %6llu %9s ", e->key.name, rate(e->changes_sec, secs),
               rate(e->frames_sec, secs), (unsigned long long)e->lost, age);
        out_quat(stdout, e->q, OUT_NUM_WIDTH);
        fputc('\n', stdout);
        print_extras(m, e);
    }
    printf("%-24s %7.1f %7.1f %6llu %9s  daemon:", "(all)", rate(changes, secs),
           rate(m->frames_sec, secs), (unsigned long long)m->lost_total, "");
    for (size_t i = 0; i < sizeof summary_keys / sizeof summary_keys[0]; i++) {
        const struct monitor_stat *st = find_stat(m, summary_keys[i]);
        if (st) {
            out_num(num, st->value);
            printf(" %s=%s", st->key, num);
        }
    }
    fputs(m->tty ? "\n" : "\n\n", stdout);
}

static cJSON *json_row(const struct monitor *m, const struct mon_obj *e, double secs, uint64_t now)
{
    cJSON *o = cJSON_CreateObject();
    if (!o)
        return NULL;
    cJSON_AddStringToObject(o, "name", e->key.name);
    cJSON_AddNumberToObject(o, "updates_per_s", rate(e->changes_sec, secs));
    cJSON_AddNumberToObject(o, "frames_per_s", rate(e->frames_sec, secs));
    cJSON_AddNumberToObject(o, "lost", (double)e->lost);
    if (e->age_known)
        cJSON_AddNumberToObject(o, "age", (double)(now - e->changed_ns) / 1e9);
    else
        cJSON_AddNullToObject(o, "age");
    cJSON_AddItemToObject(o, "q", out_json_quat(e->q));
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
    m->probe_cursor = 0;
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
