/* tests/unit/test_msg_doc.c: docs/PROTOCOL.md and proto/msg.h cannot drift apart: every error
 * code of the MSG_ERRORS table has its row in the document's error table, every request and
 * reply op its own section, and every limit the header names its value in the document. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "msg.h"

#ifndef PROTOCOL_DOC
#error "PROTOCOL_DOC must name docs/PROTOCOL.md"
#endif

static char *doc;

static int load(void **state)
{
    (void)state;
    FILE *f = fopen(PROTOCOL_DOC, "rb");
    if (f == NULL)
        return -1;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    doc = malloc((size_t)n + 1);
    if (doc == NULL || fread(doc, 1, (size_t)n, f) != (size_t)n) {
        fclose(f);
        return -1;
    }
    doc[n] = '\0';
    fclose(f);
    return 0;
}

static int unload(void **state)
{
    (void)state;
    free(doc);
    return 0;
}

static void assert_in_doc(const char *what)
{
    if (strstr(doc, what) == NULL)
        print_error("docs/PROTOCOL.md lacks: %s\n", what);
    assert_non_null(strstr(doc, what));
}

static void every_error_code_has_a_row_in_the_error_table(void **state)
{
    (void)state;
    char row[64];
    for (unsigned i = 1; i < MSG_ERR_COUNT; i++) {
        snprintf(row, sizeof row, "\n| `%s` | ", msg_err_name((enum msg_err)i));
        assert_in_doc(row);
    }
}

static void every_op_has_a_section(void **state)
{
    (void)state;
    char head[64];
    for (unsigned i = 1; i < MSG_OP_COUNT; i++) {
        snprintf(head, sizeof head, "\n### %s\n", msg_op_name((enum msg_op)i));
        assert_in_doc(head);
    }
    for (unsigned i = 1; i < MSG_REPLY_COUNT; i++) {
        if (i == MSG_REPLY_STATE) {
            assert_in_doc("\n## State frames\n");
            continue;
        }
        snprintf(head, sizeof head, "\n### %s\n", msg_reply_op_name((enum msg_reply_op)i));
        assert_in_doc(head);
    }
}

static void the_limits_in_the_header_are_the_documented_ones(void **state)
{
    (void)state;
    char s[96];
    snprintf(s, sizeof s, "1..%d bytes of `[A-Za-z0-9_.:/-]`", MSG_NAME_MAX);
    assert_in_doc(s);
    snprintf(s, sizeof s, "| String `id` | %d bytes |", MSG_ID_MAX);
    assert_in_doc(s);
    snprintf(s, sizeof s, "| Globs per filter | %d |", MSG_FILTER_MAX);
    assert_in_doc(s);
    snprintf(s, sizeof s, "| Glob length | %d bytes |", MSG_GLOB_MAX);
    assert_in_doc(s);
    snprintf(s, sizeof s, "| Cookie | 1..%d hex digits", MSG_COOKIE_HEX_MAX);
    assert_in_doc(s);
    snprintf(s, sizeof s, "| Request size | %d bytes (`--max-request`, 256..%d)",
             MSG_REQUEST_MAX_DEFAULT, MSG_DATAGRAM_MAX);
    assert_in_doc(s);
    snprintf(s, sizeof s, "| Frame and reply payload | %d bytes (`--payload-size`, %d..%d)",
             MSG_PAYLOAD_DEFAULT, MSG_PAYLOAD_MIN, MSG_DATAGRAM_MAX);
    assert_in_doc(s);
    snprintf(s, sizeof s, "| Parts per frame | %d |", MSG_PARTS_MAX);
    assert_in_doc(s);
    snprintf(s, sizeof s, "| `hz` | [%g, %d]", MSG_HZ_MIN, MSG_HZ_MAX);
    assert_in_doc(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(every_error_code_has_a_row_in_the_error_table),
        cmocka_unit_test(every_op_has_a_section),
        cmocka_unit_test(the_limits_in_the_header_are_the_documented_ones),
    };
    return cmocka_run_group_tests(tests, load, unload);
}
