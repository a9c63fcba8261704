/* proto/msg_typed.c: the typed fast path (msg_fast_request in msg_fast.h). One pass over the
 * bytes of a plain set, rotate or batch straight into struct msg_request: no tree, keys matched
 * where they lie, only the name, cookie and key copied out.
 *
 * It takes a request only when every member is one it knows for that op, every value has the
 * type and the range the protocol asks, and nothing repeats; then the result is what the
 * reference parser gives, field for field (the value rules are msg_rules.h's, the orientation is
 * normalized by the same quat_normalize). Anything else, an error included, it declines, and the
 * caller starts over with the tree paths, so every error code and detail is theirs. */
#include "msg_fast.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "msg.h"
#include "msg_rules.h"
#include "quat.h"

/* The members the fast path knows, one bit each in an object's mask of those seen. */
enum typed_key {
    K_OP,
    K_NAME,
    K_Q,
    K_AXIS,
    K_ANGLE,
    K_P,
    K_DP,
    K_PARENT,
    K_SEQ,
    K_T,
    K_TELEPORT,
    K_ACK,
    K_ID,
    K_COOKIE,
    K_KEY,
    K_CTR,
    K_TAG,
    K_ITEMS,
    K_OTHER
};

#define BIT(k) (1u << (k))
#define UPDATE_KEYS                                                                                \
    (BIT(K_OP) | BIT(K_NAME) | BIT(K_Q) | AXIS_ANGLE | BIT(K_PARENT) | BIT(K_SEQ) | BIT(K_T) |     \
     BIT(K_TELEPORT))
#define AXIS_ANGLE    (BIT(K_AXIS) | BIT(K_ANGLE))
#define ENVELOPE_KEYS (BIT(K_OP) | BIT(K_ACK) | BIT(K_ID) | BIT(K_COOKIE) | AUTH_KEYS)
#define AUTH_KEYS     (BIT(K_KEY) | BIT(K_CTR) | BIT(K_TAG))

struct typed {
    const char *p, *end;
};

/* A string's bytes where they lie: no escapes, so they are its value. */
struct span {
    const char *s;
    size_t n;
};

/* The fields of one set, rotate or delete as read, before the rules. */
struct update_fields {
    enum msg_op op;
    struct span name, parent;
    bool parent_null;
    double q[4], axis[3], angle, pos[3];
    double seq, t;
    bool teleport;
};

static bool is_ws(char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

static void skip_ws(struct typed *r)
{
    while (r->p < r->end && is_ws(*r->p))
        r->p++;
}

/* The next byte past whitespace is c: taken. */
static bool take(struct typed *r, char c)
{
    skip_ws(r);
    if (r->p >= r->end || *r->p != c)
        return false;
    r->p++;
    return true;
}

/* After a member or element: ',' (true, *more) or the closing byte (true, !*more). */
static bool next_or_close(struct typed *r, char close, bool *more)
{
    skip_ws(r);
    if (r->p >= r->end)
        return false;
    char c = *r->p++;
    *more = c == ',';
    return c == ',' || c == close;
}

/* Inlined: it runs for every key, and a call's saving of registers cost more than its work. */
__attribute__((always_inline)) static inline bool read_string(struct typed *r, struct span *out)
{
    skip_ws(r);
    if (r->p >= r->end || *r->p != '"')
        return false;
    const char *close = msg_fast_plain_end(r->p + 1, r->end);
    if (close == NULL)
        return false;
    *out = (struct span){r->p + 1, (size_t)(close - r->p - 1)};
    r->p = close + 1;
    return true;
}

/* A finite number. */
static bool read_number(struct typed *r, double *out)
{
    skip_ws(r);
    size_t n = msg_fast_number(r->p, (size_t)(r->end - r->p), out);
    r->p += n;
    return n > 0 && isfinite(*out);
}

/* An array of exactly n finite numbers. */
static bool read_numbers(struct typed *r, double *out, int n)
{
    if (!take(r, '['))
        return false;
    for (int i = 0; i < n; i++) {
        bool more;
        if (!read_number(r, &out[i]) || !next_or_close(r, ']', &more) || more != (i < n - 1))
            return false;
    }
    return true;
}

/* true or false; null too where null_ok (*is_null then). */
static bool read_literal(struct typed *r, bool *value, bool null_ok, bool *is_null)
{
    skip_ws(r);
    size_t left = (size_t)(r->end - r->p);
    if (left >= 4 && memcmp(r->p, "true", 4) == 0) {
        *value = true;
        r->p += 4;
    } else if (left >= 5 && memcmp(r->p, "false", 5) == 0) {
        *value = false;
        r->p += 5;
    } else if (null_ok && left >= 4 && memcmp(r->p, "null", 4) == 0) {
        *is_null = true;
        r->p += 4;
    } else {
        return false;
    }
    return true;
}

static bool read_bool(struct typed *r, bool *value)
{
    return read_literal(r, value, false, NULL);
}

static bool span_is(struct span s, const char *text, size_t n)
{
    return s.n == n && memcmp(s.s, text, n) == 0;
}

#define SPAN_IS(s, literal) span_is(s, literal, sizeof(literal) - 1)

/* The key's member, by its first byte and then whole. */
static enum typed_key key_of(struct span k)
{
    if (k.n == 0)
        return K_OTHER;
    switch (k.s[0]) {
    case 'o':
        return SPAN_IS(k, "op") ? K_OP : K_OTHER;
    case 'n':
        return SPAN_IS(k, "name") ? K_NAME : K_OTHER;
    case 'q':
        return k.n == 1 ? K_Q : K_OTHER;
    case 'p':
        return k.n == 1 ? K_P : SPAN_IS(k, "parent") ? K_PARENT : K_OTHER;
    case 'd':
        return SPAN_IS(k, "dp") ? K_DP : K_OTHER;
    case 's':
        return SPAN_IS(k, "seq") ? K_SEQ : K_OTHER;
    case 't':
        return k.n == 1                 ? K_T
               : SPAN_IS(k, "teleport") ? K_TELEPORT
               : SPAN_IS(k, "tag")      ? K_TAG
                                        : K_OTHER;
    case 'a':
        return SPAN_IS(k, "ack")     ? K_ACK
               : SPAN_IS(k, "axis")  ? K_AXIS
               : SPAN_IS(k, "angle") ? K_ANGLE
                                     : K_OTHER;
    case 'i':
        return SPAN_IS(k, "id") ? K_ID : SPAN_IS(k, "items") ? K_ITEMS : K_OTHER;
    case 'c':
        return SPAN_IS(k, "cookie") ? K_COOKIE : SPAN_IS(k, "ctr") ? K_CTR : K_OTHER;
    case 'k':
        return SPAN_IS(k, "key") ? K_KEY : K_OTHER;
    default:
        return K_OTHER;
    }
}

/* The next member's key and its ':', marked in *seen; false for an unknown or repeated key. */
static bool read_key(struct typed *r, uint32_t *seen, enum typed_key *key)
{
    struct span k;
    if (!read_string(r, &k) || !take(r, ':'))
        return false;
    *key = key_of(k);
    if (*key == K_OTHER || (*seen & BIT(*key)))
        return false;
    *seen |= BIT(*key);
    return true;
}

/* The ops of the fast path; any other is declined. */
static bool read_op(struct typed *r, enum msg_op *op)
{
    struct span s;
    if (!read_string(r, &s))
        return false;
    *op = SPAN_IS(s, "set")      ? MSG_OP_SET
          : SPAN_IS(s, "rotate") ? MSG_OP_ROTATE
          : SPAN_IS(s, "delete") ? MSG_OP_DELETE
          : SPAN_IS(s, "batch")  ? MSG_OP_BATCH
                                 : MSG_OP_NONE;
    return *op != MSG_OP_NONE;
}

static bool read_parent(struct typed *r, struct update_fields *f)
{
    skip_ws(r);
    if (r->p < r->end && *r->p == '"')
        return read_string(r, &f->parent);
    bool unused;
    return read_literal(r, &unused, true, &f->parent_null) && f->parent_null;
}

/* One member of a set, rotate or delete (key already read): false for the envelope's keys. */
static bool read_update_member(struct typed *r, enum typed_key key, struct update_fields *f)
{
    switch (key) {
    case K_OP:
        return read_op(r, &f->op);
    case K_NAME:
        return read_string(r, &f->name);
    case K_Q:
        return read_numbers(r, f->q, 4);
    case K_AXIS:
        return read_numbers(r, f->axis, 3);
    case K_ANGLE:
        return read_number(r, &f->angle);
    case K_P:
    case K_DP:
        return read_numbers(r, f->pos, 3);
    case K_PARENT:
        return read_parent(r, f);
    case K_SEQ:
        return read_number(r, &f->seq);
    case K_T:
        return read_number(r, &f->t);
    case K_TELEPORT:
        return read_bool(r, &f->teleport);
    default:
        return false;
    }
}

/* The string into dst (which has room, and is zeroed past it as the caller's memory is), its
 * length into *len. */
static void copy_span(struct span s, char *dst, size_t *len)
{
    memcpy(dst, s.s, s.n);
    dst[s.n] = '\0';
    *len = s.n;
}

static bool copy_name(struct span s, char *dst, size_t *len)
{
    if (!msg_name_valid(s.s, s.n))
        return false;
    copy_span(s, dst, len);
    return true;
}

/* The orientation, as parse_orientation and finish_quat make it: q, or axis and angle (radians),
 * or none when a position or a parent is given. */
static bool finish_orientation(const struct update_fields *f, uint32_t seen, struct msg_update *u)
{
    quat q;
    if ((seen & BIT(K_Q)) && (seen & AXIS_ANGLE))
        return false; /* two forms: bad_orientation */
    if (seen & BIT(K_Q)) {
        u->form = MSG_ORIENT_Q;
        q = (quat){f->q[0], f->q[1], f->q[2], f->q[3]};
    } else if (seen & AXIS_ANGLE) {
        vec3 axis = {f->axis[0], f->axis[1], f->axis[2]};
        if ((seen & AXIS_ANGLE) != AXIS_ANGLE || (vec3_norm(axis) < MSG_ZERO_NORM && f->angle != 0))
            return false; /* one without the other, or a zero axis with an angle */
        u->form = MSG_ORIENT_AXIS_ANGLE;
        q = vec3_norm(axis) < MSG_ZERO_NORM ? quat_identity()
                                            : quat_from_axis_angle(axis, f->angle);
    } else if (seen & (BIT(K_P) | BIT(K_DP) | BIT(K_PARENT))) {
        u->q = quat_identity();
        return true;
    } else {
        return false; /* nothing to do: missing_field */
    }
    return quat_is_finite(q) && quat_norm(q) >= MSG_ZERO_NORM && quat_normalize(q, &u->q);
}

/* The rules of parse_update on what was read (seen: its members), into u (zeroed). */
static bool finish_update(const struct update_fields *f, uint32_t seen, struct msg_update *u)
{
    bool rotate = f->op == MSG_OP_ROTATE;
    if (f->op != MSG_OP_SET && !rotate && f->op != MSG_OP_DELETE)
        return false;
    uint32_t allowed =
        f->op == MSG_OP_DELETE ? BIT(K_OP) | BIT(K_NAME) : UPDATE_KEYS | BIT(rotate ? K_DP : K_P);
    if (!(seen & BIT(K_OP)) || (seen & ~allowed) || !(seen & BIT(K_NAME)))
        return false;
    u->op = f->op;
    if (!copy_name(f->name, u->name, &u->name_len))
        return false;
    if (f->op == MSG_OP_DELETE)
        return true;
    if (!finish_orientation(f, seen, u))
        return false;
    if (seen & (BIT(K_P) | BIT(K_DP))) {
        u->has_p = true;
        u->p = (vec3){f->pos[0], f->pos[1], f->pos[2]};
    }
    if (seen & BIT(K_PARENT)) {
        u->parent = f->parent_null ? MSG_PARENT_NONE : MSG_PARENT_NAME;
        if (!f->parent_null && !copy_name(f->parent, u->parent_name, &u->parent_len))
            return false;
    }
    if (seen & BIT(K_SEQ)) {
        if (!msg_rule_seq(f->seq))
            return false;
        u->has_seq = true;
        u->seq = (uint32_t)f->seq;
    }
    u->has_t = (seen & BIT(K_T)) != 0;
    u->t = u->has_t ? f->t : 0;
    u->teleport = f->teleport;
    return true;
}

/* One object of update members, '{' to '}', into u. */
static bool read_item(struct typed *r, struct msg_update *u)
{
    struct update_fields f = {0};
    uint32_t seen = 0;
    bool more = true;
    if (!take(r, '{'))
        return false;
    while (more) {
        enum typed_key key;
        if (!read_key(r, &seen, &key) || !read_update_member(r, key, &f) ||
            !next_or_close(r, '}', &more))
            return false;
    }
    memset(u, 0, sizeof *u);
    return finish_update(&f, seen, u);
}

/* items: 1 to min(cap, MSG_BATCH_MAX) items, each a valid set, rotate or delete. */
static bool read_items(struct typed *r, struct msg_request *out)
{
    if (!take(r, '['))
        return false;
    size_t n = 0;
    for (bool more = true; more;) {
        if (n == out->items_cap || n == MSG_BATCH_MAX || !read_item(r, &out->items[n++]) ||
            !next_or_close(r, ']', &more))
            return false;
    }
    out->n_items = n;
    return true;
}

/* The envelope's members: cookie, id, ack, items, and key, ctr and tag (whose presence together
 * read_request checks; the tag's value is the daemon's to check, on the raw bytes). */
static bool read_envelope_member(struct typed *r, enum typed_key key, struct msg_request *out)
{
    struct span s;
    double v;
    switch (key) {
    case K_ACK:
        return read_bool(r, &out->ack);
    case K_COOKIE:
        if (!read_string(r, &s) || !msg_rule_cookie(s.s, s.n))
            return false;
        copy_span(s, out->cookie, &out->cookie_len);
        return true;
    case K_ID:
        skip_ws(r);
        if (r->p < r->end && *r->p == '"')
            return read_string(r, &s) && msg_rule_id_string(s.s, s.n, &out->id);
        if (!read_number(r, &v))
            return false;
        msg_rule_id_number(v, &out->id);
        return true;
    case K_KEY:
        if (!read_string(r, &s) || !msg_rule_key(s.s, s.n))
            return false;
        copy_span(s, out->key, &out->key_len);
        return true;
    case K_CTR:
        if (!read_number(r, &v) || !msg_rule_ctr(v))
            return false;
        out->ctr = (uint64_t)v;
        return true;
    case K_TAG:
        return read_string(r, &s) && msg_rule_tag(s.s, s.n);
    case K_ITEMS:
        return read_items(r, out);
    default:
        return false;
    }
}

static bool read_request(struct typed *r, struct msg_request *out)
{
    struct update_fields f = {0};
    uint32_t seen = 0;
    if (!take(r, '{'))
        return false;
    for (bool more = true; more;) {
        enum typed_key key;
        if (!read_key(r, &seen, &key))
            return false;
        /* op is the update's: a batch's op is read into f too */
        bool envelope = key != K_OP && (BIT(key) & (ENVELOPE_KEYS | BIT(K_ITEMS)));
        bool ok = envelope ? read_envelope_member(r, key, out) : read_update_member(r, key, &f);
        if (!ok || !next_or_close(r, '}', &more))
            return false;
    }
    skip_ws(r);
    if (r->p != r->end || ((seen & AUTH_KEYS) != 0 && (seen & AUTH_KEYS) != AUTH_KEYS))
        return false;
    out->has_auth = (seen & AUTH_KEYS) != 0;
    out->op = f.op;
    if (f.op == MSG_OP_BATCH)
        return (seen & ~(ENVELOPE_KEYS | BIT(K_ITEMS))) == 0 && (seen & BIT(K_ITEMS));
    if (f.op != MSG_OP_SET && f.op != MSG_OP_ROTATE)
        return false;
    uint32_t update_members = seen & ~(ENVELOPE_KEYS & ~BIT(K_OP)); /* op is the update's too */
    return finish_update(&f, update_members, &out->u);
}

bool msg_fast_request(const char *buf, size_t len, struct msg_request *out)
{
    struct typed r = {buf, buf + len};
    return read_request(&r, out);
}
