/* proto/msg_frame.c: the state-frame writer, on the hot path (one frame per tick per
 * subscriber group), so it writes bytes directly: no cJSON, no printf, no allocation.
 *
 * Each part is {head}{i},{NNNNN}],"objects":[...],"removed":[...]} in its own payload-sized slot
 * of the caller's arena. The part count n is unknown until the end, so 8 bytes are reserved
 * after "i," and msg_frame_end writes n there and moves the rest of the part left over the
 * unused bytes (one memmove of at most a payload per part). Before each entry the writer keeps
 * room for the part's closing bytes, so closing never fails. */
#include "msg.h"

#include <string.h>

#include "numfmt.h"

#define PART_N_WIDTH 8 /* digits of MSG_PARTS_MAX */
_Static_assert(MSG_PARTS_MAX < 100000000, "n fits its PART_N_WIDTH reserved digits");
static const char objects_open[] = "],\"objects\":[";
static const char tail_objects[] = "],\"removed\":[]}"; /* closing a part inside objects */
static const char tail_removed[] = "]}";                /* closing a part inside removed */
static const char removed_open[] = "],\"removed\":[";
/* An object entry: {"name":"N","q":[w,x,y,z],"p":[x,y,z],"parent":"P","omega":[x,y,z],
 * "vel":[x,y,z]}, with the widest numbers numfmt writes and the longest parent. */
#define ENTRY_FIXED                                                                                \
    (sizeof "{\"name\":\"\",\"q\":[,,,],\"p\":[,,],\"parent\":\"\",\"omega\":[,,],\"vel\":[,,]}" - \
     1)
#define ENTRY_MAX(len) ((len) + ENTRY_FIXED + MSG_NAME_MAX + 13 * NUMFMT_MAX)

/* The longest part header: {"op":"state","tick":<u64>,"t":<number>,"full":false,"part":[<i>,
 * <n reserved>],"objects":[ ; and the longest closing. */
#define HEAD_MAX                                                                                   \
    (sizeof "{\"op\":\"state\",\"tick\":,\"t\":,\"full\":false,\"part\":[," - 1 + 2 * NUMFMT_MAX + \
     NUMFMT_MAX + PART_N_WIDTH + sizeof objects_open - 1)
_Static_assert(HEAD_MAX + ENTRY_MAX(MSG_NAME_MAX) + sizeof tail_objects - 1 <= MSG_PAYLOAD_MIN,
               "the largest entry fits an empty part of the smallest payload");

static size_t tail_len(const struct msg_frame_writer *w)
{
    return w->in_removed ? sizeof tail_removed - 1 : sizeof tail_objects - 1;
}

static char *part_base(const struct msg_frame_writer *w, size_t i)
{
    return w->arena + i * w->payload;
}

/* Starts part number w->nparts: head, index, reserved n, and the open objects array. */
static bool start_part(struct msg_frame_writer *w)
{
    if (w->nparts >= w->max_parts)
        return false;
    char *p = part_base(w, w->nparts);
    memcpy(p, w->head, w->head_len);
    size_t len = w->head_len;
    len += numfmt_u64(p + len, w->nparts);
    p[len++] = ',';
    memset(p + len, ' ', PART_N_WIDTH);
    len += PART_N_WIDTH;
    memcpy(p + len, objects_open, sizeof objects_open - 1);
    len += sizeof objects_open - 1;
    w->nparts++;
    w->len = len;
    w->count = 0;
    w->part_entries = 0;
    if (w->in_removed) {
        memcpy(p + len, removed_open, sizeof removed_open - 1);
        w->len += sizeof removed_open - 1;
    }
    return true;
}

static void close_part(struct msg_frame_writer *w)
{
    char *p = part_base(w, w->nparts - 1);
    size_t n = tail_len(w);
    memcpy(p + w->len, w->in_removed ? tail_removed : tail_objects, n);
    w->part_len[w->nparts - 1] = w->len + n;
}

void msg_frame_begin(struct msg_frame_writer *w, char *arena, size_t payload, size_t max_parts,
                     size_t *part_len, uint64_t tick, double t, bool full)
{
    w->arena = arena;
    w->payload = payload;
    w->max_parts = max_parts > MSG_PARTS_MAX ? MSG_PARTS_MAX : max_parts;
    w->part_len = part_len;
    w->nparts = 0;
    w->n_objects = w->n_removed = 0;
    w->in_removed = false;
    w->ok = arena != NULL && part_len != NULL && payload >= MSG_PAYLOAD_MIN && max_parts > 0;

    char *h = w->head;
    size_t n = 0;
    static const char h0[] = "{\"op\":\"state\",\"tick\":";
    memcpy(h + n, h0, sizeof h0 - 1);
    n += sizeof h0 - 1;
    n += numfmt_u64(h + n, tick);
    memcpy(h + n, ",\"t\":", 5);
    n += 5;
    n += numfmt_fixed(h + n, t, 9);
    static const char ht[] = ",\"full\":true,\"part\":[";
    static const char hf[] = ",\"full\":false,\"part\":[";
    memcpy(h + n, full ? ht : hf, full ? sizeof ht - 1 : sizeof hf - 1);
    n += full ? sizeof ht - 1 : sizeof hf - 1;
    w->head_len = n;
    if (w->ok)
        w->ok = start_part(w);
}

static char *put_lit(char *p, const char *s, size_t n)
{
    memcpy(p, s, n);
    return p + n;
}

/* [x,y,z] in fixed point with MSG_POS_DECIMALS. */
static char *put_vec3(char *p, vec3 v)
{
    *p++ = '[';
    p += numfmt_fixed(p, v.x, MSG_POS_DECIMALS);
    *p++ = ',';
    p += numfmt_fixed(p, v.y, MSG_POS_DECIMALS);
    *p++ = ',';
    p += numfmt_fixed(p, v.z, MSG_POS_DECIMALS);
    *p++ = ']';
    return p;
}

/* Writes one object entry at dst; returns its length (at most ENTRY_MAX(e->name_len)). */
static size_t write_entry(char *dst, const struct msg_frame_entry *e)
{
    char *p = put_lit(dst, "{\"name\":\"", 9);
    p = put_lit(p, e->name, e->name_len);
    p = put_lit(p, "\",\"q\":[", 7);
    p += numfmt_unit(p, e->q.w);
    *p++ = ',';
    p += numfmt_unit(p, e->q.x);
    *p++ = ',';
    p += numfmt_unit(p, e->q.y);
    *p++ = ',';
    p += numfmt_unit(p, e->q.z);
    *p++ = ']';
    if (e->has_p)
        p = put_vec3(put_lit(p, ",\"p\":", 5), e->p);
    if (e->parent == MSG_PARENT_NONE) {
        p = put_lit(p, ",\"parent\":null", 14);
    } else if (e->parent == MSG_PARENT_NAME) {
        p = put_lit(p, ",\"parent\":\"", 11);
        p = put_lit(p, e->parent_name, e->parent_len);
        *p++ = '"';
    }
    if (e->has_velocity) {
        p = put_vec3(put_lit(p, ",\"omega\":", 9), e->omega);
        p = put_vec3(put_lit(p, ",\"vel\":", 7), e->vel);
    }
    *p++ = '}';
    return (size_t)(p - dst);
}

/* Makes room for `need` more bytes (comma included by the caller when count > 0), starting a
 * new part if the current one is full. Returns false when the arena is full. */
static bool room(struct msg_frame_writer *w, size_t need)
{
    if (w->len + (w->count > 0) + need + tail_len(w) <= w->payload)
        return true;
    if (w->part_entries == 0)
        return false; /* does not fit an empty part: cannot happen for valid names */
    close_part(w);
    if (!start_part(w)) {
        w->ok = false;
        return false;
    }
    return w->len + need + tail_len(w) <= w->payload;
}

bool msg_frame_add_object(struct msg_frame_writer *w, const char *name, size_t len, quat q)
{
    struct msg_frame_entry e = {.name = name, .name_len = len, .q = q};
    return msg_frame_add(w, &e);
}

bool msg_frame_add(struct msg_frame_writer *w, const struct msg_frame_entry *e)
{
    if (!w->ok || w->in_removed || e->name_len == 0 || e->name_len > MSG_NAME_MAX ||
        (e->parent == MSG_PARENT_NAME && (e->parent_len == 0 || e->parent_len > MSG_NAME_MAX)))
        return false;
    char tmp[ENTRY_MAX(MSG_NAME_MAX)];
    size_t need = ENTRY_MAX(e->name_len);
    char *p = part_base(w, w->nparts - 1) + w->len + (w->count > 0);
    bool direct = w->len + (w->count > 0) + need + tail_len(w) <= w->payload;
    /* near the end of a part the exact length decides, so write it aside first */
    size_t n = write_entry(direct ? p : tmp, e);
    if (!direct) {
        if (!room(w, n))
            return false;
        p = part_base(w, w->nparts - 1) + w->len + (w->count > 0);
        memcpy(p, tmp, n);
    }
    if (w->count > 0)
        p[-1] = ',';
    w->len += n + (w->count > 0);
    w->count++;
    w->part_entries++;
    w->n_objects++;
    return true;
}

bool msg_frame_add_removed(struct msg_frame_writer *w, const char *name, size_t len)
{
    if (!w->ok || len > MSG_NAME_MAX)
        return false;
    if (!w->in_removed) {
        /* the tail reserved room for ],"removed":[ ... ]} already */
        char *p = part_base(w, w->nparts - 1) + w->len;
        memcpy(p, removed_open, sizeof removed_open - 1);
        w->len += sizeof removed_open - 1;
        w->in_removed = true;
        w->count = 0;
    }
    if (!room(w, len + 2))
        return false;
    char *p = part_base(w, w->nparts - 1) + w->len;
    if (w->count > 0)
        *p++ = ',';
    *p++ = '"';
    memcpy(p, name, len);
    p[len] = '"';
    w->len += len + 2 + (w->count > 0);
    w->count++;
    w->part_entries++;
    w->n_removed++;
    return true;
}

size_t msg_frame_end(struct msg_frame_writer *w)
{
    if (w->nparts == 0)
        return 0;
    close_part(w);
    char digits[NUMFMT_MAX];
    size_t nd = numfmt_u64(digits, w->nparts);
    for (size_t i = 0; i < w->nparts; i++) {
        char *p = part_base(w, i);
        char idx[NUMFMT_MAX];
        size_t at = w->head_len + numfmt_u64(idx, i) + 1;
        memcpy(p + at, digits, nd);
        size_t gap = PART_N_WIDTH - nd;
        memmove(p + at + nd, p + at + PART_N_WIDTH, w->part_len[i] - at - PART_N_WIDTH);
        w->part_len[i] -= gap;
    }
    return w->nparts;
}
