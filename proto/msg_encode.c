/* proto/msg_encode.c: the encoders of replies (daemon side) and requests (client side).
 *
 * Each writes one JSON object with jsonw.h into the caller's buffer and returns its exact
 * length, or 0 when it does not fit. A reply echoes the request's id from the JSON text kept
 * in struct msg_id, so it is never re-parsed or re-formatted here. */
#include "msg.h"

#include <math.h>
#include <string.h>

#include "jsonw.h"

static void put_id(struct jw *w, const struct msg_id *id)
{
    if (id == NULL || id->len == 0)
        return;
    jw_lit(w, ",\"id\":");
    jw_raw(w, id->text, id->len);
}

static void put_quat(struct jw *w, quat q)
{
    jw_quat4(w, q.w, q.x, q.y, q.z);
}

/* [x,y,z], each number exact (17 significant digits where needed): not for the frame path. */
static void put_vec3(struct jw *w, vec3 v)
{
    jw_raw(w, "[", 1);
    jw_double(w, v.x);
    jw_raw(w, ",", 1);
    jw_double(w, v.y);
    jw_raw(w, ",", 1);
    jw_double(w, v.z);
    jw_raw(w, "]", 1);
}

static void put_name(struct jw *w, const char *key, const char *name, size_t len)
{
    jw_lit(w, key);
    jw_raw(w, "\"", 1);
    jw_raw(w, name, len);
    jw_raw(w, "\"", 1);
}

size_t msg_encode_batch_ack(char *buf, size_t cap, const struct msg_id *id, uint32_t applied,
                            const struct msg_batch_failure *failed, size_t n)
{
    struct jw w;
    jw_init(&w, buf, cap);
    jw_lit(&w, "{\"op\":\"ack\",\"applied\":");
    jw_u64(&w, applied);
    jw_lit(&w, ",\"failures\":");
    jw_u64(&w, n);
    put_id(&w, id);
    jw_lit(&w, ",\"failed\":[");
    for (size_t i = 0; i < n && w.ok; i++) {
        /* one failure, kept only if it leaves room for the closing "]}" */
        size_t before = w.len;
        if (i > 0)
            jw_raw(&w, ",", 1);
        jw_raw(&w, "[", 1);
        jw_u64(&w, failed[i].index);
        jw_lit(&w, ",\"");
        jw_lit(&w, msg_err_name(failed[i].code));
        jw_lit(&w, "\"]");
        if (!w.ok || w.len + 2 > cap) {
            w.ok = before + 2 <= cap;
            w.len = before;
            break;
        }
    }
    jw_raw(&w, "]}", 2);
    return jw_done(&w);
}

size_t msg_encode_ack(char *buf, size_t cap, const struct msg_id *id, bool has_seq, uint32_t seq)
{
    struct jw w;
    jw_init(&w, buf, cap);
    jw_lit(&w, "{\"op\":\"ack\"");
    put_id(&w, id);
    if (has_seq) {
        jw_lit(&w, ",\"seq\":");
        jw_u64(&w, seq);
    }
    jw_raw(&w, "}", 1);
    return jw_done(&w);
}

size_t msg_encode_error(char *buf, size_t cap, enum msg_err code, const char *detail,
                        const struct msg_id *id)
{
    struct jw w;
    jw_init(&w, buf, cap);
    jw_lit(&w, "{\"op\":\"error\",\"code\":\"");
    jw_lit(&w, msg_err_name(code));
    jw_raw(&w, "\"", 1);
    if (detail != NULL) {
        jw_lit(&w, ",\"detail\":");
        jw_str(&w, detail, strlen(detail));
    }
    put_id(&w, id);
    jw_raw(&w, "}", 1);
    return jw_done(&w);
}

size_t msg_encode_object(char *buf, size_t cap, const struct msg_object_info *obj,
                         const struct msg_id *id)
{
    struct jw w;
    jw_init(&w, buf, cap);
    jw_lit(&w, "{\"op\":\"object\",\"name\":\"");
    jw_raw(&w, obj->name, obj->name_len);
    jw_lit(&w, "\",\"q\":");
    put_quat(&w, obj->q);
    jw_lit(&w, ",\"p\":");
    put_vec3(&w, obj->p);
    jw_lit(&w, ",\"target\":");
    put_quat(&w, obj->target);
    jw_lit(&w, ",\"target_p\":");
    put_vec3(&w, obj->target_p);
    jw_lit(&w, ",\"world_q\":");
    put_quat(&w, obj->world_q);
    jw_lit(&w, ",\"world_p\":");
    put_vec3(&w, obj->world_p);
    if (obj->parent != NULL)
        put_name(&w, ",\"parent\":", obj->parent, obj->parent_len);
    else
        jw_lit(&w, ",\"parent\":null");
    jw_lit(&w, ",\"children\":");
    jw_u64(&w, obj->children);
    jw_lit(&w, ",\"omega\":");
    put_vec3(&w, obj->omega);
    jw_lit(&w, ",\"vel\":");
    put_vec3(&w, obj->vel);
    jw_lit(&w, ",\"age\":");
    jw_fixed(&w, obj->age, 6);
    jw_lit(&w, ",\"updates\":");
    jw_u64(&w, obj->updates);
    jw_lit(&w, ",\"mode\":\"");
    jw_lit(&w, msg_mode_name(obj->mode));
    jw_lit(&w, "\",\"tau_ms\":");
    jw_double(&w, obj->tau_ms);
    jw_lit(&w, ",\"delay_ms\":");
    jw_fixed(&w, obj->delay_ms, 3);
    jw_lit(&w, obj->delay_auto ? ",\"delay\":\"auto\"" : ",\"delay\":\"fixed\"");
    if (obj->delay_auto && isfinite(obj->interval_ms) && isfinite(obj->spread_ms)) {
        jw_lit(&w, ",\"interval_ms\":");
        jw_fixed(&w, obj->interval_ms, 3);
        jw_lit(&w, ",\"spread_ms\":");
        jw_fixed(&w, obj->spread_ms, 3);
    }
    put_id(&w, id);
    jw_raw(&w, "}", 1);
    return jw_done(&w);
}

/* ---- names ------------------------------------------------------------------------------ */

/* Bytes the longest ending needs: ],"more":false,"next":"<name>","id":<id>} */
static size_t names_tail(const struct msg_names_writer *w)
{
    size_t n = sizeof "],\"more\":false,\"next\":\"\"}" - 1 + MSG_NAME_MAX;
    if (w->id != NULL && w->id->len > 0)
        n += sizeof ",\"id\":" - 1 + w->id->len;
    return n;
}

void msg_names_begin(struct msg_names_writer *w, char *buf, size_t cap, const struct msg_id *id)
{
    static const char head[] = "{\"op\":\"names\",\"names\":[";
    w->buf = buf;
    w->cap = cap;
    w->id = id;
    w->count = 0;
    w->len = sizeof head - 1;
    w->ok = buf != NULL && cap >= w->len + names_tail(w);
    if (w->ok)
        memcpy(buf, head, w->len);
}

bool msg_names_add(struct msg_names_writer *w, const char *name, size_t len)
{
    size_t need = len + 2 + (w->count > 0);
    if (!w->ok || w->cap - w->len < need + names_tail(w))
        return false;
    char *p = w->buf + w->len;
    if (w->count > 0)
        *p++ = ',';
    *p++ = '"';
    memcpy(p, name, len);
    p[len] = '"';
    w->len += need;
    w->count++;
    return true;
}

/* Both endings: the cursor is written only when next is given (it implies more). */
static size_t names_close(struct msg_names_writer *w, bool more, const char *next, size_t len)
{
    if (!w->ok || (next != NULL && !msg_name_valid(next, len)))
        return 0;
    struct jw j;
    jw_init(&j, w->buf, w->cap);
    j.len = w->len;
    jw_lit(&j, more ? "],\"more\":true" : "],\"more\":false");
    if (next != NULL) {
        jw_lit(&j, ",\"next\":\"");
        jw_raw(&j, next, len);
        jw_raw(&j, "\"", 1);
    }
    put_id(&j, w->id);
    jw_raw(&j, "}", 1);
    return jw_done(&j);
}

size_t msg_names_end(struct msg_names_writer *w, bool more)
{
    return names_close(w, more, NULL, 0);
}

size_t msg_names_end_next(struct msg_names_writer *w, const char *next, size_t next_len)
{
    return names_close(w, true, next, next_len);
}

/* ---- stats, pong, subscribed, challenge ------------------------------------------------- */

size_t msg_encode_stats(char *buf, size_t cap, const struct msg_stat *stats, size_t n,
                        const struct msg_id *id)
{
    struct jw w;
    jw_init(&w, buf, cap);
    jw_lit(&w, "{\"op\":\"stats\"");
    bool first = false; /* true right after a BEGIN: no comma before the first member */
    int depth = 0;
    for (size_t i = 0; i < n && w.ok; i++) {
        const struct msg_stat *s = &stats[i];
        if (s->kind == MSG_STAT_END) {
            if (depth == 0)
                return 0;
            depth--;
            jw_raw(&w, "}", 1);
            first = false;
            continue;
        }
        if (!first)
            jw_raw(&w, ",", 1);
        jw_str(&w, s->key, strlen(s->key));
        jw_raw(&w, ":", 1);
        first = false;
        if (s->kind == MSG_STAT_BEGIN) {
            jw_raw(&w, "{", 1);
            depth++;
            first = true;
        } else if (s->kind == MSG_STAT_U64) {
            jw_u64(&w, s->v.u);
        } else if (s->kind == MSG_STAT_STR) {
            if (s->v.s != NULL)
                jw_str(&w, s->v.s, strlen(s->v.s));
            else
                jw_lit(&w, "null");
        } else if (s->kind == MSG_STAT_BOOL) {
            if (s->v.b)
                jw_lit(&w, "true");
            else
                jw_lit(&w, "false");
        } else {
            jw_double(&w, s->v.d);
        }
    }
    if (depth != 0)
        return 0;
    put_id(&w, id);
    jw_raw(&w, "}", 1);
    return jw_done(&w);
}

size_t msg_encode_pong(char *buf, size_t cap, double t, const struct msg_id *id)
{
    struct jw w;
    jw_init(&w, buf, cap);
    jw_lit(&w, "{\"op\":\"pong\",\"t\":");
    jw_fixed(&w, t, 9);
    put_id(&w, id);
    jw_raw(&w, "}", 1);
    return jw_done(&w);
}

size_t msg_encode_subscribed(char *buf, size_t cap, double expires, double hz, uint32_t every,
                             const struct msg_id *id)
{
    struct jw w;
    jw_init(&w, buf, cap);
    jw_lit(&w, "{\"op\":\"subscribed\",\"expires\":");
    jw_double(&w, expires);
    jw_lit(&w, ",\"hz\":");
    jw_double(&w, hz);
    jw_lit(&w, ",\"every\":");
    jw_u64(&w, every);
    put_id(&w, id);
    jw_raw(&w, "}", 1);
    return jw_done(&w);
}

size_t msg_encode_tap_subscribed(char *buf, size_t cap, double expires, double rate,
                                 const struct msg_id *id)
{
    struct jw w;
    jw_init(&w, buf, cap);
    jw_lit(&w, "{\"op\":\"subscribed\",\"expires\":");
    jw_double(&w, expires);
    jw_lit(&w, ",\"tap\":true,\"rate\":");
    jw_double(&w, rate);
    put_id(&w, id);
    jw_raw(&w, "}", 1);
    return jw_done(&w);
}

/* A number exactly, its sign too (numfmt_double writes -0.0 as "0", right for people and wrong
 * for a recording that must replay to the last bit), in one snprintf: the tap writes ten of
 * them for every update. */
static void put_num(struct jw *w, double v)
{
    char t[NUMFMT_MAX];
    size_t n = numfmt_exact(t, v);
    jw_raw(w, t, n);
}

/* ,"key":[a,b,c] with every component exact */
static void put_exact(struct jw *w, const char *key, const double *v, int n)
{
    jw_lit(w, key);
    jw_raw(w, "[", 1);
    for (int i = 0; i < n; i++) {
        if (i > 0)
            jw_raw(w, ",", 1);
        put_num(w, v[i]);
    }
    jw_raw(w, "]", 1);
}

/* ,"tau_ms":T and ,"delay_ms":D|"auto"|null, each only where it is not KEEP; numbers exact. */
static void put_setting(struct jw *w, const char *key, enum msg_setting kind, double ms)
{
    if (kind == MSG_SETTING_KEEP)
        return;
    jw_lit(w, key);
    if (kind == MSG_SETTING_VALUE)
        put_num(w, ms);
    else
        jw_lit(w, kind == MSG_SETTING_AUTO ? "\"auto\"" : "null");
}

static void put_smoothing(struct jw *w, const struct msg_smoothing *s)
{
    put_setting(w, ",\"tau_ms\":", s->tau, s->tau_ms);
    put_setting(w, ",\"delay_ms\":", s->delay, s->delay_ms);
}

size_t msg_encode_tap(char *buf, size_t cap, const struct msg_tap_info *e)
{
    struct jw w;
    jw_init(&w, buf, cap);
    jw_lit(&w, "{\"op\":\"tap\",\"kind\":\"");
    jw_lit(&w, msg_op_name(e->kind));
    jw_lit(&w, "\",\"name\":");
    jw_str(&w, e->name, e->name_len);
    if (e->kind != MSG_OP_DELETE) {
        const double q[4] = {e->q.w, e->q.x, e->q.y, e->q.z};
        put_exact(&w, ",\"q\":", q, 4);
        if (e->has_p) {
            const double p[3] = {e->p.x, e->p.y, e->p.z};
            put_exact(&w, ",\"p\":", p, 3);
        }
        jw_lit(&w, ",\"parent\":");
        if (e->parent != NULL)
            jw_str(&w, e->parent, e->parent_len);
        else
            jw_lit(&w, "null");
        jw_lit(&w, ",\"mode\":\"");
        jw_lit(&w, msg_mode_name(e->mode));
        jw_raw(&w, "\"", 1);
        put_smoothing(&w, &e->smoothing);
        if (e->teleport)
            jw_lit(&w, ",\"teleport\":true");
        if (e->has_seq) {
            jw_lit(&w, ",\"seq\":");
            jw_u64(&w, e->seq);
        }
        if (e->has_t) {
            jw_lit(&w, ",\"t\":");
            put_num(&w, e->t);
        }
    }
    jw_lit(&w, ",\"at\":");
    put_num(&w, e->at);
    jw_lit(&w, ",\"arrival\":");
    put_num(&w, e->arrival);
    jw_lit(&w, ",\"source\":");
    jw_str(&w, e->source, e->source_len);
    if (e->key != NULL) {
        jw_lit(&w, ",\"key\":");
        jw_str(&w, e->key, e->key_len);
    }
    if (e->dropped > 0) {
        jw_lit(&w, ",\"dropped\":");
        jw_u64(&w, e->dropped);
    }
    jw_raw(&w, "}", 1);
    return jw_done(&w);
}

size_t msg_encode_challenge(char *buf, size_t cap, const char *cookie, size_t cookie_len,
                            const struct msg_id *id)
{
    struct jw w;
    jw_init(&w, buf, cap);
    jw_lit(&w, "{\"op\":\"challenge\",\"cookie\":");
    jw_str(&w, cookie, cookie_len);
    put_id(&w, id);
    jw_raw(&w, "}", 1);
    return jw_done(&w);
}

size_t msg_encode_transform(char *buf, size_t cap, const struct msg_transform_info *tf,
                            const struct msg_id *id)
{
    struct jw w;
    jw_init(&w, buf, cap);
    jw_lit(&w, "{\"op\":\"transform\"");
    put_name(&w, ",\"from\":", tf->from, tf->from_len);
    put_name(&w, ",\"to\":", tf->to, tf->to_len);
    jw_lit(&w, ",\"q\":");
    put_quat(&w, tf->q);
    jw_lit(&w, ",\"p\":");
    put_vec3(&w, tf->p);
    jw_lit(&w, ",\"t\":");
    jw_fixed(&w, tf->t, 9);
    put_id(&w, id);
    jw_raw(&w, "}", 1);
    return jw_done(&w);
}

/* ---- requests (client side) ------------------------------------------------------------- */

static void put_filter(struct jw *w, const struct msg_request *req)
{
    if (req->n_filters == 0)
        return;
    jw_lit(w, ",\"filter\":[");
    for (size_t i = 0; i < req->n_filters && i < MSG_FILTER_MAX; i++) {
        if (i > 0)
            jw_raw(w, ",", 1);
        jw_str(w, req->filters[i].text, req->filters[i].len);
    }
    jw_raw(w, "]", 1);
}

/* An update's fields after its op: name, orientation, p or dp, parent, seq, t, teleport, mode,
 * frame. */
static void put_update(struct jw *w, const struct msg_update *u)
{
    bool rotate = msg_op_shape(u->op) == MSG_SHAPE_ROTATE;
    jw_lit(w, ",\"name\":");
    jw_str(w, u->name, u->name_len);
    if (u->op == MSG_OP_DELETE || u->op == MSG_OP_GET)
        return;
    if (u->form != MSG_ORIENT_NONE) { /* exact: a replay reproduces its recording's bits */
        const double q[4] = {u->q.w, u->q.x, u->q.y, u->q.z};
        put_exact(w, ",\"q\":", q, 4);
    }
    if (u->has_p) { /* exact, sign of zero included, as q */
        const double p[3] = {u->p.x, u->p.y, u->p.z};
        put_exact(w, rotate ? ",\"dp\":" : ",\"p\":", p, 3);
    }
    if (u->parent == MSG_PARENT_NONE)
        jw_lit(w, ",\"parent\":null");
    else if (u->parent == MSG_PARENT_NAME)
        put_name(w, ",\"parent\":", u->parent_name, u->parent_len);
    if (u->has_seq) {
        jw_lit(w, ",\"seq\":");
        jw_u64(w, u->seq);
    }
    if (u->has_t) {
        jw_lit(w, ",\"t\":");
        put_num(w, u->t);
    }
    if (u->teleport)
        jw_lit(w, ",\"teleport\":true");
    if (u->mode != MSG_MODE_DEFAULT) {
        jw_lit(w, ",\"mode\":\"");
        jw_lit(w, msg_mode_name(u->mode));
        jw_raw(w, "\"", 1);
    }
    put_smoothing(w, &u->smoothing);
    if (rotate && u->space == MSG_SPACE_LOCAL)
        jw_lit(w, ",\"frame\":\"local\"");
}

static void put_items(struct jw *w, const struct msg_request *req)
{
    jw_lit(w, ",\"items\":[");
    for (size_t i = 0; i < req->n_items; i++) {
        const struct msg_update *u = &req->items[i];
        if (i > 0)
            jw_raw(w, ",", 1);
        jw_lit(w, "{\"op\":\"");
        jw_lit(w, msg_op_name(u->op));
        jw_raw(w, "\"", 1);
        put_update(w, u);
        jw_raw(w, "}", 1);
    }
    jw_raw(w, "]", 1);
}

size_t msg_encode_request(char *buf, size_t cap, const struct msg_request *req)
{
    if (req->op <= MSG_OP_NONE || req->op >= MSG_OP_COUNT)
        return 0;
    struct jw w;
    jw_init(&w, buf, cap);
    jw_lit(&w, "{\"op\":\"");
    jw_lit(&w, msg_op_name(req->op));
    jw_raw(&w, "\"", 1);
    put_id(&w, &req->id);
    enum msg_shape shape = msg_op_shape(req->op);
    switch (shape) {
    case MSG_SHAPE_NAME:
    case MSG_SHAPE_SET:
    case MSG_SHAPE_ROTATE: {
        struct msg_update u = req->u;
        u.op = req->op; /* put_update writes by the request's op */
        put_update(&w, &u);
        break;
    }
    case MSG_SHAPE_LIST:
        put_filter(&w, req);
        if (req->has_after) {
            jw_lit(&w, ",\"after\":");
            jw_str(&w, req->after, req->after_len);
        }
        break;
    case MSG_SHAPE_SUBSCRIBE:
        put_filter(&w, req);
        if (req->has_hz) {
            jw_lit(&w, ",\"hz\":");
            jw_double(&w, req->hz);
        }
        if (req->sub_space == MSG_SPACE_LOCAL)
            jw_lit(&w, ",\"space\":\"local\"");
        if (req->velocity)
            jw_lit(&w, ",\"velocity\":true");
        if (req->tap)
            jw_lit(&w, ",\"tap\":true");
        break;
    case MSG_SHAPE_LOOKUP:
        jw_lit(&w, ",\"from\":");
        jw_str(&w, req->from, req->from_len);
        jw_lit(&w, ",\"to\":");
        jw_str(&w, req->to, req->to_len);
        break;
    case MSG_SHAPE_BATCH:
        put_items(&w, req);
        break;
    case MSG_SHAPE_NONE:
        break;
    }
    if (req->ack &&
        (shape == MSG_SHAPE_SET || shape == MSG_SHAPE_ROTATE || shape == MSG_SHAPE_BATCH))
        jw_lit(&w, ",\"ack\":true");
    if (req->cookie_len > 0) {
        jw_lit(&w, ",\"cookie\":");
        jw_str(&w, req->cookie, req->cookie_len);
    }
    jw_raw(&w, "}", 1);
    return jw_done(&w);
}

/* Whitespace a client may leave after the object (netcat's newline, an editor's). */
static bool pad_ws(char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

size_t msg_pad(char *buf, size_t n, size_t cap, size_t min)
{
    static const char key[] = "\"pad\":\"";
    size_t end = n;
    while (end > 0 && pad_ws(buf[end - 1]))
        end--;
    if (n >= min || end < 2 || buf[end - 1] != '}' || min > cap)
        return n;
    /* An empty object takes the field without a comma: {} becomes {"pad":"xx"}. */
    size_t open = end - 1;
    while (open > 0 && pad_ws(buf[open - 1]))
        open--;
    bool empty = buf[open - 1] == '{';
    size_t fixed = end - 1 + !empty + (sizeof key - 1) + 2; /* object, ',', key, '"}' */
    size_t fill = fixed < min ? min - fixed : 0;
    if (fixed + fill > cap)
        return n;
    char *p = buf + end - 1;
    if (!empty)
        *p++ = ',';
    memcpy(p, key, sizeof key - 1);
    p += sizeof key - 1;
    memset(p, 'x', fill);
    p += fill;
    memcpy(p, "\"}", 2);
    return (size_t)(p + 2 - buf);
}
