/* tests/fuzz/fuzz_msg_fast.c: the libFuzzer target of the request parser's fast paths: every
 * input, on a heap buffer of exactly its size, must parse the same through the typed reader and
 * through the tree reader as through cJSON alone (msg_fast_diff.h), code, detail and every field;
 * and the number reader must agree with strtod on every number it takes. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "msg_fast.h"
#include "msg_fast_diff.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static struct fast_diff diff;

/* The number reader on the input as text: what it takes, strtod reads to the same bits. */
static void check_number(const char *buf, size_t size)
{
    double v;
    size_t n = msg_fast_number(buf, size, &v);
    if (n == 0)
        return;
    char text[80];
    memcpy(text, buf, n); /* n <= 63: the reader takes no more */
    text[n] = '\0';
    double ref = strtod(text, NULL);
    if (memcmp(&v, &ref, sizeof v) != 0)
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *buf = malloc(size ? size : 1);
    if (buf == NULL)
        return 0;
    memcpy(buf, data, size);
    /* each input twice: with the small arena on the stack and with the daemon's kind */
    diff.arena = NULL;
    enum msg_err code;
    const char *why;
    if (!fast_diff_agrees(&diff, buf, size, 4096, &code, &why)) {
        fprintf(stderr, "fast path and cJSON disagree: %s\n", why);
        abort();
    }
    static struct msg_parse_arena *big;
    if (big == NULL && (big = msg_parse_arena_new(4096)) == NULL)
        abort();
    diff.arena = big;
    if (!fast_diff_agrees(&diff, buf, size, 4096, &code, &why)) {
        fprintf(stderr, "fast path (large arena) and cJSON disagree: %s\n", why);
        abort();
    }
    check_number(buf, size);
    free(buf);
    return 0;
}
