/* tests/fuzz/fuzz_msg_request.c: the libFuzzer target for msg_parse_request, called exactly as
 * the daemon calls it: on a heap buffer of exactly the datagram's size (no trailing NUL), with
 * the default size limit. Beyond "never crashes", it checks the parser's promises: a parsed
 * request holds a valid name and a finite unit quaternion, survives an encode/parse round trip,
 * and every error has a detail and an id that the error reply echoes as valid JSON. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "msg.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void check(bool ok)
{
    if (!ok)
        abort();
}

/* The batch items of a request, and of its re-encoding read back: parsed into these arrays, as
 * the daemon parses them into its own. */
static struct msg_update items[MSG_BATCH_MAX], items_back[MSG_BATCH_MAX];

static void check_update(const struct msg_update *u)
{
    check(msg_name_valid(u->name, u->name_len) && strlen(u->name) == u->name_len);
    if (u->op == MSG_OP_SET || u->op == MSG_OP_ROTATE) {
        check(quat_is_finite(u->q) && fabs(quat_norm(u->q) - 1.0) < 1e-12);
        check(!u->has_p || (isfinite(u->p.x) && isfinite(u->p.y) && isfinite(u->p.z)));
        check(u->parent != MSG_PARENT_NAME || msg_name_valid(u->parent_name, u->parent_len));
    }
}

static void check_same_update(const struct msg_update *a, const struct msg_update *b)
{
    check(a->op == b->op && strcmp(a->name, b->name) == 0);
    if (a->op == MSG_OP_SET || a->op == MSG_OP_ROTATE) {
        check(quat_angle(a->q, b->q) < 1e-8 && a->has_p == b->has_p && a->parent == b->parent);
        check(!a->has_p || (a->p.x == b->p.x && a->p.y == b->p.y && a->p.z == b->p.z));
    }
}

static void check_request(const struct msg_request *r)
{
    check(r->op > MSG_OP_NONE && r->op < MSG_OP_COUNT);
    enum msg_shape shape = msg_op_shape(r->op);
    if (shape == MSG_SHAPE_SET || shape == MSG_SHAPE_ROTATE || shape == MSG_SHAPE_NAME)
        check_update(&r->u);
    bool all_valid = true;
    for (size_t i = 0; i < r->n_items; i++) {
        if (r->items[i].err == MSG_OK)
            check_update(&r->items[i]);
        else
            all_valid = false;
    }
    check(r->n_filters <= MSG_FILTER_MAX);
    check(r->id.len <= MSG_ID_JSON_MAX && strlen(r->id.text) == r->id.len);
    if (!all_valid)
        return; /* an item that did not parse has nothing to re-encode */
    /* what the client encodes, the daemon parses back to the same request */
    char buf[2 * MSG_REQUEST_MAX_DEFAULT];
    size_t n = msg_encode_request(buf, sizeof buf, r);
    check(n > 0);
    struct msg_request back;
    const char *detail;
    check(msg_parse_request(buf, n, sizeof buf, &back, items_back, MSG_BATCH_MAX, &detail) ==
          MSG_OK);
    check(back.op == r->op && back.id.len == r->id.len && back.n_items == r->n_items);
    if (shape == MSG_SHAPE_SET || shape == MSG_SHAPE_ROTATE)
        check_same_update(&back.u, &r->u);
    for (size_t i = 0; i < r->n_items; i++)
        check_same_update(&back.items[i], &r->items[i]);
}

/* The daemon's error reply, read back by the client's parser: code and id intact. */
static void check_error_reply(enum msg_err e, const char *detail, const struct msg_request *r)
{
    check(e > MSG_OK && e < MSG_ERR_COUNT);
    check(detail != NULL && detail[0] != '\0');
    char buf[MSG_PAYLOAD_DEFAULT];
    size_t n = msg_encode_error(buf, sizeof buf, e, detail, &r->id);
    check(n > 0);
    struct msg_reply reply;
    const char *d2;
    check(msg_parse_reply(buf, n, &reply, NULL, &d2) == MSG_OK);
    check(reply.op == MSG_REPLY_ERROR && reply.code == e);
    check(reply.id.len == r->id.len && memcmp(reply.id.text, r->id.text, r->id.len) == 0);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *buf = malloc(size ? size : 1);
    if (buf == NULL)
        return 0;
    memcpy(buf, data, size);
    struct msg_request req;
    const char *detail = NULL;
    enum msg_err e =
        msg_parse_request(buf, size, MSG_REQUEST_MAX_DEFAULT, &req, items, MSG_BATCH_MAX, &detail);
    if (e == MSG_OK)
        check_request(&req);
    else
        check_error_reply(e, detail, &req);
    free(buf);
    return 0;
}
