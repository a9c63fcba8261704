/* proto/msg_reply.c: the reply and frame parser, for orientctl and the tests
 * (msg_parse_reply). Not on the daemon's path, so it favours plain code over speed: cJSON
 * lookups by key, arrays handed to callbacks so nothing is allocated beyond cJSON's tree. */
#include "msg.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "jsonw.h"

/* Nesting of stats objects, and the longest dotted key passed to the stat handler. */
#define REPLY_STATS_DEPTH 4
#define REPLY_KEY_MAX     256

struct rparse {
    const struct msg_reply_handlers *h;
    const char *detail;
};

static enum msg_err rfail(struct rparse *p, enum msg_err code, const char *detail)
{
    p->detail = detail;
    return code;
}

static const cJSON *member(const cJSON *obj, const char *key)
{
    return cJSON_GetObjectItemCaseSensitive(obj, key);
}

static enum msg_err num(struct rparse *p, const cJSON *obj, const char *key, double *out,
                        bool required)
{
    const cJSON *v = member(obj, key);
    if (v == NULL)
        return required ? rfail(p, MSG_ERR_MISSING_FIELD, "a required field is absent") : MSG_OK;
    if (!cJSON_IsNumber(v))
        return rfail(p, MSG_ERR_BAD_TYPE, "a number field has another type");
    *out = v->valuedouble;
    return MSG_OK;
}

/* An integer field: finite, whole, in 0..max (a double-to-integer conversion of anything else
 * is undefined behaviour, which the reply fuzzer found with "part":[1e990,1]). */
static enum msg_err uint_of(struct rparse *p, const cJSON *v, uint64_t max, uint64_t *out)
{
    if (!cJSON_IsNumber(v))
        return rfail(p, MSG_ERR_BAD_TYPE, "an integer field has another type");
    double d = v->valuedouble;
    /* (double)UINT64_MAX rounds up to 2^64, which is itself out of range */
    if (!(d >= 0 && d <= (double)max && d == floor(d)))
        return rfail(p, MSG_ERR_BAD_VALUE, "an integer field is out of range");
    *out = d >= 18446744073709551615.0 ? UINT64_MAX : (uint64_t)d;
    return MSG_OK;
}

static enum msg_err uint_member(struct rparse *p, const cJSON *obj, const char *key, uint64_t max,
                                uint64_t *out, bool required)
{
    const cJSON *v = member(obj, key);
    if (v == NULL)
        return required ? rfail(p, MSG_ERR_MISSING_FIELD, "a required field is absent") : MSG_OK;
    return uint_of(p, v, max, out);
}

static enum msg_err quat4(struct rparse *p, const cJSON *v, quat *q)
{
    double c[4];
    int i = 0;
    if (!cJSON_IsArray(v))
        return rfail(p, MSG_ERR_BAD_TYPE, "q must be an array of 4 numbers");
    for (const cJSON *e = v->child; e; e = e->next) {
        if (i == 4 || !cJSON_IsNumber(e))
            return rfail(p, MSG_ERR_BAD_ORIENTATION, "q needs 4 numbers");
        c[i++] = e->valuedouble;
    }
    if (i != 4)
        return rfail(p, MSG_ERR_BAD_ORIENTATION, "q needs 4 numbers");
    *q = (quat){c[0], c[1], c[2], c[3]};
    return MSG_OK;
}

/* An optional [x,y,z] member into *out (untouched when absent); *has says whether it was there. */
static enum msg_err vec3_member(struct rparse *p, const cJSON *obj, const char *key, vec3 *out,
                                bool *has)
{
    const cJSON *v = member(obj, key);
    double c[3];
    int i = 0;
    if (has)
        *has = v != NULL;
    if (v == NULL)
        return MSG_OK;
    if (!cJSON_IsArray(v))
        return rfail(p, MSG_ERR_BAD_TYPE, "a vector must be an array of 3 numbers");
    for (const cJSON *e = v->child; e; e = e->next) {
        if (i == 3 || !cJSON_IsNumber(e))
            return rfail(p, MSG_ERR_BAD_VALUE, "a vector needs 3 numbers");
        c[i++] = e->valuedouble;
    }
    if (i != 3)
        return rfail(p, MSG_ERR_BAD_VALUE, "a vector needs 3 numbers");
    *out = (vec3){c[0], c[1], c[2]};
    return MSG_OK;
}

/* A member that must be a valid name, into dst (MSG_NAME_MAX + 1 bytes). */
static enum msg_err name_member(struct rparse *p, const cJSON *obj, const char *key, char *dst,
                                size_t *len, bool required)
{
    const cJSON *v = member(obj, key);
    if (v == NULL && !required)
        return MSG_OK;
    if (v == NULL || !cJSON_IsString(v) || !msg_name_valid(v->valuestring, strlen(v->valuestring)))
        return rfail(p, MSG_ERR_BAD_NAME, "a name field must be a valid name");
    size_t n = strlen(v->valuestring);
    memcpy(dst, v->valuestring, n + 1);
    if (len)
        *len = n;
    return MSG_OK;
}

/* Copies a string member into dst (cap bytes with the NUL), truncating. */
static enum msg_err str(struct rparse *p, const cJSON *obj, const char *key, char *dst, size_t cap,
                        size_t *len)
{
    const cJSON *v = member(obj, key);
    if (v == NULL)
        return MSG_OK;
    if (!cJSON_IsString(v))
        return rfail(p, MSG_ERR_BAD_TYPE, "a string field has another type");
    size_t n = strlen(v->valuestring);
    if (n >= cap)
        n = cap - 1;
    memcpy(dst, v->valuestring, n);
    dst[n] = '\0';
    if (len)
        *len = n;
    return MSG_OK;
}

static enum msg_err name_array(struct rparse *p, const cJSON *v, size_t *count,
                               void (*cb)(void *, const char *, size_t))
{
    if (v == NULL)
        return MSG_OK;
    if (!cJSON_IsArray(v))
        return rfail(p, MSG_ERR_BAD_TYPE, "names must be an array of strings");
    for (const cJSON *e = v->child; e; e = e->next) {
        if (!cJSON_IsString(e))
            return rfail(p, MSG_ERR_BAD_TYPE, "names must be an array of strings");
        if (cb)
            cb(p->h->ctx, e->valuestring, strlen(e->valuestring));
        (*count)++;
    }
    return MSG_OK;
}

static enum msg_err state_objects(struct rparse *p, const cJSON *v, struct msg_reply *out)
{
    if (v == NULL)
        return MSG_OK;
    if (!cJSON_IsArray(v))
        return rfail(p, MSG_ERR_BAD_TYPE, "objects must be an array");
    for (const cJSON *e = v->child; e; e = e->next) {
        const cJSON *n = member(e, "name");
        if (!cJSON_IsObject(e) || !cJSON_IsString(n))
            return rfail(p, MSG_ERR_BAD_TYPE, "an object entry needs name and q");
        struct msg_frame_entry fe = {.name = n->valuestring, .name_len = strlen(n->valuestring)};
        bool has_omega, has_vel;
        enum msg_err err = quat4(p, member(e, "q"), &fe.q);
        if (err || (err = vec3_member(p, e, "p", &fe.p, &fe.has_p)) ||
            (err = vec3_member(p, e, "omega", &fe.omega, &has_omega)) ||
            (err = vec3_member(p, e, "vel", &fe.vel, &has_vel)))
            return err;
        fe.has_velocity = has_omega || has_vel;
        const cJSON *parent = member(e, "parent");
        if (cJSON_IsNull(parent)) {
            fe.parent = MSG_PARENT_NONE;
        } else if (parent != NULL) {
            if (!cJSON_IsString(parent) ||
                !msg_name_valid(parent->valuestring, strlen(parent->valuestring)))
                return rfail(p, MSG_ERR_BAD_NAME, "parent must be a valid name or null");
            fe.parent = MSG_PARENT_NAME;
            fe.parent_name = parent->valuestring;
            fe.parent_len = strlen(parent->valuestring);
        }
        if (p->h && p->h->object)
            p->h->object(p->h->ctx, &fe);
        out->n_objects++;
    }
    return MSG_OK;
}

/* A batch ack's "failed": [[index, "code"], ...]. */
static enum msg_err batch_failures(struct rparse *p, const cJSON *v, struct msg_reply *out)
{
    if (v == NULL)
        return MSG_OK;
    if (!cJSON_IsArray(v))
        return rfail(p, MSG_ERR_BAD_TYPE, "failed must be an array of [index, code]");
    for (const cJSON *e = v->child; e; e = e->next) {
        uint64_t i;
        enum msg_err code;
        if (!cJSON_IsArray(e) || cJSON_GetArraySize(e) != 2 || !cJSON_IsString(e->child->next))
            return rfail(p, MSG_ERR_BAD_TYPE, "failed must be an array of [index, code]");
        enum msg_err err = uint_of(p, e->child, UINT32_MAX, &i);
        if (err)
            return err;
        const char *s = e->child->next->valuestring;
        if (!msg_err_from_name(s, strlen(s), &code))
            code = MSG_ERR_INTERNAL;
        if (p->h && p->h->failure)
            p->h->failure(p->h->ctx, (uint32_t)i, code);
        out->n_failed++;
    }
    return MSG_OK;
}

static void stats_walk(struct rparse *p, const cJSON *obj, char *key, size_t klen, int depth)
{
    for (const cJSON *m = obj->child; m; m = m->next) {
        if (depth == 0 && (strcmp(m->string, "op") == 0 || strcmp(m->string, "id") == 0))
            continue;
        size_t n = strlen(m->string);
        size_t at = klen ? klen + 1 : 0;
        if (at + n >= REPLY_KEY_MAX)
            continue;
        if (klen)
            key[klen] = '.';
        memcpy(key + at, m->string, n + 1);
        if (cJSON_IsNumber(m) && p->h->stat)
            p->h->stat(p->h->ctx, key, m->valuedouble);
        else if (cJSON_IsNull(m) && p->h->stat)
            p->h->stat(p->h->ctx, key, NAN);
        else if (cJSON_IsString(m) && p->h->stat_text)
            p->h->stat_text(p->h->ctx, key, m->valuestring);
        else if (cJSON_IsBool(m) && p->h->stat_text)
            p->h->stat_text(p->h->ctx, key, cJSON_IsTrue(m) ? "true" : "false");
        else if (cJSON_IsObject(m) && depth + 1 < REPLY_STATS_DEPTH)
            stats_walk(p, m, key, at + n, depth + 1);
        key[klen] = '\0';
    }
}

/* A finite number member (a tap entry's times: a replay schedules by them). */
static enum msg_err finite_num(struct rparse *p, const cJSON *obj, const char *key, double *out,
                               bool required, bool *has)
{
    const cJSON *v = member(obj, key);
    if (has)
        *has = v != NULL;
    enum msg_err e = num(p, obj, key, out, required);
    if (e == MSG_OK && v != NULL && !isfinite(*out))
        e = rfail(p, MSG_ERR_NON_FINITE, "a tap entry's numbers must be finite");
    return e;
}

/* A tap entry's "tau_ms" or "delay_ms": absent (KEEP), a number, or (where auto_ok: delay_ms)
 * "auto". */
static enum msg_err tap_setting(struct rparse *p, const cJSON *root, const char *key, bool auto_ok,
                                enum msg_setting *kind, double *ms)
{
    const cJSON *v = member(root, key);
    if (v == NULL)
        return MSG_OK;
    if (auto_ok && cJSON_IsString(v) && strcmp(v->valuestring, "auto") == 0) {
        *kind = MSG_SETTING_AUTO;
        return MSG_OK;
    }
    if (!cJSON_IsNumber(v) || !(v->valuedouble >= 0))
        return rfail(p, MSG_ERR_BAD_VALUE,
                     "tau_ms must be a number >= 0, delay_ms one or \"auto\"");
    *kind = MSG_SETTING_VALUE;
    *ms = v->valuedouble;
    return MSG_OK;
}

/* The tap entry's update: kind, then for set and rotate the target, parent, mode, seq and t. */
static enum msg_err tap_update(struct rparse *p, const cJSON *root, struct msg_reply *out)
{
    const cJSON *v = member(root, "kind");
    const char *k = cJSON_IsString(v) ? v->valuestring : "";
    if (strcmp(k, "set") == 0)
        out->entry.kind = MSG_OP_SET;
    else if (strcmp(k, "rotate") == 0)
        out->entry.kind = MSG_OP_ROTATE;
    else if (strcmp(k, "delete") == 0)
        return MSG_OK;
    else
        return rfail(p, MSG_ERR_BAD_VALUE, "kind must be set, rotate or delete");
    enum msg_err e;
    uint64_t seq = 0;
    if ((e = quat4(p, member(root, "q"), &out->q)) ||
        (e = vec3_member(p, root, "p", &out->p, &out->entry.has_p)) ||
        (e = finite_num(p, root, "t", &out->entry.t, false, &out->entry.has_t)) ||
        (e = uint_member(p, root, "seq", UINT32_MAX, &seq, false)))
        return e;
    out->has_seq = member(root, "seq") != NULL;
    out->seq = (uint32_t)seq;
    if (!isfinite(out->q.w) || !isfinite(out->q.x) || !isfinite(out->q.y) || !isfinite(out->q.z))
        return rfail(p, MSG_ERR_NON_FINITE, "a tap entry's numbers must be finite");
    if ((v = member(root, "parent")) != NULL && !cJSON_IsNull(v)) {
        if ((e = name_member(p, root, "parent", out->parent, &out->parent_len, true)))
            return e;
        out->has_parent = true;
    }
    v = member(root, "mode");
    if (!cJSON_IsString(v) ||
        !msg_mode_from_name(v->valuestring, strlen(v->valuestring), &out->mode))
        return rfail(p, MSG_ERR_BAD_VALUE, "mode must be snap, follow or interp");
    out->entry.teleport = cJSON_IsTrue(member(root, "teleport"));
    struct msg_smoothing *s = &out->smoothing;
    if ((e = tap_setting(p, root, "tau_ms", false, &s->tau, &s->tau_ms)))
        return e;
    return tap_setting(p, root, "delay_ms", true, &s->delay, &s->delay_ms);
}

/* A tap entry: {"op":"tap","kind":..,"name":..,..,"at":..,"arrival":..,"source":..}. */
static enum msg_err tap_entry(struct rparse *p, const cJSON *root, struct msg_reply *out)
{
    out->entry.kind = MSG_OP_DELETE;
    enum msg_err e;
    const cJSON *key = member(root, "key");
    if ((e = name_member(p, root, "name", out->name, &out->name_len, true)) ||
        (e = tap_update(p, root, out)) ||
        (e = finite_num(p, root, "at", &out->entry.at, true, NULL)) ||
        (e = finite_num(p, root, "arrival", &out->entry.arrival, true, NULL)) ||
        (e = str(p, root, "source", out->entry.source, sizeof out->entry.source, NULL)) ||
        (e = str(p, root, "key", out->entry.key, sizeof out->entry.key, NULL)) ||
        (e = uint_member(p, root, "dropped", UINT64_MAX, &out->entry.dropped, false)))
        return e;
    out->entry.has_key = key != NULL;
    return MSG_OK;
}

static enum msg_err reply_id(struct rparse *p, const cJSON *v, struct msg_id *id)
{
    struct jw w;
    if (v == NULL)
        return MSG_OK;
    jw_init(&w, id->text, MSG_ID_JSON_MAX);
    if (cJSON_IsNumber(v))
        jw_double(&w, v->valuedouble);
    else if (cJSON_IsString(v))
        jw_str(&w, v->valuestring, strlen(v->valuestring));
    else
        return rfail(p, MSG_ERR_BAD_TYPE, "id must be a number or a string");
    size_t n = jw_done(&w);
    id->text[n] = '\0';
    id->len = (uint8_t)n;
    return MSG_OK;
}

/* An object reply's smoothing: tau_ms, delay_ms, delay, interval_ms, spread_ms (NaN where absent:
 * a daemon from before them). */
static enum msg_err object_smoothing(struct rparse *p, const cJSON *root, struct msg_reply *out)
{
    out->tau_ms = out->delay_ms = out->interval_ms = out->spread_ms = NAN;
    const cJSON *v = member(root, "delay");
    out->delay_auto = cJSON_IsString(v) && strcmp(v->valuestring, "auto") == 0;
    enum msg_err e;
    if ((e = num(p, root, "tau_ms", &out->tau_ms, false)) ||
        (e = num(p, root, "delay_ms", &out->delay_ms, false)) ||
        (e = num(p, root, "interval_ms", &out->interval_ms, false)))
        return e;
    return num(p, root, "spread_ms", &out->spread_ms, false);
}

static enum msg_err reply_fields(struct rparse *p, const cJSON *root, struct msg_reply *out)
{
    enum msg_err e = MSG_OK;
    uint64_t u = 0;
    const cJSON *v;
    switch (out->op) {
    case MSG_REPLY_ACK:
        if ((v = member(root, "seq")) != NULL) {
            if ((e = uint_of(p, v, UINT32_MAX, &u)))
                return e;
            out->has_seq = true;
            out->seq = (uint32_t)u;
        }
        if ((v = member(root, "applied")) != NULL) {
            uint64_t f = 0;
            if ((e = uint_of(p, v, UINT32_MAX, &u)) ||
                (e = uint_member(p, root, "failures", UINT32_MAX, &f, true)))
                return e;
            out->has_applied = true;
            out->applied = (uint32_t)u;
            out->failures = (uint32_t)f;
            e = batch_failures(p, member(root, "failed"), out);
        }
        break;
    case MSG_REPLY_ERROR:
        v = member(root, "code");
        if (!cJSON_IsString(v))
            return rfail(p, MSG_ERR_MISSING_FIELD, "error needs code");
        if (!msg_err_from_name(v->valuestring, strlen(v->valuestring), &out->code))
            out->code = MSG_ERR_INTERNAL;
        e = str(p, root, "detail", out->detail, sizeof out->detail, NULL);
        break;
    case MSG_REPLY_OBJECT:
        if ((e = str(p, root, "name", out->name, sizeof out->name, &out->name_len)) ||
            (!msg_name_valid(out->name, out->name_len) &&
             (e = rfail(p, MSG_ERR_BAD_NAME, "name must be a valid name"))) ||
            (e = quat4(p, member(root, "q"), &out->q)) ||
            (e = quat4(p, member(root, "target"), &out->target)) ||
            (e = vec3_member(p, root, "p", &out->p, NULL)) ||
            (e = vec3_member(p, root, "target_p", &out->target_p, NULL)) ||
            (e = vec3_member(p, root, "world_p", &out->world_p, NULL)) ||
            (e = vec3_member(p, root, "omega", &out->omega, NULL)) ||
            (e = vec3_member(p, root, "vel", &out->vel, NULL)) ||
            (e = num(p, root, "age", &out->age, false)) ||
            (e = uint_member(p, root, "updates", UINT64_MAX, &out->updates, false)) ||
            (e = uint_member(p, root, "children", UINT32_MAX, &u, false)))
            return e;
        out->children = (uint32_t)u;
        out->world_q = out->q; /* a daemon without trees: the world pose is the local one */
        if (member(root, "world_p") == NULL)
            out->world_p = out->p;
        if ((v = member(root, "world_q")) != NULL && (e = quat4(p, v, &out->world_q)))
            return e;
        if ((v = member(root, "parent")) != NULL && !cJSON_IsNull(v)) {
            if ((e = name_member(p, root, "parent", out->parent, &out->parent_len, true)))
                return e;
            out->has_parent = true;
        }
        if ((v = member(root, "mode")) && cJSON_IsString(v)) {
            for (enum msg_mode m = MSG_MODE_SNAP; m <= MSG_MODE_INTERP; m++) {
                if (strcmp(v->valuestring, msg_mode_name(m)) == 0)
                    out->mode = m;
            }
        }
        e = object_smoothing(p, root, out);
        break;
    case MSG_REPLY_NAMES:
        e = name_array(p, member(root, "names"), &out->n_names, p->h ? p->h->name : NULL);
        out->more = cJSON_IsTrue(member(root, "more"));
        if (e == MSG_OK && (v = member(root, "next")) != NULL) {
            size_t n = cJSON_IsString(v) ? strlen(v->valuestring) : 0;
            if (!msg_name_valid(n > 0 ? v->valuestring : "", n))
                return rfail(p, MSG_ERR_BAD_NAME, "next must be a valid name");
            memcpy(out->next, v->valuestring, n + 1);
            out->next_len = n;
        }
        break;
    case MSG_REPLY_STATS:
        if (p->h && (p->h->stat || p->h->stat_text)) {
            char key[REPLY_KEY_MAX] = "";
            stats_walk(p, root, key, 0, 0);
        }
        break;
    case MSG_REPLY_PONG:
        e = num(p, root, "t", &out->t, true);
        break;
    case MSG_REPLY_TRANSFORM:
        if ((e = name_member(p, root, "from", out->from, NULL, true)) ||
            (e = name_member(p, root, "to", out->to, NULL, true)) ||
            (e = quat4(p, member(root, "q"), &out->q)) ||
            (e = vec3_member(p, root, "p", &out->p, NULL)))
            return e;
        e = num(p, root, "t", &out->t, false);
        break;
    case MSG_REPLY_SUBSCRIBED:
        if ((e = num(p, root, "expires", &out->expires, true)) ||
            (e = num(p, root, "hz", &out->hz, false)) ||
            (e = uint_member(p, root, "every", UINT32_MAX, &u, false)) ||
            (e = num(p, root, "rate", &out->tap_rate, false)))
            return e;
        out->every = (uint32_t)u;
        out->tap = cJSON_IsTrue(member(root, "tap"));
        break;
    case MSG_REPLY_TAP:
        e = tap_entry(p, root, out);
        break;
    case MSG_REPLY_CHALLENGE:
        e = str(p, root, "cookie", out->cookie, sizeof out->cookie, &out->cookie_len);
        if (e == MSG_OK && out->cookie_len == 0)
            e = rfail(p, MSG_ERR_MISSING_FIELD, "challenge needs cookie");
        break;
    case MSG_REPLY_STATE: {
        uint64_t i = 0, n = 0;
        if ((e = uint_member(p, root, "tick", UINT64_MAX, &out->tick, true)) ||
            (e = num(p, root, "t", &out->t, true)))
            return e;
        out->full = cJSON_IsTrue(member(root, "full"));
        const cJSON *part = member(root, "part");
        if (!cJSON_IsArray(part) || cJSON_GetArraySize(part) != 2)
            return rfail(p, MSG_ERR_BAD_TYPE, "part must be [i, n]");
        if ((e = uint_of(p, part->child, MSG_PARTS_MAX, &i)) ||
            (e = uint_of(p, part->child->next, MSG_PARTS_MAX, &n)))
            return e;
        if (i >= n)
            return rfail(p, MSG_ERR_BAD_VALUE, "part must be [i, n] with i < n");
        out->part = (uint32_t)i;
        out->parts = (uint32_t)n;
        if ((e = state_objects(p, member(root, "objects"), out)))
            return e;
        e = name_array(p, member(root, "removed"), &out->n_removed, p->h ? p->h->removed : NULL);
        break;
    }
    default:
        break;
    }
    return e;
}

enum msg_err msg_parse_reply(const char *buf, size_t len, struct msg_reply *out,
                             const struct msg_reply_handlers *h, const char **detail)
{
    static const struct msg_reply_handlers none = {0};
    struct rparse p = {.h = h ? h : &none, .detail = ""};
    enum msg_err e = MSG_OK;
    memset(out, 0, sizeof *out);
    const char *end = NULL;
    cJSON *root = buf && len ? cJSON_ParseWithLengthOpts(buf, len, &end, false) : NULL;
    if (root == NULL) {
        e = rfail(&p, MSG_ERR_BAD_JSON, "not valid JSON");
    } else {
        for (size_t i = (size_t)(end - buf); i < len && e == MSG_OK; i++) {
            if (buf[i] != ' ' && buf[i] != '\t' && buf[i] != '\n' && buf[i] != '\r')
                e = rfail(&p, MSG_ERR_BAD_JSON, "trailing bytes after the JSON value");
        }
        const cJSON *op = cJSON_IsObject(root) ? member(root, "op") : NULL;
        if (e == MSG_OK && !cJSON_IsObject(root))
            e = rfail(&p, MSG_ERR_NOT_OBJECT, "a reply must be a JSON object");
        else if (e == MSG_OK && (op == NULL || !cJSON_IsString(op)))
            e = rfail(&p, MSG_ERR_MISSING_FIELD, "op is required");
        if (e == MSG_OK) {
            for (unsigned i = 1; i < MSG_REPLY_COUNT; i++) {
                if (strcmp(op->valuestring, msg_reply_op_name((enum msg_reply_op)i)) == 0)
                    out->op = (enum msg_reply_op)i;
            }
            if (out->op == MSG_REPLY_NONE)
                e = rfail(&p, MSG_ERR_UNKNOWN_OP, "op names no known reply");
        }
        if (e == MSG_OK)
            e = reply_id(&p, member(root, "id"), &out->id);
        if (e == MSG_OK)
            e = reply_fields(&p, root, out);
        cJSON_Delete(root);
    }
    if (detail)
        *detail = e ? p.detail : "";
    return e;
}
