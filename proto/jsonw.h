/* proto/jsonw.h: a tiny bounded JSON writer, internal to proto/ (the reply encoders).
 *
 * Writes into a caller's buffer; the first write that does not fit clears `ok` and every later
 * write is a no-op, so an encoder checks once at the end. Strings are escaped as JSON requires
 * (quote, backslash, \n \t \r \b \f, other control bytes as \u00XX); bytes >= 0x80 pass through
 * (callers only write UTF-8 they validated or produced). */
#ifndef ORIENT_JSONW_H
#define ORIENT_JSONW_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "numfmt.h"

struct jw {
    char *buf;
    size_t cap, len;
    bool ok;
};

static inline void jw_init(struct jw *w, char *buf, size_t cap)
{
    w->buf = buf;
    w->cap = cap;
    w->len = 0;
    w->ok = buf != NULL;
}

static inline void jw_raw(struct jw *w, const char *s, size_t n)
{
    if (!w->ok || w->cap - w->len < n) {
        w->ok = false;
        return;
    }
    memcpy(w->buf + w->len, s, n);
    w->len += n;
}

/* A NUL-terminated literal or fragment, copied as is. */
static inline void jw_lit(struct jw *w, const char *s)
{
    jw_raw(w, s, strlen(s));
}

static inline void jw_str(struct jw *w, const char *s, size_t n)
{
    static const char hex[] = "0123456789abcdef";
    jw_raw(w, "\"", 1);
    for (size_t i = 0; i < n && w->ok; i++) {
        unsigned char c = (unsigned char)s[i];
        if (c == '"' || c == '\\') {
            char e[2] = {'\\', (char)c};
            jw_raw(w, e, 2);
        } else if (c == '\n' || c == '\t' || c == '\r' || c == '\b' || c == '\f') {
            char e[2] = {'\\', (char)(c == '\n'   ? 'n'
                                      : c == '\t' ? 't'
                                      : c == '\r' ? 'r'
                                      : c == '\b' ? 'b'
                                                  : 'f')};
            jw_raw(w, e, 2);
        } else if (c < 0x20) {
            char e[6] = {'\\', 'u', '0', '0', hex[c >> 4], hex[c & 15]};
            jw_raw(w, e, 6);
        } else {
            jw_raw(w, (const char *)&s[i], 1);
        }
    }
    jw_raw(w, "\"", 1);
}

static inline void jw_u64(struct jw *w, uint64_t v)
{
    char t[NUMFMT_MAX];
    size_t n = numfmt_u64(t, v);
    jw_raw(w, t, n);
}

static inline void jw_double(struct jw *w, double v)
{
    char t[NUMFMT_MAX];
    size_t n = numfmt_double(t, v);
    jw_raw(w, t, n);
}

static inline void jw_fixed(struct jw *w, double v, unsigned decimals)
{
    char t[NUMFMT_MAX];
    size_t n = numfmt_fixed(t, v, decimals);
    jw_raw(w, t, n);
}

/* [w,x,y,z] with NUMFMT_UNIT_DECIMALS decimals per component. */
static inline void jw_quat4(struct jw *w, double a, double b, double c, double d)
{
    char t[4 * NUMFMT_MAX + 8];
    size_t n = 0;
    t[n++] = '[';
    n += numfmt_unit(t + n, a);
    t[n++] = ',';
    n += numfmt_unit(t + n, b);
    t[n++] = ',';
    n += numfmt_unit(t + n, c);
    t[n++] = ',';
    n += numfmt_unit(t + n, d);
    t[n++] = ']';
    jw_raw(w, t, n);
}

/* Returns the length written, or 0 if anything did not fit. */
static inline size_t jw_done(const struct jw *w)
{
    return w->ok ? w->len : 0;
}

#endif /* ORIENT_JSONW_H */
