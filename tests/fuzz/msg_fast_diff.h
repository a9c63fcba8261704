/* tests/fuzz/msg_fast_diff.h: the fast path's differential check, shared by its unit test
 * (tests/unit/test_msg_fast.c) and its libFuzzer target (fuzz_msg_fast.c). One datagram goes
 * through msg_parse_request (the fast path where it applies) and through
 * msg_parse_request_reference (cJSON alone), each into zeroed memory; the two must agree byte for
 * byte: the code, the detail, the whole struct msg_request and every batch item. Header-only. */
#ifndef ORIENT_MSG_FAST_DIFF_H
#define ORIENT_MSG_FAST_DIFF_H

#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "msg.h"

/* What both sides need; static, as the daemon's are (a batch's items are 4096 of them). arena:
 * the fast path's memory (msg_parse_request_in); NULL for the small one on the stack. */
struct fast_diff {
    struct msg_request a, b;
    struct msg_update items_a[MSG_BATCH_MAX], items_b[MSG_BATCH_MAX];
    struct msg_parse_arena *arena;
};

/* Parses the len bytes at buf both ways (with limit max_len) and compares. True if they agree;
 * else *why says where they do not. *code gets the reference's code. */
static inline bool fast_diff_agrees(struct fast_diff *d, const char *buf, size_t len,
                                    size_t max_len, enum msg_err *code, const char **why)
{
    memset(&d->a, 0, sizeof d->a);
    memset(&d->b, 0, sizeof d->b); /* the parser zeroes each batch item it fills */
    const char *da = NULL, *db = NULL;
    enum msg_err ea =
        msg_parse_request_in(d->arena, buf, len, max_len, &d->a, d->items_a, MSG_BATCH_MAX, &da);
    enum msg_err eb =
        msg_parse_request_reference(buf, len, max_len, &d->b, d->items_b, MSG_BATCH_MAX, &db);
    *code = eb;
    *why = NULL;
    if (ea != eb)
        *why = "the codes differ";
    else if (strcmp(da, db) != 0)
        *why = "the details differ";
    else if (d->a.n_items != d->b.n_items ||
             memcmp(d->items_a, d->items_b, d->a.n_items * sizeof d->items_a[0]) != 0)
        *why = "the batch items differ";
    d->a.items = d->b.items = NULL; /* the arrays' own addresses */
    if (*why == NULL && memcmp(&d->a, &d->b, sizeof d->a) != 0)
        *why = "the requests differ";
    return *why == NULL;
}

#endif /* ORIENT_MSG_FAST_DIFF_H */
