/* daemon/snapshot.c: the state file's format (see snapshot.h and docs/STATE.md).
 *
 * Writing hashes as it goes (snapshot_add feeds what it appended), so closing a snapshot of
 * 65,536 objects costs the trailer only, and a writer spread over several loop iterations never
 * walks the buffer twice. Reading checks the hash over the whole file before it trusts a single
 * length field inside it. */
#include "snapshot.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- Writing --------------------------------------------------------------------------- */

void snapshot_writer_init(struct snapshot_writer *w)
{
    memset(w, 0, sizeof *w);
}

void snapshot_writer_free(struct snapshot_writer *w)
{
    free(w->buf);
    memset(w, 0, sizeof *w);
}

static bool reserve(struct snapshot_writer *w, size_t n)
{
    if (!w->ok)
        return false;
    if (w->len + n <= w->cap)
        return true;
    size_t cap = w->cap ? w->cap : 64 * 1024;
    while (cap < w->len + n)
        cap *= 2;
    unsigned char *b = realloc(w->buf, cap);
    if (b == NULL) {
        w->ok = false;
        return false;
    }
    w->buf = b;
    w->cap = cap;
    return true;
}

static unsigned char *put_u8(unsigned char *p, unsigned v)
{
    *p = (unsigned char)v;
    return p + 1;
}

static unsigned char *put_u32(unsigned char *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (unsigned char)(v >> (8 * i));
    return p + 4;
}

static unsigned char *put_u64(unsigned char *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (unsigned char)(v >> (8 * i));
    return p + 8;
}

static unsigned char *put_f64(unsigned char *p, double d)
{
    uint64_t v;
    memcpy(&v, &d, 8);
    return put_u64(p, v);
}

static unsigned char *put_bytes(unsigned char *p, const char *s, size_t n)
{
    p = put_u8(p, (unsigned)n);
    memcpy(p, s, n);
    return p + n;
}

/* Feeds the bytes appended since the last call to the hash. */
static void hash_new_bytes(struct snapshot_writer *w)
{
    crypto_generichash_update(&w->hash, w->buf + w->hashed, w->len - w->hashed);
    w->hashed = w->len;
}

void snapshot_begin(struct snapshot_writer *w, uint64_t written_ns)
{
    w->len = w->hashed = 0;
    w->count = 0;
    w->ok = true;
    crypto_generichash_init(&w->hash, NULL, 0, SNAPSHOT_HASH_BYTES);
    if (!reserve(w, SNAPSHOT_HEADER))
        return;
    unsigned char *p = w->buf;
    memcpy(p, SNAPSHOT_MAGIC, 8);
    p = put_u32(p + 8, SNAPSHOT_VERSION);
    p = put_u32(p, 0); /* flags */
    p = put_u64(p, written_ns);
    put_u64(p, 0); /* reserved */
    w->len = SNAPSHOT_HEADER;
    hash_new_bytes(w);
}

bool snapshot_add(struct snapshot_writer *w, const struct snapshot_object *o)
{
    if (!reserve(w, SNAPSHOT_RECORD_MAX))
        return false;
    unsigned char *p = w->buf + w->len;
    bool own = o->own.tau != MSG_SETTING_KEEP || o->own.delay != MSG_SETTING_KEEP;
    p = put_u8(p, own ? 2u : 1u); /* an object, with its own smoothing or without */
    p = put_bytes(p, o->name, o->name_len);
    p = put_bytes(p, o->parent ? o->parent : "", o->parent ? o->parent_len : 0);
    p = put_u8(p, (unsigned)o->mode);
    p = put_u8(p, o->has_p ? 1u : 0u);
    p = put_u64(p, o->updates);
    p = put_f64(p, o->age);
    const double v[14] = {o->shown.w,   o->shown.x,    o->shown.y,    o->shown.z,   o->shown_p.x,
                          o->shown_p.y, o->shown_p.z,  o->target.w,   o->target.x,  o->target.y,
                          o->target.z,  o->target_p.x, o->target_p.y, o->target_p.z};
    for (int i = 0; i < 14; i++)
        p = put_f64(p, v[i]);
    if (own) {
        p = put_u8(p, (unsigned)o->own.tau);
        p = put_f64(p, o->own.tau == MSG_SETTING_VALUE ? o->own.tau_ms : 0);
        p = put_u8(p, (unsigned)o->own.delay);
        p = put_f64(p, o->own.delay == MSG_SETTING_VALUE ? o->own.delay_ms : 0);
    }
    w->len = (size_t)(p - w->buf);
    w->count++;
    hash_new_bytes(w);
    return true;
}

size_t snapshot_end(struct snapshot_writer *w)
{
    if (!reserve(w, SNAPSHOT_TRAILER))
        return 0;
    unsigned char *p = w->buf + w->len;
    p = put_u8(p, 0xFF);
    put_u32(p, w->count);
    w->len += 5;
    hash_new_bytes(w);
    crypto_generichash_final(&w->hash, w->buf + w->len, SNAPSHOT_HASH_BYTES);
    w->len += SNAPSHOT_HASH_BYTES;
    return w->len;
}

/* ---- Reading --------------------------------------------------------------------------- */

const char *snapshot_error_text(enum snapshot_error e)
{
    switch (e) {
    case SNAPSHOT_OK:
        return "ok";
    case SNAPSHOT_EMPTY:
        return "empty (0 bytes): not a state snapshot";
    case SNAPSHOT_NOT_STATE:
        return "not an orientd state file (no ORIENTST header)";
    case SNAPSHOT_FUTURE:
        return "written by a newer orientd (a format version this one does not read)";
    case SNAPSHOT_DAMAGED:
        return "checksum mismatch: the file is damaged or was cut short";
    case SNAPSHOT_MALFORMED:
        return "a record does not parse although the checksum matches";
    }
    return "unknown error";
}

/* A reader over bytes that have passed the hash: bounds are still checked, as every length in
 * them is the file's word. */
struct cursor {
    const unsigned char *p, *end;
    bool ok;
};

static const unsigned char *take(struct cursor *c, size_t n)
{
    if (!c->ok || (size_t)(c->end - c->p) < n) {
        c->ok = false;
        return NULL;
    }
    const unsigned char *at = c->p;
    c->p += n;
    return at;
}

static uint64_t get_uint(struct cursor *c, int bytes)
{
    const unsigned char *b = take(c, (size_t)bytes);
    uint64_t v = 0;
    for (int i = 0; b != NULL && i < bytes; i++)
        v |= (uint64_t)b[i] << (8 * i);
    return v;
}

static double get_f64(struct cursor *c)
{
    uint64_t v = get_uint(c, 8);
    double d;
    memcpy(&d, &v, 8);
    return d;
}

static const char *get_name(struct cursor *c, size_t *len, bool optional)
{
    size_t n = (size_t)get_uint(c, 1);
    const char *s = (const char *)take(c, n);
    if (s == NULL || (n == 0 && !optional) || (n > 0 && !msg_name_valid(s, n))) {
        c->ok = false;
        return NULL;
    }
    *len = n;
    return n > 0 ? s : NULL;
}

static bool finite_unit(quat q)
{
    double n = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
    return quat_is_finite(q) && fabs(n - 1.0) < 1e-6;
}

/* One setting of a kind-2 record: a kind this setting may have (KEEP or VALUE, and AUTO where
 * auto_ok) and, for VALUE, milliseconds in 0..max. False if it does not parse. */
static bool read_setting(struct cursor *c, bool auto_ok, double max, enum msg_setting *kind,
                         double *ms)
{
    unsigned k = (unsigned)get_uint(c, 1);
    *ms = get_f64(c);
    *kind = (enum msg_setting)k;
    if (!c->ok ||
        !(k == MSG_SETTING_KEEP || k == MSG_SETTING_VALUE || (auto_ok && k == MSG_SETTING_AUTO)))
        return false;
    return k != MSG_SETTING_VALUE || (*ms >= 0 && *ms <= max);
}

/* One object record (after its kind byte: 2 with its own smoothing) into *o; false if it does not
 * parse. */
static bool read_object(struct cursor *c, unsigned kind, struct snapshot_object *o)
{
    o->name = get_name(c, &o->name_len, false);
    o->parent = get_name(c, &o->parent_len, true);
    unsigned mode = (unsigned)get_uint(c, 1), flags = (unsigned)get_uint(c, 1);
    o->updates = get_uint(c, 8);
    o->age = get_f64(c);
    double v[14];
    for (int i = 0; i < 14; i++)
        v[i] = get_f64(c);
    if (!c->ok || mode < MSG_MODE_SNAP || mode > MSG_MODE_INTERP || flags > 1 || !(o->age >= 0))
        return false;
    o->mode = (enum msg_mode)mode;
    o->has_p = flags & 1;
    o->shown = (quat){v[0], v[1], v[2], v[3]};
    o->shown_p = (vec3){v[4], v[5], v[6]};
    o->target = (quat){v[7], v[8], v[9], v[10]};
    o->target_p = (vec3){v[11], v[12], v[13]};
    o->own = (struct msg_smoothing){MSG_SETTING_KEEP, MSG_SETTING_KEEP, 0, 0};
    if (kind == 2 && (!read_setting(c, false, MSG_TAU_MS_MAX, &o->own.tau, &o->own.tau_ms) ||
                      !read_setting(c, true, MSG_DELAY_MS_MAX, &o->own.delay, &o->own.delay_ms) ||
                      (o->own.tau == MSG_SETTING_KEEP && o->own.delay == MSG_SETTING_KEEP)))
        return false;
    for (int i = 4; i < 7; i++) {
        if (!isfinite(v[i]) || !isfinite(v[i + 7]))
            return false;
    }
    return finite_unit(o->shown) && finite_unit(o->target);
}

/* The records from c up to the end mark, each handed to each(ctx, o) while it returns true
 * (each NULL: checked only). 0, or the number (from 1) of the first record that does not parse
 * (the end mark counting as one past the last). */
static uint32_t read_records(struct cursor *c, uint32_t version,
                             bool (*each)(void *ctx, const struct snapshot_object *o), void *ctx)
{
    uint32_t n = 0;
    bool go = each != NULL;
    for (;;) {
        unsigned kind = (unsigned)get_uint(c, 1);
        if (!c->ok)
            return n + 1;
        if (kind == 0xFF) {
            uint32_t count = (uint32_t)get_uint(c, 4);
            return c->ok && c->p == c->end && count == n ? 0 : n + 1;
        }
        struct snapshot_object o;
        if (!(kind == 1 || (kind == 2 && version >= 2)) || !read_object(c, kind, &o))
            return n + 1;
        n++;
        if (go)
            go = each(ctx, &o);
    }
}

enum snapshot_error snapshot_read(const unsigned char *buf, size_t len,
                                  bool (*each)(void *ctx, const struct snapshot_object *o),
                                  void *ctx, uint32_t *version, uint64_t *written_ns,
                                  uint32_t *bad_record)
{
    *bad_record = 0;
    if (len == 0)
        return SNAPSHOT_EMPTY;
    if (len < 8 || memcmp(buf, SNAPSHOT_MAGIC, 8) != 0)
        return SNAPSHOT_NOT_STATE;
    struct cursor c = {buf + 8, buf + len, true};
    *version = (uint32_t)get_uint(&c, 4);
    if (!c.ok)
        return SNAPSHOT_DAMAGED;
    if (*version > SNAPSHOT_VERSION)
        return SNAPSHOT_FUTURE;
    if (*version < 1 || len < SNAPSHOT_HEADER + SNAPSHOT_TRAILER)
        return *version == 0 ? SNAPSHOT_NOT_STATE : SNAPSHOT_DAMAGED;
    unsigned char hash[SNAPSHOT_HASH_BYTES];
    crypto_generichash(hash, sizeof hash, buf, len - SNAPSHOT_HASH_BYTES, NULL, 0);
    if (sodium_memcmp(hash, buf + len - SNAPSHOT_HASH_BYTES, SNAPSHOT_HASH_BYTES) != 0)
        return SNAPSHOT_DAMAGED;
    (void)get_uint(&c, 4); /* flags */
    *written_ns = get_uint(&c, 8);
    (void)get_uint(&c, 8); /* reserved */
    c.end = buf + len - SNAPSHOT_HASH_BYTES;
    /* Twice: first every record is checked, then handed over, so a file that does not parse
     * to its end gives the caller nothing at all. */
    struct cursor records = c;
    if ((*bad_record = read_records(&records, *version, NULL, NULL)) != 0)
        return SNAPSHOT_MALFORMED;
    (void)read_records(&c, *version, each, ctx);
    return SNAPSHOT_OK;
}
