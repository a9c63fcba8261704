/* proto/msg_rules.h: the value rules of the request fields, private to proto/. The reference
 * parser (msg_parse.c) and the typed fast path (msg_typed.c) both judge a field's value by these,
 * so that the two paths cannot disagree on what is valid; each path keeps its own error details.
 * Header-only: these run per datagram. */
#ifndef ORIENT_MSG_RULES_H
#define ORIENT_MSG_RULES_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "jsonw.h"
#include "msg.h"

/* seq: an integer in 0..MSG_SEQ_MAX (RFC 1982 serial numbers). */
static inline bool msg_rule_seq(double s)
{
    return !(s < 0 || s > MSG_SEQ_MAX || s != floor(s));
}

/* ctr: an integer in 1..MSG_CTR_MAX (exact as a double). */
static inline bool msg_rule_ctr(double c)
{
    return c >= 1 && c <= (double)MSG_CTR_MAX && c == floor(c);
}

static inline bool msg_rule_hex(char c, bool upper_ok)
{
    return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || (upper_ok && c >= 'A' && c <= 'F');
}

/* True if all 8 bytes of x are hex digits (upper_ok: of either case). For bytes below 0x80 each
 * sum below stays in its byte, and its high bit says "at least" or "above" a bound. */
static inline bool msg_rule_hex8(uint64_t x, bool upper_ok)
{
    const uint64_t ones = 0x0101010101010101ull, highs = ones * 0x80;
    uint64_t y = upper_ok ? x | (ones * 0x20) : x; /* 'A'..'F' as 'a'..'f' */
    uint64_t digit = (x + ones * (0x80 - '0')) & ~(x + ones * (0x7F - '9'));
    uint64_t letter = (y + ones * (0x80 - 'a')) & ~(y + ones * (0x7F - 'f'));
    return ((digit | letter) & ~x & highs) == highs;
}

/* The n bytes at s are hex digits (upper_ok: of either case); eight at a time. */
static inline bool msg_rule_hex_all(const char *s, size_t n, bool upper_ok)
{
    size_t i = 0;
    for (; n - i >= 8; i += 8) {
        uint64_t x;
        memcpy(&x, s + i, sizeof x);
        if (!msg_rule_hex8(x, upper_ok))
            return false;
    }
    for (; i < n; i++) {
        if (!msg_rule_hex(s[i], upper_ok))
            return false;
    }
    return true;
}

/* cookie: 1 to MSG_COOKIE_HEX_MAX hex digits of either case. */
static inline bool msg_rule_cookie(const char *s, size_t n)
{
    return n > 0 && n <= MSG_COOKIE_HEX_MAX && msg_rule_hex_all(s, n, true);
}

/* key: 1 to MSG_KEY_NAME_MAX of [A-Za-z0-9_.-]. */
static inline bool msg_rule_key(const char *s, size_t n)
{
    if (n == 0 || n > MSG_KEY_NAME_MAX)
        return false;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                  c == '_' || c == '.' || c == '-';
        if (!ok)
            return false;
    }
    return true;
}

/* tag's form: exactly MSG_TAG_HEX lower-case hex digits (its value is the daemon's to check). */
static inline bool msg_rule_tag(const char *s, size_t n)
{
    return n == MSG_TAG_HEX && msg_rule_hex_all(s, n, false);
}

/* A numeric id (finite) as the JSON text the reply echoes. */
static inline void msg_rule_id_number(double v, struct msg_id *id)
{
    struct jw w;
    jw_init(&w, id->text, MSG_ID_JSON_MAX);
    jw_double(&w, v);
    size_t n = jw_done(&w);
    id->text[n] = '\0';
    id->len = (uint8_t)n;
}

/* A string id of n bytes (at most MSG_ID_MAX: false otherwise), quoted and escaped. */
static inline bool msg_rule_id_string(const char *s, size_t n, struct msg_id *id)
{
    if (n > MSG_ID_MAX)
        return false;
    struct jw w;
    jw_init(&w, id->text, MSG_ID_JSON_MAX);
    jw_str(&w, s, n);
    size_t len = jw_done(&w);
    id->text[len] = '\0';
    id->len = (uint8_t)len;
    return true;
}

#endif /* ORIENT_MSG_RULES_H */
