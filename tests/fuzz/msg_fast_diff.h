/* tests/fuzz/msg_fast_diff.h: the fast paths' differential check, shared by their unit test
 * (tests/unit/test_msg_fast.c) and their libFuzzer target (fuzz_msg_fast.c). One datagram goes
 * through msg_parse_request_in (the typed reader, then the tree reader, where they apply), through
 * msg_parse_request_tree (the tree reader alone) and through msg_parse_request_reference (cJSON
 * alone), each into zeroed memory; each fast one must agree with the reference byte for byte: the
 * code, the detail, the whole struct msg_request and every batch item. Header-only. */
#ifndef ORIENT_MSG_FAST_DIFF_H
#define ORIENT_MSG_FAST_DIFF_H

#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "msg.h"
#include "msg_fast.h"

/* One side of the comparison; static, as the daemon's are (a batch's items are 4096 of them). */
struct fast_diff_side {
    struct msg_request req;
    struct msg_update items[MSG_BATCH_MAX];
    const char *detail;
    enum msg_err code;
};

/* arena: the fast paths' memory (msg_parse_request_in); NULL for the small one on the stack. */
struct fast_diff {
    struct fast_diff_side fast, tree, ref;
    struct msg_parse_arena *arena;
};

typedef enum msg_err (*fast_diff_parser)(struct msg_parse_arena *a, const char *buf, size_t len,
                                         size_t max_len, struct msg_request *out,
                                         struct msg_update *items, size_t items_cap,
                                         const char **detail);

static inline enum msg_err fast_diff_reference(struct msg_parse_arena *a, const char *buf,
                                               size_t len, size_t max_len, struct msg_request *out,
                                               struct msg_update *items, size_t items_cap,
                                               const char **detail)
{
    (void)a;
    return msg_parse_request_reference(buf, len, max_len, out, items, items_cap, detail);
}

static inline void fast_diff_run(struct fast_diff_side *s, fast_diff_parser parse,
                                 struct msg_parse_arena *a, const char *buf, size_t len,
                                 size_t max_len)
{
    memset(&s->req, 0, sizeof s->req); /* the parser zeroes each batch item it fills */
    s->detail = NULL;
    s->code = parse(a, buf, len, max_len, &s->req, s->items, MSG_BATCH_MAX, &s->detail);
    s->req.items = NULL; /* the arrays' own addresses */
}

/* Where side a differs from the reference r; NULL if nowhere. */
static inline const char *fast_diff_compare(const struct fast_diff_side *a,
                                            const struct fast_diff_side *r)
{
    if (a->code != r->code)
        return "the codes differ";
    if (strcmp(a->detail, r->detail) != 0)
        return "the details differ";
    if (a->req.n_items != r->req.n_items ||
        memcmp(a->items, r->items, a->req.n_items * sizeof a->items[0]) != 0)
        return "the batch items differ";
    if (memcmp(&a->req, &r->req, sizeof a->req) != 0)
        return "the requests differ";
    return NULL;
}

/* Parses the len bytes at buf the three ways (with limit max_len) and compares. True if they
 * agree; else *why says where they do not. *code gets the reference's code. */
static inline bool fast_diff_agrees(struct fast_diff *d, const char *buf, size_t len,
                                    size_t max_len, enum msg_err *code, const char **why)
{
    fast_diff_run(&d->fast, msg_parse_request_in, d->arena, buf, len, max_len);
    fast_diff_run(&d->tree, msg_parse_request_tree, d->arena, buf, len, max_len);
    fast_diff_run(&d->ref, fast_diff_reference, NULL, buf, len, max_len);
    *code = d->ref.code;
    *why = fast_diff_compare(&d->fast, &d->ref);
    if (*why == NULL && (*why = fast_diff_compare(&d->tree, &d->ref)) != NULL)
        *why = "the tree reader alone differs from the reference";
    return *why == NULL;
}

#endif /* ORIENT_MSG_FAST_DIFF_H */
