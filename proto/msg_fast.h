/* proto/msg_fast.h: the request parser's fast path (private to proto/). A one-pass reader for the
 * common, plain requests (a set or rotate, a small batch) that builds the same cJSON tree cJSON
 * would, in a caller's fixed arena: no malloc, and an exact number reader instead of strtod and
 * localeconv per number. msg_parse.c then applies the very same rules to that tree as to cJSON's,
 * so the two paths cannot disagree on what a request means.
 *
 * It takes only strict, plain JSON: printable ASCII, no escapes, numbers in the JSON grammar, at
 * most MSG_FAST_DEPTH levels and what its arena holds. For
 * anything else (and for any syntax error, whose code and detail are the reference path's) it
 * declines, and the caller parses with cJSON. What it accepts, cJSON parses to an identical tree:
 * the differential tests (tests/unit/test_msg_fast.c, fuzz_msg_fast) hold it to that. */
#ifndef ORIENT_MSG_FAST_H
#define ORIENT_MSG_FAST_H

#include <stdbool.h>
#include <stddef.h>

#include <cjson/cJSON.h>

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

/* The exact number reader: the strict JSON number at s (at most n bytes) into *out, bit for bit
 * what strtod gives (most of them without calling it). Returns the bytes it took, or 0 if s does
 * not start with a JSON number or it is longer than cJSON reads whole, 63 bytes (then *out is
 * untouched). Exposed for its tests. */
size_t msg_fast_number(const char *s, size_t n, double *out);

#endif /* ORIENT_MSG_FAST_H */
