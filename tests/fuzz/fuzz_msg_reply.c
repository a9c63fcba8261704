/* tests/fuzz/fuzz_msg_reply.c: the libFuzzer target for msg_parse_reply, orientctl's call on
 * whatever arrives from the network, on an exact-size heap buffer with every handler set. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "msg.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

struct sink {
    size_t bytes;
};

static void on_name(void *ctx, const char *name, size_t len)
{
    struct sink *s = ctx;
    s->bytes += len + (name[0] != 0);
}

static void on_object(void *ctx, const struct msg_frame_entry *e)
{
    on_name(ctx, e->name, e->name_len);
    if (e->parent == MSG_PARENT_NAME)
        on_name(ctx, e->parent_name, e->parent_len);
}

static void on_failure(void *ctx, uint32_t index, enum msg_err code)
{
    struct sink *s = ctx;
    s->bytes += index + (size_t)code;
}

static void on_stat(void *ctx, const char *key, double v)
{
    (void)v;
    on_name(ctx, key, strlen(key));
}

static void on_stat_text(void *ctx, const char *key, const char *v)
{
    on_name(ctx, key, strlen(key));
    on_name(ctx, v, strlen(v));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *buf = malloc(size ? size : 1);
    if (buf == NULL)
        return 0;
    memcpy(buf, data, size);
    struct sink s = {0};
    struct msg_reply_handlers h = {&s,         on_name, on_object,   on_name,
                                   on_failure, on_stat, on_stat_text};
    struct msg_reply r;
    const char *detail;
    if (msg_parse_reply(buf, size, &r, &h, &detail) != MSG_OK && (detail == NULL || !detail[0]))
        abort();
    free(buf);
    return 0;
}
