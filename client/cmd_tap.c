/* client/cmd_tap.c: tap and record, the two users of the daemon's raw tap ("subscribe" with
 * "tap":true, docs/PROTOCOL.md): every set, rotate and delete the daemon applies, the moment it
 * applies it. tap prints each entry on one line, as redis-cli MONITOR does; record writes them
 * to a file as NDJSON (a header line, then each entry exactly as the daemon sent it) for
 * replay (cmd_replay.c). Both run a session (session.h) until Ctrl-C, --count entries or
 * --duration seconds. */
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cJSON.h>

#include "cmd.h"
#include "output.h"
#include "report.h"
#include "session.h"

/* The version a record header carries when stats did not say (an older daemon). */
#define TAP_VERSION_UNKNOWN "unknown"

struct tapper {
    const struct cli_args *a;
    FILE *out;         /* stdout, or record's file */
    const char *path;  /* record's FILE, for messages; NULL for tap */
    uint64_t entries;  /* entries printed or written */
    uint64_t dropped;  /* entries the daemon said it dropped (its --tap-rate) */
    bool write_failed; /* record: the file could not be written (said so) */
};

/* ---- Printing -------------------------------------------------------------------------- */

static void put_num(FILE *f, double v)
{
    char num[OUT_NUM_MAX];
    out_num(num, v);
    fprintf(f, " %s", num);
}

/* " tau_ms T" or " delay_ms D|auto": an own setting of the entry's object (none where KEEP). */
static void put_setting(FILE *f, const char *key, enum msg_setting kind, double ms)
{
    if (kind == MSG_SETTING_KEEP)
        return;
    fprintf(f, " %s", key);
    if (kind == MSG_SETTING_AUTO)
        fputs(" auto", f);
    else
        put_num(f, ms);
}

/* ARRIVAL SOURCE KEY KIND NAME [W X Y Z [p X Y Z] parent P mode M [tau_ms T] [delay_ms D]]
 * [seq S] [t T] [teleport] [dropped D]: the fields in the order of the entry, every number
 * exact. */
static void print_entry(FILE *f, const struct msg_reply *r)
{
    static const char *const kinds[] = {
        [MSG_OP_SET] = "set", [MSG_OP_ROTATE] = "rotate", [MSG_OP_DELETE] = "delete"};
    char arrival[OUT_NUM_MAX];
    out_num(arrival, r->entry.arrival);
    fprintf(f, "%s ", arrival);
    /* the source and key are the daemon's text, not checked names: escaped for the terminal */
    out_text(f, r->entry.source, strlen(r->entry.source));
    fputc(' ', f);
    if (r->entry.has_key)
        out_text(f, r->entry.key, strlen(r->entry.key));
    else
        fputc('-', f);
    fprintf(f, " %s %.*s", kinds[r->entry.kind], (int)r->name_len, r->name);
    if (r->entry.kind != MSG_OP_DELETE) {
        const double q[4] = {r->q.w, r->q.x, r->q.y, r->q.z};
        for (size_t i = 0; i < 4; i++)
            put_num(f, q[i]);
        if (r->entry.has_p) {
            fputs(" p", f);
            put_num(f, r->p.x), put_num(f, r->p.y), put_num(f, r->p.z);
        }
        fprintf(f, " parent %s mode %s", r->has_parent ? r->parent : "-", msg_mode_name(r->mode));
        put_setting(f, "tau_ms", r->smoothing.tau, r->smoothing.tau_ms);
        put_setting(f, "delay_ms", r->smoothing.delay, r->smoothing.delay_ms);
    }
    if (r->has_seq)
        fprintf(f, " seq %u", (unsigned)r->seq);
    if (r->entry.has_t) {
        fputs(" t", f);
        put_num(f, r->entry.t);
    }
    if (r->entry.teleport)
        fputs(" teleport", f);
    if (r->entry.dropped)
        fprintf(f, " dropped %llu", (unsigned long long)r->entry.dropped);
    fputc('\n', f);
}

/* A recording's line: the entry as the daemon sent it, unless it holds a control byte (JSON
 * whitespace between tokens, or a hostile daemon's): then cJSON's compact form of the same
 * entry, so that every line is one line of valid JSON that replay reads. */
static void record_line(FILE *f, const char *buf, size_t len)
{
    bool plain = true;
    for (size_t i = 0; i < len && plain; i++)
        plain = (unsigned char)buf[i] >= 0x20;
    if (plain) {
        fwrite(buf, 1, len, f);
        fputc('\n', f);
        return;
    }
    cJSON *j = cJSON_ParseWithLength(buf, len);
    char *text = j ? cJSON_PrintUnformatted(j) : NULL;
    if (text) {
        fputs(text, f);
        fputc('\n', f);
    }
    cJSON_free(text);
    cJSON_Delete(j);
}

/* ---- The session ----------------------------------------------------------------------- */

static void on_entry(struct session *s, const char *buf, size_t len, const struct msg_reply *hdr,
                     void *ctx)
{
    struct tapper *t = ctx;
    if (hdr->op != MSG_REPLY_TAP) /* a state frame meant for an earlier subscription */
        return;
    t->dropped += hdr->entry.dropped;
    if (t->path)
        record_line(t->out, buf, len);
    else if (t->a->json)
        out_raw_line(t->out, buf, len);
    else
        print_entry(t->out, hdr);
    t->entries++;
    if (t->path == NULL && fflush(t->out) != 0) { /* tap's reader is gone: end cleanly */
        session_stop(s, CLI_OK);
        return;
    }
    if (ferror(t->out)) {
        if (t->path) {
            perror(t->path);
            t->write_failed = true;
        }
        session_stop(s, t->path ? CLI_EDAEMON : CLI_OK);
        return;
    }
    if (t->a->count && t->entries == t->a->count)
        session_stop(s, CLI_OK);
}

/* Runs the tap session on an open connection; a's GLOBs start at pos[glob_first]. */
static int run_tap(struct conn *c, const struct cli_args *a, int glob_first, struct tapper *t)
{
    struct cli_args ta = *a;
    struct session s;
    ta.tap = true;
    ta.glob_first = glob_first;
    return session_run(&s, c, &ta, on_entry, t);
}

int cmd_tap(const struct cli_args *args)
{
    struct conn c;
    struct tapper t = {.a = args, .out = stdout};
    int rc = cli_connect(args, &c);
    if (rc == CLI_OK)
        rc = run_tap(&c, args, 0, &t);
    if (args->verbose)
        fprintf(stderr, "orientctl: tap printed %llu entries (%llu dropped by the daemon)\n",
                (unsigned long long)t.entries, (unsigned long long)t.dropped);
    conn_close(&c);
    return rc;
}

/* ---- record ---------------------------------------------------------------------------- */

static void on_version(void *ctx, const char *key, const char *value)
{
    if (strcmp(key, "version") == 0)
        snprintf(ctx, 32, "%s", value);
}

/* The daemon's version from stats (32 bytes at most): the header says what recorded it. */
static int daemon_version(struct conn *c, char version[32])
{
    char *reply = malloc(MSG_DATAGRAM_MAX);
    struct msg_request req = {.op = MSG_OP_STATS};
    struct msg_reply rep;
    size_t len = 0;
    if (reply == NULL) {
        fprintf(stderr, "orientctl: out of memory\n");
        return CLI_ENOREPLY;
    }
    enum conn_result r = conn_call(c, &req, reply, MSG_DATAGRAM_MAX, &len, &rep);
    int rc = CLI_OK;
    if (r != CONN_REPLY) {
        report_no_reply(c, r, "stats");
        rc = CLI_ENOREPLY;
    } else if (rep.op != MSG_REPLY_STATS) {
        report_error(&rep);
        rc = CLI_EDAEMON;
    } else {
        struct msg_reply_handlers h = {.ctx = version, .stat_text = on_version};
        const char *detail = NULL;
        snprintf(version, 32, "%s", TAP_VERSION_UNKNOWN);
        (void)msg_parse_reply(reply, len, &rep, &h, &detail); /* parsed once already: it reads */
    }
    free(reply);
    return rc;
}

/* {"orientd_record":1,"date":..,"version":..,"host":..,"port":..,"globs":[..]} */
static bool write_header(FILE *f, const struct cli_args *a, const struct conn *c,
                         const char *version)
{
    char date[32];
    time_t now = time(NULL);
    struct tm tm;
    strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", gmtime_r(&now, &tm));
    cJSON *o = cJSON_CreateObject();
    cJSON *globs = cJSON_CreateArray();
    if (!o || !globs) {
        cJSON_Delete(o);
        cJSON_Delete(globs);
        return false;
    }
    cJSON_AddNumberToObject(o, "orientd_record", 1);
    cJSON_AddStringToObject(o, "date", date);
    cJSON_AddStringToObject(o, "version", version);
    cJSON_AddStringToObject(o, "host", c->host);
    cJSON_AddNumberToObject(o, "port", c->port);
    for (int i = 1; i < a->npos; i++)
        cJSON_AddItemToArray(globs, cJSON_CreateString(a->pos[i]));
    cJSON_AddItemToObject(o, "globs", globs);
    return out_json_line(f, o); /* frees o */
}

int cmd_record(const struct cli_args *args)
{
    struct conn c;
    char version[32];
    const char *path = args->pos[0];
    bool to_stdout = strcmp(path, "-") == 0;
    struct tapper t = {.a = args, .path = path};
    int rc = cli_connect(args, &c);
    if (rc == CLI_OK)
        rc = daemon_version(&c, version);
    if (rc == CLI_OK) {
        t.out = to_stdout ? stdout : fopen(path, "w");
        if (t.out == NULL) {
            perror(path);
            rc = CLI_EUSAGE;
        }
    }
    if (rc == CLI_OK && !write_header(t.out, args, &c, version)) {
        perror(path);
        rc = CLI_EDAEMON;
    }
    if (rc == CLI_OK)
        rc = run_tap(&c, args, 1, &t);
    if (t.out && (fflush(t.out) != 0 || (!to_stdout && fclose(t.out) != 0)) && !t.write_failed) {
        perror(path);
        rc = rc == CLI_OK ? CLI_EDAEMON : rc;
    }
    conn_close(&c);
    if (t.out)
        fprintf(stderr, "orientctl: recorded %llu updates to %s%s", (unsigned long long)t.entries,
                to_stdout ? "standard output" : path, t.dropped ? "" : "\n");
    if (t.out && t.dropped)
        fprintf(stderr, "; the daemon's --tap-rate dropped %llu more (not in the recording)\n",
                (unsigned long long)t.dropped);
    return rc;
}
