/* tests/unit/test_msg_malformed.c: the malformed-datagram table (tests/fuzz/malformed.txt)
 * through msg_parse_request, each case on a heap copy of exactly its size (no trailing NUL, so
 * ASan sees any read past the datagram), each with its expected error code. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "msg.h"

/* The table has at least this many cases (the protocol issue asked for 60). */
#define TABLE_MIN_CASES 60

#include "malformed_table.h"

/* Batch items parse into the caller's array, as the daemon's (state.h). */
static struct msg_update items[MSG_BATCH_MAX];

static void every_malformed_datagram_gets_its_error_code(void **state)
{
    (void)state;
    struct table_case *cases;
    size_t n = load_table(&cases);
    assert_true(n >= TABLE_MIN_CASES);
    size_t wrong = 0;
    for (size_t i = 0; i < n; i++) {
        enum msg_err want;
        assert_true(msg_err_from_name(cases[i].code, strlen(cases[i].code), &want));
        /* an exact-size heap copy: no NUL after the datagram */
        char *copy = malloc(cases[i].len ? cases[i].len : 1);
        assert_non_null(copy);
        memcpy(copy, cases[i].bytes, cases[i].len);
        struct msg_request req;
        const char *detail = NULL;
        enum msg_err got = msg_parse_request(copy, cases[i].len, MALFORMED_MAX_REQUEST, &req, items,
                                             MSG_BATCH_MAX, &detail);
        free(copy);
        if (got == MSG_OK && req.op == MSG_OP_BATCH && req.n_items == 1) {
            got = req.items[0].err; /* a batch of one bad item: the item's code (the table) */
            detail = req.items[0].err_detail;
        }
        if (got != want) {
            print_error("case %zu (%s): want %s, got %s (%s)\n", i + 1, cases[i].label,
                        msg_err_name(want), msg_err_name(got), detail ? detail : "");
            wrong++;
        }
        assert_non_null(detail);
        assert_true(got == MSG_OK || detail[0] != '\0');
    }
    free_table(cases, n);
    assert_int_equal(wrong, 0);
}

static void the_table_covers_every_codec_error_code(void **state)
{
    (void)state;
    struct table_case *cases;
    size_t n = load_table(&cases);
    bool seen[MSG_ERR_COUNT] = {0};
    for (size_t i = 0; i < n; i++) {
        enum msg_err e;
        assert_true(msg_err_from_name(cases[i].code, strlen(cases[i].code), &e));
        seen[e] = true;
    }
    free_table(cases, n);
    /* the codes the codec itself produces; the others come from the daemon's state */
    static const enum msg_err codec_codes[] = {
        MSG_ERR_BAD_JSON,        MSG_ERR_NOT_OBJECT, MSG_ERR_UNKNOWN_OP,      MSG_ERR_MISSING_FIELD,
        MSG_ERR_BAD_TYPE,        MSG_ERR_BAD_VALUE,  MSG_ERR_BAD_STRING,      MSG_ERR_BAD_NAME,
        MSG_ERR_BAD_ORIENTATION, MSG_ERR_NON_FINITE, MSG_ERR_ZERO_QUATERNION, MSG_ERR_BAD_ORDER,
        MSG_ERR_DUPLICATE_KEY,   MSG_ERR_TOO_LARGE,  MSG_ERR_BAD_COOKIE,
    };
    for (size_t i = 0; i < sizeof codec_codes / sizeof codec_codes[0]; i++) {
        if (!seen[codec_codes[i]])
            print_error("no case for %s\n", msg_err_name(codec_codes[i]));
        assert_true(seen[codec_codes[i]]);
    }
}

static void errors_keep_the_op_and_id_for_the_reply(void **state)
{
    (void)state;
    static const char dg[] = "{\"id\":\"r-1\",\"op\":\"set\",\"name\":\"a b\",\"q\":[1,0,0,0]}";
    char *copy = malloc(sizeof dg - 1);
    assert_non_null(copy);
    memcpy(copy, dg, sizeof dg - 1);
    struct msg_request req;
    const char *detail;
    assert_int_equal(
        msg_parse_request(copy, sizeof dg - 1, MSG_REQUEST_MAX_DEFAULT, &req, NULL, 0, &detail),
        MSG_ERR_BAD_NAME);
    free(copy);
    assert_int_equal(req.op, MSG_OP_SET);
    assert_string_equal(req.id.text, "\"r-1\"");
    assert_int_equal(req.id.len, 5);
}

static void a_duplicate_key_still_echoes_the_id(void **state)
{
    (void)state;
    static const char dg[] = "{\"op\":\"ping\",\"id\":9,\"x\":1,\"x\":2}";
    struct msg_request req;
    const char *detail;
    assert_int_equal(
        msg_parse_request(dg, sizeof dg - 1, MSG_REQUEST_MAX_DEFAULT, &req, NULL, 0, &detail),
        MSG_ERR_DUPLICATE_KEY);
    assert_int_equal(req.op, MSG_OP_PING);
    assert_string_equal(req.id.text, "9");
}

static void the_size_limit_applies_at_limit_plus_one(void **state)
{
    (void)state;
    /* exactly max_len bytes is parsed; max_len + 1 is too_large */
    char dg[200];
    static const char head[] = "{\"op\":\"ping\",\"pad\":\"";
    memset(dg, 'a', sizeof dg);
    memcpy(dg, head, sizeof head - 1);
    dg[sizeof dg - 2] = '"';
    dg[sizeof dg - 1] = '}';
    struct msg_request req;
    const char *detail;
    assert_int_equal(msg_parse_request(dg, sizeof dg, sizeof dg, &req, NULL, 0, &detail), MSG_OK);
    assert_int_equal(msg_parse_request(dg, sizeof dg, sizeof dg - 1, &req, NULL, 0, &detail),
                     MSG_ERR_TOO_LARGE);
    /* nothing is parsed: not even the op */
    assert_int_equal(req.op, MSG_OP_NONE);
}

/* Deep nesting must fail cleanly, not overflow the stack: with a large size limit the 100,000
 * levels reach the parser, which stops at cJSON's nesting limit (1000). */
static void nesting_100000_deep_is_bad_json_without_a_crash(void **state)
{
    (void)state;
    static const size_t depth = 100000;
    static const char head[] = "{\"op\":\"ping\",\"x\":";
    size_t len = sizeof head - 1 + 2 * depth + 1;
    char *dg = malloc(len);
    assert_non_null(dg);
    memcpy(dg, head, sizeof head - 1);
    memset(dg + sizeof head - 1, '[', depth);
    memset(dg + sizeof head - 1 + depth, ']', depth);
    dg[len - 1] = '}';
    struct msg_request req;
    const char *detail;
    assert_int_equal(msg_parse_request(dg, len, len, &req, NULL, 0, &detail), MSG_ERR_BAD_JSON);
    /* objects too */
    for (size_t i = 0; i < depth; i++)
        dg[i] = '{';
    assert_int_equal(msg_parse_request(dg, depth, len, &req, NULL, 0, &detail), MSG_ERR_BAD_JSON);
    free(dg);
}

static void nesting_within_the_limit_in_an_unknown_field_is_ignored(void **state)
{
    (void)state;
    static const size_t depth = 900;
    static const char head[] = "{\"op\":\"ping\",\"x\":";
    size_t len = sizeof head - 1 + 2 * depth + 1;
    char *dg = malloc(len);
    assert_non_null(dg);
    memcpy(dg, head, sizeof head - 1);
    memset(dg + sizeof head - 1, '[', depth);
    memset(dg + sizeof head - 1 + depth, ']', depth);
    dg[len - 1] = '}';
    struct msg_request req;
    const char *detail;
    assert_int_equal(msg_parse_request(dg, len, len, &req, NULL, 0, &detail), MSG_OK);
    assert_int_equal(req.op, MSG_OP_PING);
    free(dg);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(every_malformed_datagram_gets_its_error_code),
        cmocka_unit_test(the_table_covers_every_codec_error_code),
        cmocka_unit_test(errors_keep_the_op_and_id_for_the_reply),
        cmocka_unit_test(a_duplicate_key_still_echoes_the_id),
        cmocka_unit_test(the_size_limit_applies_at_limit_plus_one),
        cmocka_unit_test(nesting_100000_deep_is_bad_json_without_a_crash),
        cmocka_unit_test(nesting_within_the_limit_in_an_unknown_field_is_ignored),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
