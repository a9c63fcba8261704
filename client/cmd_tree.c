/* client/cmd_tree.c: tree: the transform tree of the matching objects, like tf2_tools
 * view_frames but as text: one line per object, roots first, children indented under their
 * parents, siblings by name.
 *
 * The names, parents and local poses come from one subscription in local space: its first
 * frame is full, and a full frame of local poses names the parent of every object that has one,
 * so one frame is the whole tree, consistent at one tick (list and a get per object would be
 * one round trip per object, and not a snapshot). tree collects every part of a full frame (a
 * part lost: the next keyframe, at most a second later, is collected instead), then
 * unsubscribes, sorts (forest.h) and prints. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cmd.h"
#include "forest.h"
#include "output.h"
#include "session.h"

/* Narrowest name column, as watch's. */
#define TREE_NAME_WIDTH 16
/* Levels indented, at two spaces each: orientd's depth limit; a deeper one (a daemon that lies)
 * is printed at this indentation. */
#define TREE_INDENT_MAX MSG_DEPTH_MAX

struct tree {
    struct forest forest;
    uint64_t tick;     /* the full frame being collected */
    uint32_t parts;    /* ...its parts */
    uint32_t got;      /* ...the parts received */
    uint8_t *got_part; /* ...which (parts bytes); NULL before the first */
    bool complete, oom, malformed;
};

static void tree_on_object(void *ctx, const struct msg_frame_entry *e)
{
    struct tree *t = ctx;
    if (forest_add(&t->forest, e) != 0)
        t->oom = true;
}

/* Starts collecting the full frame hdr belongs to. False when out of memory. */
static bool tree_restart(struct tree *t, const struct msg_reply *hdr, uint32_t parts)
{
    forest_clear(&t->forest);
    free(t->got_part);
    t->got_part = calloc(parts, 1);
    t->tick = hdr->tick;
    t->parts = parts;
    t->got = 0;
    return t->got_part != NULL;
}

static void tree_on_frame(struct session *s, const char *buf, size_t len,
                          const struct msg_reply *hdr, void *ctx)
{
    struct tree *t = ctx;
    struct msg_reply rep;
    struct msg_reply_handlers h = {.ctx = t, .object = tree_on_object};
    uint32_t parts = hdr->parts ? hdr->parts : 1;
    if (!hdr->full) /* a delta carries only what changed */
        return;
    if ((!t->got_part || hdr->tick != t->tick || parts != t->parts) &&
        !tree_restart(t, hdr, parts)) {
        t->oom = true;
    } else if (hdr->part < parts && !t->got_part[hdr->part]) {
        t->got_part[hdr->part] = 1;
        t->got++;
        if (msg_parse_reply(buf, len, &rep, &h, NULL) != MSG_OK)
            t->malformed = true;
    }
    if (t->oom || t->malformed) {
        session_stop(s, CLI_EDAEMON);
    } else if (t->got == t->parts) {
        t->complete = true;
        session_stop(s, CLI_OK);
    }
}

static void print_human(const struct forest *f)
{
    int width = TREE_NAME_WIDTH;
    for (size_t i = 0; i < f->n; i++) {
        uint32_t d = f->nodes[i].depth < TREE_INDENT_MAX ? f->nodes[i].depth : TREE_INDENT_MAX;
        int w = 2 * (int)d + (int)strlen(f->nodes[i].name);
        width = w > width ? w : width;
    }
    for (size_t i = 0; i < f->n; i++) {
        const struct forest_node *o = &f->nodes[i];
        uint32_t d = o->depth < TREE_INDENT_MAX ? o->depth : TREE_INDENT_MAX;
        double p[3] = {o->p.x, o->p.y, o->p.z};
        printf("%*s%-*s ", 2 * (int)d, "", width - 2 * (int)d, o->name);
        if (o->orphan) {
            out_nums_padded(stdout, p, 3, OUT_NUM_WIDTH);
            printf(" parent=%s\n", o->parent); /* valid names: msg_parse_reply checked them */
        } else {
            out_nums(stdout, p, 3, OUT_NUM_WIDTH);
            fputc('\n', stdout);
        }
    }
}

static bool print_json(const struct forest *f)
{
    cJSON *root = cJSON_CreateObject();
    cJSON *objs = cJSON_AddArrayToObject(root, "objects");
    if (!objs) {
        cJSON_Delete(root);
        return false;
    }
    for (size_t i = 0; i < f->n; i++) {
        const struct forest_node *o = &f->nodes[i];
        cJSON *e = cJSON_CreateObject();
        if (!e || !cJSON_AddItemToArray(objs, e)) {
            cJSON_Delete(e);
            cJSON_Delete(root);
            return false;
        }
        cJSON_AddStringToObject(e, "name", o->name);
        if (o->parent[0])
            cJSON_AddStringToObject(e, "parent", o->parent);
        else
            cJSON_AddNullToObject(e, "parent");
        cJSON_AddNumberToObject(e, "depth", o->depth);
        cJSON_AddItemToObject(e, "p", out_json_vec3(o->p));
        cJSON_AddItemToObject(e, "q", out_json_quat(o->q));
    }
    return out_json_line(stdout, root);
}

/* What the subscription ended with: the exit status, with its message. */
static int tree_result(const struct tree *t, int rc, int verbose)
{
    if (t->oom) {
        fprintf(stderr, "orientctl: tree: out of memory\n");
        return CLI_ENOREPLY;
    }
    if (t->malformed) {
        fprintf(stderr, "orientctl: tree: malformed frame\n");
        return CLI_EDAEMON;
    }
    if (rc == CLI_OK && !t->complete) {
        fprintf(stderr, "orientctl: tree: no whole full frame within %d s\n", CLI_TREE_WAIT_S);
        return CLI_ENOREPLY;
    }
    if (rc == CLI_OK && verbose)
        fprintf(stderr,
                "orientctl: tree: %zu objects from the full frame of tick %llu (%u parts)\n",
                t->forest.n, (unsigned long long)t->tick, (unsigned)t->parts);
    return rc;
}

int cmd_tree(const struct cli_args *args)
{
    struct conn c;
    struct session s;
    struct tree t = {0};
    /* One subscription: local poses (so every parent is named), at the daemon's rate (so the
     * first frame comes at its next tick), ended by the first whole full frame or the wait. */
    struct cli_args sub = *args;
    sub.local = true;
    sub.velocity = false;
    sub.hz = 0;
    sub.duration = CLI_TREE_WAIT_S;
    forest_init(&t.forest);
    int rc = cli_connect(args, &c);
    if (rc == CLI_OK)
        rc = tree_result(&t, session_run(&s, &c, &sub, tree_on_frame, &t), args->verbose);
    conn_close(&c);
    if (rc == CLI_OK && forest_sort(&t.forest) != 0) {
        fprintf(stderr, "orientctl: tree: out of memory\n");
        rc = CLI_ENOREPLY;
    }
    if (rc == CLI_OK && args->json && !print_json(&t.forest)) {
        fprintf(stderr, "orientctl: tree: out of memory\n");
        rc = CLI_ENOREPLY;
    } else if (rc == CLI_OK && !args->json) {
        print_human(&t.forest);
    }
    forest_close(&t.forest);
    free(t.got_part);
    return rc;
}
