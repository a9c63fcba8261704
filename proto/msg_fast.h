/* proto/msg_fast.h: the request parser's fast paths (private to proto/), tried in this order:
 *
 * 1. The typed reader (msg_typed.c): a plain set, rotate or batch with the usual fields, read in
 *    one pass straight into struct msg_request, under the value rules of msg_rules.h.
 * 2. The tree reader (msg_fast.c): any other plain request, built into the same cJSON tree cJSON
 *    would make, in a caller's fixed arena (no malloc); msg_parse.c then applies the very same
 *    rules to that tree as to cJSON's.
 *
 * Both take only strict, plain JSON: printable ASCII, no escapes, numbers in the JSON grammar
 * (read by the exact number reader below instead of strtod and localeconv), and for the tree at
 * most MSG_FAST_DEPTH levels and what its arena holds. For anything else, and for any error,
 * whose code and detail are the reference path's, they decline, and the caller goes on to the
 * next path and at last to cJSON. The differential tests (tests/unit/test_msg_fast.c,
 * fuzz_msg_fast) hold each to the reference, byte for byte. */
#ifndef ORIENT_MSG_FAST_H
#define ORIENT_MSG_FAST_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "msg.h"

#define MSG_FAST_DEPTH 6 /* a batch's item's q is at depth 4 */

/* The memory a tree lives in, and how much of it. msg_parse_request lends one on its stack
 * (MSG_FAST_STACK_NODES values, MSG_FAST_STACK_TEXT bytes: a set, a small batch); the daemon owns
 * one sized for its largest request (msg_parse_arena_new), so every plain request fits. */
struct msg_parse_arena {
    cJSON *nodes;
    char *text; /* keys and strings, each with its NUL */
    size_t nodes_cap, text_cap;
    size_t n_nodes, n_text;
};

#define MSG_FAST_STACK_NODES 256
#define MSG_FAST_STACK_TEXT  4096

/* Reads the len bytes at buf (not NUL-terminated; never read past len) as one JSON value with
 * only JSON whitespace around it. Returns its root (in a), or NULL where it declines: the caller
 * must then parse with cJSON, which gives the reference result (the tree, or the error). */
const cJSON *msg_fast_parse(const char *buf, size_t len, struct msg_parse_arena *a);

/* The typed fast path (msg_typed.c): a plain set, rotate or batch of sets, rotates and deletes
 * read in one pass straight into *out, which the caller has zeroed as msg_parse_request does
 * (out->items and out->items_cap set). True if it took the request: *out is then exactly what
 * the reference parser gives. False where it declines (any member it does not know for the op,
 * any value the reference would refuse, any syntax but plain JSON): *out is then partly written,
 * and the caller zeroes it again and takes the tree paths. */
bool msg_fast_request(const char *buf, size_t len, struct msg_request *out);

/* msg_parse_request_in without the typed reader: the tree reader, then cJSON. For the
 * differential tests, which hold each fast path to the reference apart. */
enum msg_err msg_parse_request_tree(struct msg_parse_arena *a, const char *buf, size_t len,
                                    size_t max_len, struct msg_request *out,
                                    struct msg_update *items, size_t items_cap,
                                    const char **detail);

/* The high bit of each byte of x that is '"', a backslash, below 0x20 or above 0x7E (the "has a
 * byte less than n" tests of Hacker's Delight). A borrow or carry can flag a byte wrongly only
 * above (after) a byte truly flagged, so the lowest flag is always a true one. */
static inline uint64_t msg_fast_specials(uint64_t x)
{
    const uint64_t ones = 0x0101010101010101ull, highs = 0x8080808080808080ull;
    uint64_t quote = x ^ (ones * '"'), slash = x ^ (ones * '\\');
    uint64_t low = (x - ones * 0x20) & ~x;
    uint64_t zero = ((quote - ones) & ~quote) | ((slash - ones) & ~slash);
    uint64_t high = x | (x + ones);
    return (low | zero | high) & highs;
}

/* The closing quote of the plain string whose bytes start at s (just past its opening quote),
 * not reading at or past end; NULL if a byte before it is a backslash, a control byte or not
 * printable ASCII, or there is none. Eight bytes a step (inline: it runs for every key). */
static inline const char *msg_fast_plain_end(const char *s, const char *end)
{
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    for (; end - s >= 8; s += 8) {
        uint64_t x;
        memcpy(&x, s, sizeof x);
        uint64_t flags = msg_fast_specials(x);
        if (flags != 0) {
            s += __builtin_ctzll(flags) / 8;
            return *s == '"' ? s : NULL;
        }
    }
#endif
    for (; s < end; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"')
            return s;
        if (c < 0x20 || c > 0x7E || c == '\\')
            return NULL;
    }
    return NULL;
}

/* The exact number reader: the strict JSON number at s (at most n bytes) into *out, bit for bit
 * what strtod gives (most of them without calling it). Returns the bytes it took, or 0 if s does
 * not start with a JSON number or it is longer than cJSON reads whole, 63 bytes (then *out is
 * untouched). Exposed for its tests. */
size_t msg_fast_number(const char *s, size_t n, double *out);

#endif /* ORIENT_MSG_FAST_H */
