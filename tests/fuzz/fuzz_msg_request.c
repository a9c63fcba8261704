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

static void check_request(const struct msg_request *r)
{
    check(r->op > MSG_OP_NONE && r->op < MSG_OP_COUNT);
    if (r->op == MSG_OP_SET || r->op == MSG_OP_ROTATE) {
        check(msg_name_valid(r->name, r->name_len) && strlen(r->name) == r->name_len);
        check(quat_is_finite(r->q) && fabs(quat_norm(r->q) - 1.0) < 1e-12);
    }
    check(r->n_filters <= MSG_FILTER_MAX);
    check(r->id.len <= MSG_ID_JSON_MAX && strlen(r->id.text) == r->id.len);
    /* what the client encodes, the daemon parses back to the same request */
    char buf[MSG_REQUEST_MAX_DEFAULT];
    size_t n = msg_encode_request(buf, sizeof buf, r);
    check(n > 0);
    struct msg_request back;
    const char *detail;
    check(msg_parse_request(buf, n, sizeof buf, &back, &detail) == MSG_OK);
    check(back.op == r->op && back.id.len == r->id.len);
    if (r->op == MSG_OP_SET || r->op == MSG_OP_ROTATE)
        check(quat_angle(back.q, r->q) < 1e-8 && strcmp(back.name, r->name) == 0);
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
    enum msg_err e = msg_parse_request(buf, size, MSG_REQUEST_MAX_DEFAULT, &req, &detail);
    if (e == MSG_OK)
        check_request(&req);
    else
        check_error_reply(e, detail, &req);
    free(buf);
    return 0;
}
