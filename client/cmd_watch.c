/* client/cmd_watch.c: watch: print every state frame of a subscription, one aligned line per
 * object (human: the orientation, then the position, parent and velocities an entry carries,
 * each labelled) or each datagram as received (NDJSON), until Ctrl-C, --count frames or
 * --duration seconds.
 *
 * A frame may come in several parts (datagrams) that share its tick; --count counts frames, so
 * the last frame is printed whole: the watch ends when its last part has arrived, or when a
 * part of a later frame shows up first (and is not printed). */
#include <stdio.h>
#include <string.h>

#include "cmd.h"
#include "output.h"
#include "session.h"

/* Narrowest name column: most names fit, so lines align from the first frame. */
#define WATCH_NAME_WIDTH 16

struct watch {
    const struct cli_args *a;
    uint64_t frames; /* frames (distinct ticks) started */
    uint64_t tick;   /* the current frame's tick */
    int name_width;  /* grows to the longest name seen so far, so columns stay aligned */
    const struct msg_reply *hdr;
};

/* The parent column of an entry: its parent's name, "-" for none, or NULL for no column. With
 * --local every entry has one (a root carries no "parent"); in world frames only the entries
 * that carry it (full frames, and changes of parent). */
static const char *parent_column(const struct watch *w, const struct msg_frame_entry *fe, int *len)
{
    *len = 1;
    if (fe->parent == MSG_PARENT_NAME) {
        *len = (int)fe->parent_len; /* a valid name: msg_parse_reply checked it */
        return fe->parent_name;
    }
    return fe->parent == MSG_PARENT_NONE || w->a->local ? "-" : NULL;
}

/* Prints a group of aligned columns; all but the line's last group are padded to full width. */
static void put_group(const char *label, const double *v, size_t n, bool last)
{
    if (label)
        printf(" %s ", label);
    if (last)
        out_nums(stdout, v, n, OUT_NUM_WIDTH);
    else
        out_nums_padded(stdout, v, n, OUT_NUM_WIDTH);
}

static void watch_on_object(void *ctx, const struct msg_frame_entry *fe)
{
    struct watch *w = ctx;
    quat q = fe->q;
    double v[7] = {q.w, q.x, q.y, q.z};
    size_t n = 4;
    vec3 e;
    if (w->a->show_euler[0] && quat_to_euler(w->a->show_euler, q, &e, NULL)) {
        double k = w->a->deg ? args_rad_to_deg(1.0) : 1.0;
        v[4] = e.x * k, v[5] = e.y * k, v[6] = e.z * k;
        n = 7;
    }
    int plen;
    const char *parent = parent_column(w, fe, &plen);
    double p[3] = {fe->p.x, fe->p.y, fe->p.z};
    double omega[3] = {fe->omega.x, fe->omega.y, fe->omega.z};
    double vel[3] = {fe->vel.x, fe->vel.y, fe->vel.z};
    /* A space after the name; out_nums gives non-negative numbers another, so signs align. */
    printf("%-8llu %-*.*s ", (unsigned long long)w->hdr->tick, w->name_width, (int)fe->name_len,
           fe->name);
    put_group(NULL, v, n, !fe->has_p && !parent && !fe->has_velocity);
    if (fe->has_p)
        put_group("p", p, 3, !parent && !fe->has_velocity);
    if (parent)
        printf(" parent %-*.*s", fe->has_velocity ? w->name_width : 0, plen, parent);
    if (fe->has_velocity) {
        put_group("omega", omega, 3, false);
        put_group("vel", vel, 3, true);
    }
    fputc('\n', stdout);
}

static void watch_on_removed(void *ctx, const char *name, size_t len)
{
    struct watch *w = ctx;
    printf("%-8llu %-*.*s removed\n", (unsigned long long)w->hdr->tick, w->name_width, (int)len,
           name);
}

static void watch_measure_object(void *ctx, const struct msg_frame_entry *fe)
{
    struct watch *w = ctx;
    if ((int)fe->name_len > w->name_width)
        w->name_width = (int)fe->name_len;
}

static void watch_measure_removed(void *ctx, const char *name, size_t len)
{
    struct msg_frame_entry fe = {.name = name, .name_len = len, .q = {1, 0, 0, 0}};
    watch_measure_object(ctx, &fe);
}

static void watch_print(struct watch *w, const char *buf, size_t len, const struct msg_reply *hdr)
{
    if (w->a->json) {
        out_raw_line(stdout, buf, len);
        return;
    }
    struct msg_reply rep;
    struct msg_reply_handlers measure = {
        .ctx = w, .object = watch_measure_object, .removed = watch_measure_removed};
    struct msg_reply_handlers h = {
        .ctx = w, .object = watch_on_object, .removed = watch_on_removed};
    const char *detail = NULL;
    w->hdr = hdr;
    /* A first pass sizes the name column, so the lines of one datagram align. */
    if (msg_parse_reply(buf, len, &rep, &measure, &detail) != MSG_OK ||
        msg_parse_reply(buf, len, &rep, &h, &detail) != MSG_OK)
        fprintf(stderr, "orientctl: watch: malformed frame: %s\n", detail ? detail : "");
}

static void watch_on_frame(struct session *s, const char *buf, size_t len,
                           const struct msg_reply *hdr, void *ctx)
{
    struct watch *w = ctx;
    uint64_t limit = w->a->count;
    if (w->frames == 0 || hdr->tick != w->tick) {
        if (limit && w->frames == limit) { /* a part of frame limit+1: stop before it */
            session_stop(s, CLI_OK);
            return;
        }
        w->frames++;
        w->tick = hdr->tick;
    }
    watch_print(w, buf, len, hdr);
    if (fflush(stdout) != 0 || ferror(stdout)) { /* the reader is gone: end cleanly */
        session_stop(s, CLI_OK);
        return;
    }
    if (limit && w->frames == limit && hdr->part + 1 >= hdr->parts)
        session_stop(s, CLI_OK);
}

int cmd_watch(const struct cli_args *args)
{
    struct conn c;
    struct session s;
    struct watch w = {.a = args, .name_width = WATCH_NAME_WIDTH};
    int rc = cli_connect(args, &c);
    if (rc != CLI_OK) {
        conn_close(&c);
        return rc;
    }
    rc = session_run(&s, &c, args, watch_on_frame, &w);
    if (args->verbose)
        fprintf(stderr, "orientctl: watch received %llu frames\n", (unsigned long long)w.frames);
    conn_close(&c);
    return rc;
}
