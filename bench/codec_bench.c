/* codec_bench: the frame encoder of proto/msg.h alone, next to cJSON building and printing the
 * same frame, and quat_slerp (the smoothing step) over the same objects: the per-object floor
 * under the daemon's tick. Each figure is the median of several timed batches. */
#include "bench_clock.h"
#include "msg.h"
#include "quat.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Timed batches per figure; the median is reported (the machine is shared and noisy). */
#define CB_BATCHES 7
/* Each batch runs at least this long (default), so that clock resolution does not matter. */
#define CB_BATCH_MS_DEFAULT 30.0

typedef struct {
    size_t n;
    char (*names)[16];
    size_t *name_len;
    quat *q, *target, *out;
    char *arena;
    size_t *part_len;
    size_t max_parts;
} cb_frame;

static double cb_now_ns(void)
{
    return (double)bench_now_ns();
}

static int cb_cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Random unit quaternion from a seeded LCG: repeatable runs. */
static quat cb_quat(unsigned long long *seed)
{
    double v[4], len = 0;
    for (int i = 0; i < 4; i++) {
        *seed = *seed * 6364136223846793005ULL + 1442695040888963407ULL;
        v[i] = (double)(*seed >> 11) / 9007199254740992.0 - 0.5;
        len += v[i] * v[i];
    }
    len = sqrt(len);
    return (quat){v[0] / len, v[1] / len, v[2] / len, v[3] / len};
}

static size_t cb_encode(cb_frame *f, uint64_t tick)
{
    struct msg_frame_writer w;
    msg_frame_begin(&w, f->arena, MSG_PAYLOAD_DEFAULT, f->max_parts, f->part_len, tick, 12.5,
                    false);
    for (size_t i = 0; i < f->n; i++) {
        if (!msg_frame_add_object(&w, f->names[i], f->name_len[i], f->q[i])) {
            return 0;
        }
    }
    return msg_frame_end(&w);
}

static size_t cb_cjson(cb_frame *f, uint64_t tick, int formatted)
{
    cJSON *root = cJSON_CreateObject();
    cJSON_AddStringToObject(root, "op", "state");
    cJSON_AddNumberToObject(root, "tick", (double)tick);
    cJSON_AddNumberToObject(root, "t", 12.5);
    cJSON_AddBoolToObject(root, "full", 0);
    cJSON *objects = cJSON_AddArrayToObject(root, "objects");
    for (size_t i = 0; i < f->n; i++) {
        cJSON *o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "name", f->names[i]);
        double q[4] = {f->q[i].w, f->q[i].x, f->q[i].y, f->q[i].z};
        cJSON_AddItemToObject(o, "q", cJSON_CreateDoubleArray(q, 4));
        cJSON_AddItemToArray(objects, o);
    }
    cJSON_AddArrayToObject(root, "removed");
    char *text = formatted ? cJSON_Print(root) : cJSON_PrintUnformatted(root);
    size_t len = text != NULL ? strlen(text) : 0;
    free(text);
    cJSON_Delete(root);
    return len;
}

static double cb_slerp(cb_frame *f)
{
    double sink = 0;
    for (size_t i = 0; i < f->n; i++) {
        /* From the same start every time: a converging q would drift onto nlerp's cheaper path. */
        f->out[i] = quat_slerp(f->q[i], f->target[i], 0.01);
        sink += f->out[i].w;
    }
    return sink;
}

typedef enum { CB_ENCODER, CB_CJSON_PRINT, CB_CJSON_UNFORMATTED, CB_SLERP } cb_what;

/* Median over CB_BATCHES batches of the cost of one operation on the whole frame, in ns. */
static double cb_time(cb_frame *f, cb_what what, double batch_ns, size_t *out_len)
{
    double per[CB_BATCHES];
    volatile double sink = 0;
    for (int b = 0; b < CB_BATCHES; b++) {
        unsigned reps = 0;
        double start = cb_now_ns(), now = start;
        do {
            switch (what) {
            case CB_ENCODER:
                *out_len = cb_encode(f, reps);
                break;
            case CB_CJSON_PRINT:
                *out_len = cb_cjson(f, reps, 1);
                break;
            case CB_CJSON_UNFORMATTED:
                *out_len = cb_cjson(f, reps, 0);
                break;
            case CB_SLERP:
                sink += cb_slerp(f);
                break;
            }
            reps++;
            now = cb_now_ns();
        } while (now - start < batch_ns);
        per[b] = (now - start) / reps;
    }
    (void)sink;
    qsort(per, CB_BATCHES, sizeof per[0], cb_cmp);
    return per[CB_BATCHES / 2];
}

static void cb_free(cb_frame *f)
{
    free(f->names);
    free(f->name_len);
    free(f->q);
    free(f->target);
    free(f->out);
    free(f->arena);
    free(f->part_len);
}

static int cb_setup(cb_frame *f, size_t n)
{
    memset(f, 0, sizeof *f);
    f->n = n;
    /* An entry is under 90 bytes and a part holds at least 10: n / 10 + 2 parts always fit. */
    f->max_parts = n / 10 + 2;
    f->names = calloc(n, sizeof *f->names);
    f->name_len = calloc(n, sizeof *f->name_len);
    f->q = calloc(n, sizeof *f->q);
    f->target = calloc(n, sizeof *f->target);
    f->out = calloc(n, sizeof *f->out);
    f->arena = malloc(f->max_parts * MSG_PAYLOAD_DEFAULT);
    f->part_len = calloc(f->max_parts, sizeof *f->part_len);
    if (!f->names || !f->name_len || !f->q || !f->target || !f->out || !f->arena || !f->part_len) {
        cb_free(f);
        return -1;
    }
    unsigned long long seed = 42;
    for (size_t i = 0; i < n; i++) {
        f->name_len[i] = (size_t)snprintf(f->names[i], sizeof f->names[i], "obj/%06zu", i);
        f->q[i] = cb_quat(&seed);
        f->target[i] = cb_quat(&seed);
    }
    return 0;
}

int main(int argc, char **argv)
{
    long n = argc > 1 ? strtol(argv[1], NULL, 10) : 1000;
    double batch_ms = argc > 2 ? strtod(argv[2], NULL) : CB_BATCH_MS_DEFAULT;
    if (argc > 3 || n < 1 || n > 1000000 || !(batch_ms >= 0.1 && batch_ms <= 10000)) {
        fprintf(stderr, "usage: orient-codec-bench [OBJECTS [BATCH_MS]]\n"
                        "  OBJECTS 1..1000000 (default 1000), BATCH_MS 0.1..10000 (default 30)\n"
                        "Prints per-object ns of the frame encoder, cJSON and quat_slerp.\n");
        return 2;
    }
    double batch_ns = batch_ms * 1e6;
    cb_frame f;
    if (cb_setup(&f, (size_t)n) != 0) {
        fprintf(stderr, "orient-codec-bench: out of memory\n");
        return 1;
    }
    size_t parts = 0, printed = 0, unformatted = 0, ignored = 0;
    double enc = cb_time(&f, CB_ENCODER, batch_ns, &parts);
    size_t bytes = 0;
    for (size_t i = 0; i < parts; i++) {
        bytes += f.part_len[i];
    }
    double pr = cb_time(&f, CB_CJSON_PRINT, batch_ns, &printed);
    double un = cb_time(&f, CB_CJSON_UNFORMATTED, batch_ns, &unformatted);
    double sl = cb_time(&f, CB_SLERP, batch_ns, &ignored);
    int rc = parts == 0 ? 1 : 0;
    printf("objects=%ld parts=%zu bytes=%zu encoder_ns=%.2f cjson_print_ns=%.2f "
           "cjson_unformatted_ns=%.2f slerp_ns=%.2f cjson_bytes=%zu\n",
           n, parts, bytes, enc / (double)n, pr / (double)n, un / (double)n, sl / (double)n,
           printed);
    cb_free(&f);
    return rc;
}
