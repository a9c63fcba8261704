/* proto/msg_parse.c: the request parser, the daemon's per-datagram call (msg_parse_request).
 *
 * Order of checks: size limit (nothing parsed beyond it), JSON syntax with no trailing bytes,
 * strings (UTF-8, no \u0000: cJSON would cut a string there, so "a\u0000b" would pass as "a"),
 * object, one pass over the members (known keys into slots, duplicates found with a small hash
 * table), id and op first so that any later error can echo them, then the fields of the op.
 * Only the fields an op uses are validated; unknown fields are ignored. Details are static. */
#include "msg.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <string.h>

#include "glob.h"
#include "jsonw.h"
#include "msg_fast.h"
#include "msg_rules.h"

_Static_assert(MSG_GLOB_ELEMENTS_MAX == GLOB_ELEMENTS_MAX,
               "the codec's glob limit is the matcher's");

/* Up to this many members, pairwise comparison is cheaper than hashing; beyond, duplicates are
 * found with a 16 KiB stack table of 2 x MSG_MEMBERS_MAX slots. */
#define MSG_PARSE_PAIRWISE_MAX 16

enum field {
    F_OP,
    F_ID,
    F_NAME,
    F_Q,
    F_AXIS,
    F_ANGLE,
    F_ROTVEC,
    F_EULER,
    F_ORDER,
    F_DEG,
    F_SEQ,
    F_T,
    F_ACK,
    F_TELEPORT,
    F_MODE,
    F_FRAME,
    F_FILTER,
    F_AFTER,
    F_HZ,
    F_COOKIE,
    F_KEY,
    F_CTR,
    F_TAG,
    F_P,
    F_DP,
    F_PARENT,
    F_FROM,
    F_TO,
    F_ITEMS,
    F_SPACE,
    F_VELOCITY,
    F_TAP,
    F_TAU_MS,
    F_DELAY_MS,
    F_COUNT
};

static const char *const field_keys[F_COUNT] = {
    [F_OP] = "op",
    [F_ID] = "id",
    [F_NAME] = "name",
    [F_Q] = "q",
    [F_AXIS] = "axis",
    [F_ANGLE] = "angle",
    [F_ROTVEC] = "rotvec",
    [F_EULER] = "euler",
    [F_ORDER] = "order",
    [F_DEG] = "deg",
    [F_SEQ] = "seq",
    [F_T] = "t",
    [F_ACK] = "ack",
    [F_TELEPORT] = "teleport",
    [F_MODE] = "mode",
    [F_FRAME] = "frame",
    [F_FILTER] = "filter",
    [F_AFTER] = "after",
    [F_HZ] = "hz",
    [F_COOKIE] = "cookie",
    [F_KEY] = "key",
    [F_CTR] = "ctr",
    [F_TAG] = "tag",
    [F_P] = "p",
    [F_DP] = "dp",
    [F_PARENT] = "parent",
    [F_FROM] = "from",
    [F_TO] = "to",
    [F_ITEMS] = "items",
    [F_SPACE] = "space",
    [F_VELOCITY] = "velocity",
    [F_TAP] = "tap",
    [F_TAU_MS] = "tau_ms",
    [F_DELAY_MS] = "delay_ms",
};

struct parse {
    const cJSON *f[F_COUNT];
    const char *detail;
};

static enum msg_err fail(struct parse *p, enum msg_err code, const char *detail)
{
    p->detail = detail;
    return code;
}

/* ---- Bytes ------------------------------------------------------------------------------ */

static bool is_ws(char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

/* Length of the valid UTF-8 sequence at s (n bytes left), or 0 if invalid (overlong forms,
 * surrogates and code points above U+10FFFF are invalid, RFC 3629). */
static size_t utf8_seq(const unsigned char *s, size_t n)
{
    unsigned char c = s[0];
    if (c < 0x80)
        return 1;
    size_t len;
    unsigned char lo = 0x80, hi = 0xBF;
    if (c >= 0xC2 && c <= 0xDF) {
        len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
        len = 3;
        if (c == 0xE0)
            lo = 0xA0;
        else if (c == 0xED)
            hi = 0x9F;
    } else if (c >= 0xF0 && c <= 0xF4) {
        len = 4;
        if (c == 0xF0)
            lo = 0x90;
        else if (c == 0xF4)
            hi = 0x8F;
    } else {
        return 0;
    }
    if (n < len || s[1] < lo || s[1] > hi)
        return 0;
    for (size_t i = 2; i < len; i++) {
        if (s[i] < 0x80 || s[i] > 0xBF)
            return 0;
    }
    return len;
}

/* Checks the strings of syntactically valid JSON text: valid UTF-8 and no \u0000 escape. */
static enum msg_err scan_strings(struct parse *p, const char *buf, size_t len)
{
    const unsigned char *s = (const unsigned char *)buf;
    bool in_string = false;
    for (size_t i = 0; i < len;) {
        unsigned char c = s[i];
        if (c >= 0x80) {
            size_t k = utf8_seq(s + i, len - i);
            if (k == 0)
                return fail(p, MSG_ERR_BAD_STRING, "invalid UTF-8");
            i += k;
            continue;
        }
        if (c == '"') {
            in_string = !in_string;
        } else if (c == '\\' && in_string && i + 1 < len) {
            if (s[i + 1] == 'u' && i + 5 < len && memcmp(s + i + 2, "0000", 4) == 0)
                return fail(p, MSG_ERR_BAD_STRING, "strings must not contain \\u0000");
            i += 2; /* the escaped byte is never a closing quote */
            continue;
        }
        i++;
    }
    return MSG_OK;
}

/* ---- Members ---------------------------------------------------------------------------- */

static uint32_t key_hash(const char *s)
{
    uint32_t h = 2166136261u; /* FNV-1a */
    for (; *s; s++)
        h = (h ^ (unsigned char)*s) * 16777619u;
    return h;
}

/* True if two members of obj share a key (n members). */
static bool has_duplicate(const cJSON *obj, size_t n)
{
    if (n <= MSG_PARSE_PAIRWISE_MAX) {
        for (const cJSON *a = obj->child; a; a = a->next) {
            for (const cJSON *b = a->next; b; b = b->next) {
                if (strcmp(a->string, b->string) == 0)
                    return true;
            }
        }
        return false;
    }
    /* open addressing, at most half full; 2 * MSG_MEMBERS_MAX slots */
    static const size_t slots_n = 2 * MSG_MEMBERS_MAX;
    const char *slots[2 * MSG_MEMBERS_MAX];
    memset(slots, 0, sizeof slots);
    for (const cJSON *a = obj->child; a; a = a->next) {
        size_t i = key_hash(a->string) & (slots_n - 1);
        while (slots[i] != NULL) {
            if (strcmp(slots[i], a->string) == 0)
                return true;
            i = (i + 1) & (slots_n - 1);
        }
        slots[i] = a->string;
    }
    return false;
}

static size_t count_members(const cJSON *obj)
{
    size_t n = 0;
    for (const cJSON *c = obj->child; c; c = c->next)
        n++;
    return n;
}

/* The fields whose key starts with c, ended by -1: a key is compared with at most six keys,
 * where a walk of the whole table tested 36 first letters for every member of every datagram. */
static const signed char *fields_starting(char c)
{
    static const signed char a[] = {F_ACK, F_ANGLE, F_AFTER, F_AXIS, -1};
    static const signed char cd[] = {F_COOKIE, F_CTR, F_DEG, F_DP, F_DELAY_MS, -1};
    static const signed char ef[] = {F_EULER, F_FRAME, F_FILTER, F_FROM, -1};
    static const signed char hik[] = {F_HZ, F_ID, F_ITEMS, F_KEY, -1};
    static const signed char mno[] = {F_MODE, F_NAME, F_OP, F_ORDER, -1};
    static const signed char pqr[] = {F_P, F_PARENT, F_Q, F_ROTVEC, -1};
    static const signed char s[] = {F_SEQ, F_SPACE, -1};
    static const signed char t[] = {F_T, F_TELEPORT, F_TAG, F_TO, F_TAP, F_TAU_MS, -1};
    static const signed char v[] = {F_VELOCITY, -1};
    static const signed char none[] = {-1};
    switch (c) {
    case 'a':
        return a;
    case 'c':
    case 'd':
        return cd;
    case 'e':
    case 'f':
        return ef;
    case 'h':
    case 'i':
    case 'k':
        return hik;
    case 'm':
    case 'n':
    case 'o':
        return mno;
    case 'p':
    case 'q':
    case 'r':
        return pqr;
    case 's':
        return s;
    case 't':
        return t;
    case 'v':
        return v;
    default:
        return none;
    }
}

static int field_of(const char *key)
{
    for (const signed char *f = fields_starting(key[0]); *f >= 0; f++) {
        if (key[0] == field_keys[*f][0] && strcmp(key, field_keys[*f]) == 0)
            return *f;
    }
    return -1;
}

/* ---- Scalars ---------------------------------------------------------------------------- */

static enum msg_err get_number(struct parse *p, const cJSON *v, double *out, const char *type)
{
    if (!cJSON_IsNumber(v))
        return fail(p, MSG_ERR_BAD_TYPE, type);
    if (!isfinite(v->valuedouble))
        return fail(p, MSG_ERR_NON_FINITE, "numbers must be finite");
    *out = v->valuedouble;
    return MSG_OK;
}

static enum msg_err get_bool(struct parse *p, const cJSON *v, bool *out, const char *type)
{
    if (v == NULL)
        return MSG_OK;
    if (!cJSON_IsBool(v))
        return fail(p, MSG_ERR_BAD_TYPE, type);
    *out = cJSON_IsTrue(v);
    return MSG_OK;
}

/* n finite numbers from an array of exactly n; another count is the error `arity_code` (an
 * orientation's is bad_orientation, a position's bad_value). */
static enum msg_err get_numbers(struct parse *p, const cJSON *v, double *out, int n,
                                const char *type, enum msg_err arity_code, const char *arity)
{
    if (!cJSON_IsArray(v))
        return fail(p, MSG_ERR_BAD_TYPE, type);
    int i = 0;
    for (const cJSON *c = v->child; c; c = c->next) {
        if (i == n)
            return fail(p, arity_code, arity);
        i++;
    }
    if (i != n)
        return fail(p, arity_code, arity);
    i = 0;
    for (const cJSON *c = v->child; c; c = c->next) {
        enum msg_err e = get_number(p, c, &out[i++], type);
        if (e)
            return e;
    }
    return MSG_OK;
}

static enum msg_err get_vector(struct parse *p, const cJSON *v, double *out, int n,
                               const char *type, const char *arity)
{
    return get_numbers(p, v, out, n, type, MSG_ERR_BAD_ORIENTATION, arity);
}

/* A position or translation: 3 finite numbers. */
static enum msg_err get_vec3(struct parse *p, const cJSON *v, vec3 *out, const char *type,
                             const char *arity)
{
    double c[3];
    enum msg_err e = get_numbers(p, v, c, 3, type, MSG_ERR_BAD_VALUE, arity);
    if (e == MSG_OK)
        *out = (vec3){c[0], c[1], c[2]};
    return e;
}

static enum msg_err parse_id(struct parse *p, const cJSON *v, struct msg_id *id)
{
    if (cJSON_IsNumber(v)) {
        if (!isfinite(v->valuedouble))
            return fail(p, MSG_ERR_NON_FINITE, "numbers must be finite");
        msg_rule_id_number(v->valuedouble, id);
        return MSG_OK;
    }
    if (!cJSON_IsString(v))
        return fail(p, MSG_ERR_BAD_TYPE, "id must be a number or a string");
    if (!msg_rule_id_string(v->valuestring, strlen(v->valuestring), id))
        return fail(p, MSG_ERR_BAD_VALUE, "id must be at most " MSG_STR(MSG_ID_MAX) " bytes");
    return MSG_OK;
}

static enum msg_err parse_op(struct parse *p, const cJSON *v, enum msg_op *op)
{
    if (v == NULL)
        return fail(p, MSG_ERR_MISSING_FIELD, "op is required");
    if (!cJSON_IsString(v))
        return fail(p, MSG_ERR_BAD_TYPE, "op must be a string");
    for (unsigned i = 1; i < MSG_OP_COUNT; i++) {
        if (strcmp(v->valuestring, msg_op_name((enum msg_op)i)) == 0) {
            *op = (enum msg_op)i;
            return MSG_OK;
        }
    }
    return fail(p, MSG_ERR_UNKNOWN_OP, "op names no known request");
}

/* A valid name into dst (MSG_NAME_MAX + 1 bytes). */
static enum msg_err get_name(struct parse *p, const cJSON *v, char *dst, size_t *len,
                             const char *missing, const char *type, const char *bad)
{
    if (v == NULL)
        return fail(p, MSG_ERR_MISSING_FIELD, missing);
    if (!cJSON_IsString(v))
        return fail(p, MSG_ERR_BAD_TYPE, type);
    size_t n = strlen(v->valuestring);
    if (!msg_name_valid(v->valuestring, n))
        return fail(p, MSG_ERR_BAD_NAME, bad);
    memcpy(dst, v->valuestring, n + 1);
    *len = n;
    return MSG_OK;
}

/* ---- Orientation ------------------------------------------------------------------------ */

static enum msg_err finish_quat(struct parse *p, quat q, struct msg_update *out)
{
    if (!quat_is_finite(q))
        return fail(p, MSG_ERR_NON_FINITE, "the orientation is not finite");
    if (quat_norm(q) < MSG_ZERO_NORM)
        return fail(p, MSG_ERR_ZERO_QUATERNION, "q has norm below " MSG_STR(MSG_ZERO_NORM));
    if (!quat_normalize(q, &out->q))
        return fail(p, MSG_ERR_ZERO_QUATERNION, "q has norm below " MSG_STR(MSG_ZERO_NORM));
    return MSG_OK;
}

static enum msg_err parse_q_named(struct parse *p, const cJSON *v, quat *q)
{
    static const char *const bad = "q object needs exactly w, x, y, z";
    size_t n = count_members(v);
    if (has_duplicate(v, n))
        return fail(p, MSG_ERR_DUPLICATE_KEY, "q has a duplicate key");
    if (n != 4)
        return fail(p, MSG_ERR_BAD_ORIENTATION, bad);
    double c[4] = {0, 0, 0, 0}; /* four distinct keys of w, x, y, z set all four */
    for (const cJSON *m = v->child; m; m = m->next) {
        const char *k = m->string;
        int i = k[0] == 'w' ? 0 : k[0] == 'x' ? 1 : k[0] == 'y' ? 2 : k[0] == 'z' ? 3 : -1;
        if (i < 0 || k[1] != '\0')
            return fail(p, MSG_ERR_BAD_ORIENTATION, bad);
        enum msg_err e = get_number(p, m, &c[i], "q components must be numbers");
        if (e)
            return e;
    }
    *q = (quat){c[0], c[1], c[2], c[3]};
    return MSG_OK;
}

/* The orientation, if any: none leaves out->form NONE and q the identity; `required` says the
 * update has nothing else (no position, translation or parent) and so needs one. */
static enum msg_err parse_orientation(struct parse *p, struct msg_update *out, bool required)
{
    const cJSON *const *f = p->f;
    int forms = (f[F_Q] != NULL) + (f[F_AXIS] || f[F_ANGLE]) + (f[F_ROTVEC] != NULL) +
                (f[F_EULER] || f[F_ORDER]);
    out->q = quat_identity();
    if (forms == 0 && !required)
        return MSG_OK;
    if (forms == 0)
        return fail(p, MSG_ERR_MISSING_FIELD,
                    "an orientation is required (q, axis+angle, rotvec or euler+order), or p, dp "
                    "or parent");
    if (forms > 1)
        return fail(p, MSG_ERR_BAD_ORIENTATION,
                    "exactly one of q, axis+angle, rotvec, euler+order is allowed");
    bool deg = false;
    enum msg_err e = get_bool(p, f[F_DEG], &deg, "deg must be true or false");
    if (e)
        return e;
    double scale = deg ? QUAT_DEG_TO_RAD : 1.0;
    double c[4];
    quat q;

    if (f[F_Q] && cJSON_IsObject(f[F_Q])) {
        out->form = MSG_ORIENT_Q_NAMED;
        if ((e = parse_q_named(p, f[F_Q], &q)))
            return e;
    } else if (f[F_Q]) {
        out->form = MSG_ORIENT_Q;
        if ((e = get_vector(p, f[F_Q], c, 4, "q must be an array of 4 numbers or an object",
                            "q needs 4 numbers")))
            return e;
        q = (quat){c[0], c[1], c[2], c[3]};
    } else if (f[F_AXIS] || f[F_ANGLE]) {
        out->form = MSG_ORIENT_AXIS_ANGLE;
        if (!f[F_ANGLE])
            return fail(p, MSG_ERR_MISSING_FIELD, "axis needs angle");
        if (!f[F_AXIS])
            return fail(p, MSG_ERR_MISSING_FIELD, "angle needs axis");
        double angle;
        if ((e = get_vector(p, f[F_AXIS], c, 3, "axis must be an array of 3 numbers",
                            "axis needs 3 numbers")))
            return e;
        if ((e = get_number(p, f[F_ANGLE], &angle, "angle must be a number")))
            return e;
        vec3 axis = {c[0], c[1], c[2]};
        angle *= scale;
        if (vec3_norm(axis) < MSG_ZERO_NORM) {
            if (angle != 0.0)
                return fail(p, MSG_ERR_BAD_ORIENTATION, "zero axis with a non-zero angle");
            q = quat_identity();
        } else {
            q = quat_from_axis_angle(axis, angle);
        }
    } else if (f[F_ROTVEC]) {
        out->form = MSG_ORIENT_ROTVEC;
        if ((e = get_vector(p, f[F_ROTVEC], c, 3, "rotvec must be an array of 3 numbers",
                            "rotvec needs 3 numbers")))
            return e;
        vec3 r = {c[0] * scale, c[1] * scale, c[2] * scale};
        if (!isfinite(vec3_norm(r)))
            return fail(p, MSG_ERR_NON_FINITE, "rotvec angle is not finite");
        q = quat_from_rotvec(r);
    } else {
        out->form = MSG_ORIENT_EULER;
        if (!f[F_ORDER])
            return fail(p, MSG_ERR_MISSING_FIELD, "euler needs order");
        if (!f[F_EULER])
            return fail(p, MSG_ERR_MISSING_FIELD, "order needs euler");
        if ((e = get_vector(p, f[F_EULER], c, 3, "euler must be an array of 3 numbers",
                            "euler needs 3 numbers")))
            return e;
        if (!cJSON_IsString(f[F_ORDER]))
            return fail(p, MSG_ERR_BAD_TYPE, "order must be a string");
        vec3 a = {c[0] * scale, c[1] * scale, c[2] * scale};
        if (!quat_euler_seq_valid(f[F_ORDER]->valuestring) ||
            !quat_from_euler(f[F_ORDER]->valuestring, a, &q))
            return fail(p, MSG_ERR_BAD_ORDER, "order must be one of the 24 Euler sequences");
    }
    return finish_quat(p, q, out);
}

/* ---- Fields of the ops ------------------------------------------------------------------ */

bool msg_glob_valid(const char *s, size_t n, const char **why)
{
    static const char *ignored;
    if (why == NULL)
        why = &ignored;
    if (n == 0 || n > MSG_GLOB_MAX) {
        *why = "a glob must be 1 to " MSG_STR(MSG_GLOB_MAX) " bytes";
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        unsigned char c = (unsigned char)s[i];
        if (c <= 0x20 || c >= 0x7f) {
            *why = "a glob must be printable ASCII without spaces";
            return false;
        }
    }
    char text[MSG_GLOB_MAX + 1];
    memcpy(text, s, n);
    text[n] = '\0';
    if (glob_elements(text) > MSG_GLOB_ELEMENTS_MAX) {
        *why = "a glob may have at most " MSG_STR(MSG_GLOB_ELEMENTS_MAX) " single-byte elements "
                                                                         "(no name is longer)";
        return false;
    }
    return true;
}

static enum msg_err parse_mode(struct parse *p, const cJSON *v, enum msg_mode *mode)
{
    if (v == NULL)
        return MSG_OK;
    if (!cJSON_IsString(v))
        return fail(p, MSG_ERR_BAD_TYPE, "mode must be a string");
    if (!msg_mode_from_name(v->valuestring, strlen(v->valuestring), mode))
        return fail(p, MSG_ERR_BAD_VALUE, "mode must be snap, follow or interp");
    return MSG_OK;
}

/* "tau_ms" or "delay_ms": absent (keep), null (the daemon's), a number of ms in 0..max, or, where
 * auto_ok, "auto". */
static enum msg_err parse_setting(struct parse *p, const cJSON *v, bool auto_ok, double max,
                                  enum msg_setting *kind, double *ms, const char *type,
                                  const char *range)
{
    if (v == NULL)
        return MSG_OK;
    if (cJSON_IsNull(v)) {
        *kind = MSG_SETTING_DAEMON;
        return MSG_OK;
    }
    if (auto_ok && cJSON_IsString(v)) {
        if (strcmp(v->valuestring, "auto") != 0)
            return fail(p, MSG_ERR_BAD_VALUE, type);
        *kind = MSG_SETTING_AUTO;
        return MSG_OK;
    }
    enum msg_err e = get_number(p, v, ms, type);
    if (e)
        return e;
    if (!(*ms >= 0 && *ms <= max))
        return fail(p, MSG_ERR_BAD_VALUE, range);
    *kind = MSG_SETTING_VALUE;
    return MSG_OK;
}

static enum msg_err parse_smoothing(struct parse *p, struct msg_smoothing *s)
{
    enum msg_err e = parse_setting(p, p->f[F_TAU_MS], false, MSG_TAU_MS_MAX, &s->tau, &s->tau_ms,
                                   "tau_ms must be a number or null",
                                   "tau_ms must be in 0.." MSG_STR(MSG_TAU_MS_MAX));
    if (e)
        return e;
    return parse_setting(p, p->f[F_DELAY_MS], true, MSG_DELAY_MS_MAX, &s->delay, &s->delay_ms,
                         "delay_ms must be a number, \"auto\" or null",
                         "delay_ms must be in 0.." MSG_STR(MSG_DELAY_MS_MAX));
}

static const char name_rule[] = "name must be 1 to " MSG_STR(MSG_NAME_MAX) " of [A-Za-z0-9_.:/-]";

/* "parent": absent (keep), null (detach) or a valid name. */
static enum msg_err parse_parent(struct parse *p, const cJSON *v, struct msg_update *out)
{
    if (v == NULL)
        return MSG_OK;
    if (cJSON_IsNull(v)) {
        out->parent = MSG_PARENT_NONE;
        return MSG_OK;
    }
    out->parent = MSG_PARENT_NAME;
    return get_name(p, v, out->parent_name, &out->parent_len, "", "parent must be a name or null",
                    "parent must be 1 to " MSG_STR(MSG_NAME_MAX) " of [A-Za-z0-9_.:/-]");
}

/* set and rotate: name, then the orientation (optional when a position, translation or parent
 * is given), p (set) or dp (rotate), parent, seq, t, teleport, mode and, for rotate, frame. */
static enum msg_err parse_update(struct parse *p, enum msg_op op, struct msg_update *out)
{
    const cJSON *const *f = p->f;
    bool rotate = msg_op_shape(op) == MSG_SHAPE_ROTATE;
    const cJSON *pos = rotate ? f[F_DP] : f[F_P];
    out->op = op;
    enum msg_err e = get_name(p, f[F_NAME], out->name, &out->name_len, "name is required",
                              "name must be a string", name_rule);
    if (e || (e = parse_orientation(p, out, pos == NULL && f[F_PARENT] == NULL)))
        return e;
    if (pos != NULL) {
        if ((e = rotate ? get_vec3(p, pos, &out->p, "dp must be an array of 3 numbers",
                                   "dp needs 3 numbers")
                        : get_vec3(p, pos, &out->p, "p must be an array of 3 numbers",
                                   "p needs 3 numbers")))
            return e;
        out->has_p = true;
    }
    if ((e = parse_parent(p, f[F_PARENT], out)))
        return e;
    if (f[F_SEQ]) {
        double s;
        if ((e = get_number(p, f[F_SEQ], &s, "seq must be a number")))
            return e;
        if (!msg_rule_seq(s))
            return fail(p, MSG_ERR_BAD_VALUE, "seq must be an integer in 0.." MSG_STR(MSG_SEQ_MAX));
        out->has_seq = true;
        out->seq = (uint32_t)s;
    }
    if (f[F_T]) {
        if ((e = get_number(p, f[F_T], &out->t, "t must be a number")))
            return e;
        out->has_t = true;
    }
    if ((e = get_bool(p, f[F_TELEPORT], &out->teleport, "teleport must be true or false")) ||
        (e = parse_mode(p, f[F_MODE], &out->mode)) || (e = parse_smoothing(p, &out->smoothing)))
        return e;
    if (rotate && f[F_FRAME]) {
        const cJSON *v = f[F_FRAME];
        if (!cJSON_IsString(v))
            return fail(p, MSG_ERR_BAD_TYPE, "frame must be a string");
        if (!msg_space_from_name(v->valuestring, strlen(v->valuestring), &out->space))
            return fail(p, MSG_ERR_BAD_VALUE, "frame must be world or local");
    }
    return MSG_OK;
}

static enum msg_err parse_glob(struct parse *p, const cJSON *v, struct msg_glob *g)
{
    if (!cJSON_IsString(v))
        return fail(p, MSG_ERR_BAD_TYPE, "filter must be a glob or an array of globs");
    size_t n = strlen(v->valuestring);
    const char *why;
    if (!msg_glob_valid(v->valuestring, n, &why))
        return fail(p, MSG_ERR_BAD_VALUE, why);
    memcpy(g->text, v->valuestring, n + 1);
    g->len = (uint8_t)n;
    return MSG_OK;
}

static enum msg_err parse_filter(struct parse *p, const cJSON *v, struct msg_request *out)
{
    if (v == NULL)
        return MSG_OK;
    if (cJSON_IsString(v)) {
        out->n_filters = 1;
        return parse_glob(p, v, &out->filters[0]);
    }
    if (!cJSON_IsArray(v))
        return fail(p, MSG_ERR_BAD_TYPE, "filter must be a glob or an array of globs");
    size_t n = 0;
    for (const cJSON *c = v->child; c; c = c->next) {
        if (n == MSG_FILTER_MAX)
            return fail(p, MSG_ERR_BAD_VALUE,
                        "filter needs 1 to " MSG_STR(MSG_FILTER_MAX) " globs");
        enum msg_err e = parse_glob(p, c, &out->filters[n]);
        if (e)
            return e;
        n++;
    }
    if (n == 0)
        return fail(p, MSG_ERR_BAD_VALUE, "filter needs 1 to " MSG_STR(MSG_FILTER_MAX) " globs");
    out->n_filters = n;
    return MSG_OK;
}

static enum msg_err parse_cookie(struct parse *p, const cJSON *v, struct msg_request *out)
{
    if (v == NULL)
        return MSG_OK;
    if (!cJSON_IsString(v))
        return fail(p, MSG_ERR_BAD_COOKIE, "cookie must be a string of hex digits");
    size_t n = strlen(v->valuestring);
    if (!msg_rule_cookie(v->valuestring, n))
        return fail(p, MSG_ERR_BAD_COOKIE,
                    "cookie must be 1 to " MSG_STR(MSG_COOKIE_HEX_MAX) " hex digits");
    memcpy(out->cookie, v->valuestring, n + 1);
    out->cookie_len = n;
    return MSG_OK;
}

static enum msg_err parse_list(struct parse *p, struct msg_request *out)
{
    enum msg_err e = parse_filter(p, p->f[F_FILTER], out);
    if (e || p->f[F_AFTER] == NULL)
        return e;
    out->has_after = true;
    return get_name(p, p->f[F_AFTER], out->after, &out->after_len, "", "after must be a string",
                    "after must be a valid name");
}

static enum msg_err parse_subscribe(struct parse *p, struct msg_request *out)
{
    enum msg_err e = parse_filter(p, p->f[F_FILTER], out);
    if (e ||
        (e = get_bool(p, p->f[F_VELOCITY], &out->velocity, "velocity must be true or false")) ||
        (e = get_bool(p, p->f[F_TAP], &out->tap, "tap must be true or false")))
        return e;
    if (out->tap && (p->f[F_HZ] != NULL || p->f[F_SPACE] != NULL || out->velocity))
        return fail(p, MSG_ERR_BAD_VALUE, "a tap takes no hz, space or velocity");
    const cJSON *sp = p->f[F_SPACE];
    if (sp != NULL && !cJSON_IsString(sp))
        return fail(p, MSG_ERR_BAD_TYPE, "space must be a string");
    if (sp != NULL &&
        !msg_space_from_name(sp->valuestring, strlen(sp->valuestring), &out->sub_space))
        return fail(p, MSG_ERR_BAD_VALUE, "space must be world or local");
    if (p->f[F_HZ] == NULL)
        return MSG_OK;
    if ((e = get_number(p, p->f[F_HZ], &out->hz, "hz must be a number")))
        return e;
    if (!(out->hz >= MSG_HZ_MIN && out->hz <= MSG_HZ_MAX))
        return fail(p, MSG_ERR_BAD_VALUE,
                    "hz must be in [" MSG_STR(MSG_HZ_MIN) ", " MSG_STR(MSG_HZ_MAX) "]");
    out->has_hz = true;
    return MSG_OK;
}

/* key, ctr and tag: all three or none. The tag's place (the last member) and its value are the
 * daemon's to check, on the raw bytes (auth_find_tag); here only its form. */
static enum msg_err parse_auth(struct parse *p, struct msg_request *out)
{
    const cJSON *key = p->f[F_KEY], *ctr = p->f[F_CTR], *tag = p->f[F_TAG];
    if (key == NULL && ctr == NULL && tag == NULL)
        return MSG_OK;
    if (key == NULL || ctr == NULL || tag == NULL)
        return fail(p, MSG_ERR_BAD_AUTH, MSG_AUTH_FAILED);
    if (!cJSON_IsString(key) || !cJSON_IsString(tag))
        return fail(p, MSG_ERR_BAD_TYPE, "key and tag must be strings");
    size_t n = strlen(key->valuestring);
    if (!msg_rule_key(key->valuestring, n))
        return fail(p, MSG_ERR_BAD_VALUE,
                    "key must be 1 to " MSG_STR(MSG_KEY_NAME_MAX) " of [A-Za-z0-9_.-]");
    double c;
    enum msg_err e = get_number(p, ctr, &c, "ctr must be a number");
    if (e)
        return e;
    if (!msg_rule_ctr(c))
        return fail(p, MSG_ERR_BAD_VALUE, "ctr must be an integer in 1.." MSG_STR(MSG_CTR_MAX));
    size_t t = strlen(tag->valuestring);
    if (!msg_rule_tag(tag->valuestring, t))
        return fail(p, MSG_ERR_BAD_AUTH, MSG_AUTH_FAILED);
    memcpy(out->key, key->valuestring, n + 1);
    out->key_len = n;
    out->ctr = (uint64_t)c;
    out->has_auth = true;
    return MSG_OK;
}

/* lookup: the two frames, both required. */
static enum msg_err parse_lookup(struct parse *p, struct msg_request *out)
{
    enum msg_err e = get_name(p, p->f[F_FROM], out->from, &out->from_len, "from is required",
                              "from must be a string", "from must be a valid name");
    if (e)
        return e;
    return get_name(p, p->f[F_TO], out->to, &out->to_len, "to is required", "to must be a string",
                    "to must be a valid name");
}

/* The members of obj into p's slots (empty before: the first of a repeated key), and whether a
 * key appears twice (*repeated): a field's slot found taken says so at no cost; only keys of no
 * field must be compared among themselves, as has_duplicate does. False if obj has more than
 * MSG_MEMBERS_MAX members, counted into *n (*repeated is then not set). */
static bool slot_members(struct parse *p, const cJSON *obj, size_t *n, bool *repeated)
{
    *n = count_members(obj);
    if (*n > MSG_MEMBERS_MAX)
        return false;
    size_t unknown = 0;
    *repeated = false;
    for (const cJSON *m = obj->child; m; m = m->next) {
        int i = field_of(m->string);
        if (i < 0)
            unknown++;
        else if (p->f[i] == NULL)
            p->f[i] = m;
        else
            *repeated = true;
    }
    if (!*repeated && unknown > 1)
        *repeated = has_duplicate(obj, *n);
    return true;
}

/* One batch item: a set, rotate or delete as it would be sent alone, without the envelope that
 * is the batch's (id, ack, cookie, authentication, and no batch inside a batch). */
static enum msg_err parse_item(struct parse *p, const cJSON *v, struct msg_update *out)
{
    static const int envelope[] = {F_ID, F_ACK, F_COOKIE, F_KEY, F_CTR, F_TAG, F_ITEMS};
    size_t n;
    bool repeated;
    if (!cJSON_IsObject(v))
        return fail(p, MSG_ERR_NOT_OBJECT, "a batch item must be an object");
    if (!slot_members(p, v, &n, &repeated))
        return fail(p, MSG_ERR_TOO_LARGE,
                    "more than " MSG_STR(MSG_MEMBERS_MAX) " members in one object");
    if (repeated)
        return fail(p, MSG_ERR_DUPLICATE_KEY, "a key appears twice");
    enum msg_op op;
    enum msg_err e = parse_op(p, p->f[F_OP], &op);
    if (e)
        return e;
    if (op != MSG_OP_SET && op != MSG_OP_ROTATE && op != MSG_OP_DELETE)
        return fail(p, MSG_ERR_BAD_VALUE, "a batch item is a set, rotate or delete");
    for (size_t i = 0; i < sizeof envelope / sizeof envelope[0]; i++) {
        if (p->f[envelope[i]] != NULL)
            return fail(p, MSG_ERR_BAD_VALUE,
                        "id, ack, cookie, key, ctr, tag and items belong to the batch, not items");
    }
    if (op == MSG_OP_DELETE) {
        out->op = op;
        return get_name(p, p->f[F_NAME], out->name, &out->name_len, "name is required",
                        "name must be a string", name_rule);
    }
    return parse_update(p, op, out);
}

/* batch: each item into the caller's array, its own error kept with it (the batch is still
 * MSG_OK, so the valid items apply). */
static enum msg_err parse_batch(struct parse *p, struct msg_request *out)
{
    const cJSON *v = p->f[F_ITEMS];
    if (v == NULL)
        return fail(p, MSG_ERR_MISSING_FIELD, "items is required");
    if (!cJSON_IsArray(v))
        return fail(p, MSG_ERR_BAD_TYPE, "items must be an array of requests");
    size_t n = 0;
    for (const cJSON *c = v->child; c; c = c->next)
        n++;
    if (n == 0)
        return fail(p, MSG_ERR_BAD_VALUE, "items needs at least one request");
    if (n > out->items_cap || n > MSG_BATCH_MAX)
        return fail(p, MSG_ERR_TOO_LARGE, "more items than one batch may have");
    size_t i = 0;
    for (const cJSON *c = v->child; c; c = c->next) {
        struct parse ip = {.detail = ""};
        struct msg_update *u = &out->items[i++];
        memset(u, 0, sizeof *u);
        u->err = parse_item(&ip, c, u);
        u->err_detail = u->err != MSG_OK ? ip.detail : NULL;
    }
    out->n_items = n;
    return MSG_OK;
}

static enum msg_err parse_fields(struct parse *p, struct msg_request *out)
{
    enum msg_err e = parse_cookie(p, p->f[F_COOKIE], out);
    if (e || (e = parse_auth(p, out)))
        return e;
    enum msg_shape shape = msg_op_shape(out->op);
    if ((shape == MSG_SHAPE_SET || shape == MSG_SHAPE_ROTATE || shape == MSG_SHAPE_BATCH) &&
        (e = get_bool(p, p->f[F_ACK], &out->ack, "ack must be true or false")))
        return e;
    switch (shape) {
    case MSG_SHAPE_SET:
    case MSG_SHAPE_ROTATE:
        return parse_update(p, out->op, &out->u);
    case MSG_SHAPE_NAME:
        out->u.op = out->op;
        return get_name(p, p->f[F_NAME], out->u.name, &out->u.name_len, "name is required",
                        "name must be a string", name_rule);
    case MSG_SHAPE_LIST:
        return parse_list(p, out);
    case MSG_SHAPE_SUBSCRIBE:
        return parse_subscribe(p, out);
    case MSG_SHAPE_LOOKUP:
        return parse_lookup(p, out);
    case MSG_SHAPE_BATCH:
        return parse_batch(p, out);
    case MSG_SHAPE_NONE:
        break;
    }
    return MSG_OK;
}

/* The object's members: slots, duplicates, then id, op and the op's fields. */
static enum msg_err parse_object(struct parse *p, const cJSON *root, struct msg_request *out)
{
    size_t n;
    bool repeated;
    if (!slot_members(p, root, &n, &repeated))
        return fail(p, MSG_ERR_TOO_LARGE,
                    "more than " MSG_STR(MSG_MEMBERS_MAX) " members in one object");
    enum msg_err e;
    if (p->f[F_ID] && (e = parse_id(p, p->f[F_ID], &out->id)))
        return e;
    enum msg_err op_err = parse_op(p, p->f[F_OP], &out->op);
    const char *op_detail = p->detail;
    if (repeated)
        return fail(p, MSG_ERR_DUPLICATE_KEY, "a key appears twice");
    if (op_err)
        return fail(p, op_err, op_detail);
    return parse_fields(p, out);
}

/* The tree of buf by cJSON, and its checks: what follows the value, the strings, an object. */
static enum msg_err parse_with_cjson(struct parse *p, const char *buf, size_t len,
                                     struct msg_request *out)
{
    const char *end = NULL;
    cJSON *root = cJSON_ParseWithLengthOpts(buf, len, &end, false);
    if (root == NULL)
        return fail(p, MSG_ERR_BAD_JSON, "not valid JSON");
    size_t used = (size_t)(end - buf);
    enum msg_err e = MSG_OK;
    for (size_t i = used; i < len && e == MSG_OK; i++) {
        if (!is_ws(buf[i]))
            e = fail(p, MSG_ERR_BAD_JSON, "trailing bytes after the JSON value");
    }
    if (e == MSG_OK)
        e = scan_strings(p, buf, used);
    if (e == MSG_OK && !cJSON_IsObject(root))
        e = fail(p, MSG_ERR_NOT_OBJECT, "a request must be a JSON object");
    if (e == MSG_OK)
        e = parse_object(p, root, out);
    cJSON_Delete(root);
    return e;
}

/* *out as the parse starts: everything but the 2 KiB of globs, which n_filters guards (this runs
 * per datagram). */
static void reset_request(struct msg_request *out, struct msg_update *items, size_t items_cap)
{
    memset(out, 0, offsetof(struct msg_request, filters));
    memset((char *)out + offsetof(struct msg_request, has_after), 0,
           sizeof *out - offsetof(struct msg_request, has_after));
    out->items = items;
    out->items_cap = items != NULL ? items_cap : 0;
}

/* msg_parse_request, with the fast paths (msg_fast.h) tried first when fast: the typed reader,
 * then the tree reader. The tree is an object of plain ASCII strings with nothing after it, so
 * the checks of parse_with_cjson hold for it by construction, and parse_object gives what it
 * gives cJSON's identical tree. */
enum parse_path {
    PATH_REFERENCE, /* cJSON alone */
    PATH_TREE,      /* the tree reader, then cJSON */
    PATH_FAST       /* the typed reader, the tree reader, then cJSON: the daemon's */
};

static enum msg_err parse_request(struct msg_parse_arena *arena, const char *buf, size_t len,
                                  size_t max_len, struct msg_request *out, struct msg_update *items,
                                  size_t items_cap, const char **detail, enum parse_path path)
{
    reset_request(out, items, items_cap);
    if (path == PATH_FAST && len <= max_len && buf != NULL && msg_fast_request(buf, len, out)) {
        if (detail)
            *detail = "";
        return MSG_OK;
    }
    if (path == PATH_FAST)
        reset_request(out, items, items_cap);

    struct parse p = {.detail = ""}; /* after the typed reader: its slots are 35 pointers */
    enum msg_err e;
    if (len > max_len) {
        e = fail(&p, MSG_ERR_TOO_LARGE, "the datagram exceeds the request size limit");
    } else if (buf == NULL || len == 0) {
        e = fail(&p, MSG_ERR_BAD_JSON, "empty datagram");
    } else {
        cJSON nodes[MSG_FAST_STACK_NODES];
        char text[MSG_FAST_STACK_TEXT];
        struct msg_parse_arena on_stack = {nodes, text, MSG_FAST_STACK_NODES, MSG_FAST_STACK_TEXT,
                                           0,     0};
        const cJSON *root =
            path != PATH_REFERENCE ? msg_fast_parse(buf, len, arena ? arena : &on_stack) : NULL;
        e = root != NULL ? parse_object(&p, root, out) : parse_with_cjson(&p, buf, len, out);
    }
    if (detail)
        *detail = e ? p.detail : "";
    return e;
}

enum msg_err msg_parse_request(const char *buf, size_t len, size_t max_len, struct msg_request *out,
                               struct msg_update *items, size_t items_cap, const char **detail)
{
    return parse_request(NULL, buf, len, max_len, out, items, items_cap, detail, PATH_FAST);
}

enum msg_err msg_parse_request_in(struct msg_parse_arena *a, const char *buf, size_t len,
                                  size_t max_len, struct msg_request *out, struct msg_update *items,
                                  size_t items_cap, const char **detail)
{
    return parse_request(a, buf, len, max_len, out, items, items_cap, detail, PATH_FAST);
}

enum msg_err msg_parse_request_tree(struct msg_parse_arena *a, const char *buf, size_t len,
                                    size_t max_len, struct msg_request *out,
                                    struct msg_update *items, size_t items_cap, const char **detail)
{
    return parse_request(a, buf, len, max_len, out, items, items_cap, detail, PATH_TREE);
}

enum msg_err msg_parse_request_reference(const char *buf, size_t len, size_t max_len,
                                         struct msg_request *out, struct msg_update *items,
                                         size_t items_cap, const char **detail)
{
    return parse_request(NULL, buf, len, max_len, out, items, items_cap, detail, PATH_REFERENCE);
}
