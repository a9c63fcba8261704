/* tests/unit/test_msg_parse.c: msg_parse_request on valid requests: every orientation form,
 * every op's fields, ids, names, and the shared rules (serial numbers, the code table). The
 * malformed inputs are in test_msg_malformed.c. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "msg.h"

#define PI 3.14159265358979323846

/* Parses a NUL-terminated literal from an exact-size heap copy; expects `want`. */
/* Batch items parse into the caller's array, as the daemon's (state.h). */
static struct msg_update items[MSG_BATCH_MAX];

static struct msg_request parse_as(const char *s, enum msg_err want)
{
    size_t len = strlen(s);
    char *copy = malloc(len ? len : 1);
    assert_non_null(copy);
    memcpy(copy, s, len);
    struct msg_request req;
    const char *detail = NULL;
    enum msg_err got =
        msg_parse_request(copy, len, MSG_REQUEST_MAX_DEFAULT, &req, items, MSG_BATCH_MAX, &detail);
    free(copy);
    if (got != want)
        print_error("%s: want %s, got %s (%s)\n", s, msg_err_name(want), msg_err_name(got), detail);
    assert_int_equal(got, want);
    return req;
}

static struct msg_request parse_ok(const char *s)
{
    return parse_as(s, MSG_OK);
}

static void assert_rot(quat got, quat want, double eps)
{
    double a = quat_angle(got, want);
    if (!(a <= eps))
        print_error("angle %g: got (%.12f %.12f %.12f %.12f) want (%.12f %.12f %.12f %.12f)\n", a,
                    got.w, got.x, got.y, got.z, want.w, want.x, want.y, want.z);
    assert_true(a <= eps);
    assert_true(fabs(quat_norm(got) - 1.0) < 1e-12);
}

/* xorshift64*: the tests' seeded randomness */
static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double uniform(double lo, double hi)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    uint64_t r = rng_state * 2685821657736338717ull;
    return lo + (hi - lo) * (double)(r >> 11) / 9007199254740992.0;
}

static void a_set_with_a_q_array_is_normalized(void **state)
{
    (void)state;
    struct msg_request r = parse_ok("{\"op\":\"set\",\"name\":\"arm/wrist\",\"q\":[2,0,0,2]}");
    assert_int_equal(r.op, MSG_OP_SET);
    assert_string_equal(r.u.name, "arm/wrist");
    assert_int_equal(r.u.name_len, 9);
    assert_int_equal(r.u.form, MSG_ORIENT_Q);
    assert_true(fabs(r.u.q.w - sqrt(0.5)) < 1e-15 && fabs(r.u.q.z - sqrt(0.5)) < 1e-15);
    assert_false(r.u.has_seq);
    assert_false(r.u.has_t);
    assert_false(r.ack);
    assert_int_equal(r.u.mode, MSG_MODE_DEFAULT);
    assert_int_equal(r.id.len, 0);
}

static void a_named_q_is_read_whatever_the_key_order(void **state)
{
    (void)state;
    struct msg_request r =
        parse_ok("{\"op\":\"set\",\"name\":\"a\",\"q\":{\"x\":0.1,\"y\":0.2,\"z\":0.3,\"w\":0.9}}");
    assert_int_equal(r.u.form, MSG_ORIENT_Q_NAMED);
    quat want;
    assert_true(quat_normalize((quat){0.9, 0.1, 0.2, 0.3}, &want));
    assert_rot(r.u.q, want, 1e-15);
    assert_true(r.u.q.w > 0.9); /* w really is the scalar, not the last value */
}

static void axis_angle_in_degrees_equals_radians(void **state)
{
    (void)state;
    struct msg_request d =
        parse_ok("{\"op\":\"set\",\"name\":\"a\",\"axis\":[1,2,3],\"angle\":90,\"deg\":true}");
    struct msg_request r =
        parse_ok("{\"op\":\"set\",\"name\":\"a\",\"axis\":[1,2,3],\"angle\":1.5707963267948966}");
    assert_int_equal(d.u.form, MSG_ORIENT_AXIS_ANGLE);
    assert_rot(d.u.q, r.u.q, 1e-15);
    assert_rot(r.u.q, quat_from_axis_angle((vec3){1, 2, 3}, PI / 2), 1e-15);
}

static void a_zero_axis_with_a_zero_angle_is_the_identity(void **state)
{
    (void)state;
    struct msg_request r = parse_ok("{\"op\":\"set\",\"name\":\"a\",\"axis\":[0,0,0],\"angle\":0}");
    assert_rot(r.u.q, quat_identity(), 0);
}

static void a_rotvec_matches_the_exponential_map(void **state)
{
    (void)state;
    struct msg_request r = parse_ok("{\"op\":\"set\",\"name\":\"a\",\"rotvec\":[0.3,-0.2,1.1]}");
    assert_int_equal(r.u.form, MSG_ORIENT_ROTVEC);
    assert_rot(r.u.q, quat_from_rotvec((vec3){0.3, -0.2, 1.1}), 1e-15);
    struct msg_request d =
        parse_ok("{\"op\":\"set\",\"name\":\"a\",\"rotvec\":[0,0,180],\"deg\":true}");
    assert_rot(d.u.q, (quat){0, 0, 0, 1}, 1e-15);
}

static void all_24_euler_orders_match_quat_from_euler(void **state)
{
    (void)state;
    static const char *const seqs[24] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "XYX", "XZX",
                                         "YXY", "YZY", "ZXZ", "ZYZ", "xyz", "xzy", "yxz", "yzx",
                                         "zxy", "zyx", "xyx", "xzx", "yxy", "yzy", "zxz", "zyz"};
    for (int i = 0; i < 24; i++) {
        for (int k = 0; k < 20; k++) {
            vec3 a = {uniform(-PI, PI), uniform(-PI / 2, PI / 2), uniform(-PI, PI)};
            char dg[256];
            snprintf(dg, sizeof dg,
                     "{\"op\":\"rotate\",\"name\":\"a\",\"euler\":[%.17g,%.17g,%.17g],"
                     "\"order\":\"%s\"}",
                     a.x, a.y, a.z, seqs[i]);
            struct msg_request r = parse_ok(dg);
            quat want;
            assert_true(quat_from_euler(seqs[i], a, &want));
            assert_int_equal(r.u.form, MSG_ORIENT_EULER);
            assert_rot(r.u.q, want, 1e-15);
        }
    }
    struct msg_request d = parse_ok(
        "{\"op\":\"set\",\"name\":\"a\",\"euler\":[90,0,0],\"order\":\"ZYX\",\"deg\":true}");
    assert_rot(d.u.q, quat_from_axis_angle((vec3){0, 0, 1}, PI / 2), 1e-15);
}

static void update_fields_are_read(void **state)
{
    (void)state;
    struct msg_request r =
        parse_ok("{\"op\":\"rotate\",\"name\":\"a\",\"q\":[1,0,0,0],\"seq\":4294967295,"
                 "\"t\":-12.5,\"ack\":true,\"teleport\":true,\"mode\":\"interp\","
                 "\"frame\":\"local\",\"id\":\"x\"}");
    assert_int_equal(r.op, MSG_OP_ROTATE);
    assert_true(r.u.has_seq);
    assert_int_equal(r.u.seq, 4294967295u);
    assert_true(r.u.has_t);
    assert_true(r.u.t == -12.5);
    assert_true(r.ack);
    assert_true(r.u.teleport);
    assert_int_equal(r.u.mode, MSG_MODE_INTERP);
    assert_int_equal(r.u.space, MSG_SPACE_LOCAL);
    struct msg_request s =
        parse_ok("{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,0,0],\"seq\":0,\"mode\":\"snap\"}");
    assert_true(s.u.has_seq);
    assert_int_equal(s.u.seq, 0);
    assert_int_equal(s.u.mode, MSG_MODE_SNAP);
    assert_int_equal(s.u.space, MSG_SPACE_WORLD);
    /* frame means nothing to a set and is ignored there */
    parse_ok("{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,0,0],\"frame\":\"up\"}");
}

/* "tau_ms" and "delay_ms": absent keeps, null goes back to the daemon's, a number in range is
 * the object's own, and "auto" is the adaptive delay (delay_ms only); also in a rotate. */
static void own_smoothing_fields_are_read(void **state)
{
    (void)state;
    struct msg_request r = parse_ok("{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,0,0]}");
    assert_int_equal(r.u.smoothing.tau, MSG_SETTING_KEEP);
    assert_int_equal(r.u.smoothing.delay, MSG_SETTING_KEEP);
    r = parse_ok("{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,0,0],\"tau_ms\":250.5,"
                 "\"delay_ms\":\"auto\"}");
    assert_int_equal(r.u.smoothing.tau, MSG_SETTING_VALUE);
    assert_true(r.u.smoothing.tau_ms == 250.5);
    assert_int_equal(r.u.smoothing.delay, MSG_SETTING_AUTO);
    r = parse_ok("{\"op\":\"rotate\",\"name\":\"a\",\"q\":[1,0,0,0],\"tau_ms\":null,"
                 "\"delay_ms\":60000}");
    assert_int_equal(r.u.smoothing.tau, MSG_SETTING_DAEMON);
    assert_int_equal(r.u.smoothing.delay, MSG_SETTING_VALUE);
    assert_true(r.u.smoothing.delay_ms == 60000);
    r = parse_ok("{\"op\":\"set\",\"name\":\"a\",\"p\":[0,0,0],\"tau_ms\":0,\"delay_ms\":null}");
    assert_true(r.u.smoothing.tau == MSG_SETTING_VALUE && r.u.smoothing.tau_ms == 0);
    assert_int_equal(r.u.smoothing.delay, MSG_SETTING_DAEMON);
}

static void a_64_byte_name_and_every_allowed_byte_are_accepted(void **state)
{
    (void)state;
    char dg[200];
    char name[MSG_NAME_MAX + 1];
    memset(name, 'n', MSG_NAME_MAX);
    name[MSG_NAME_MAX] = '\0';
    snprintf(dg, sizeof dg, "{\"op\":\"get\",\"name\":\"%s\"}", name);
    struct msg_request r = parse_ok(dg);
    assert_int_equal(r.u.name_len, 64);
    r = parse_ok("{\"op\":\"delete\",\"name\":\"AZaz09_.:/-\"}");
    assert_string_equal(r.u.name, "AZaz09_.:/-");
    assert_true(msg_name_valid("a", 1));
    assert_false(msg_name_valid("", 0));
    assert_false(msg_name_valid(name, 65));
    assert_false(msg_name_valid("a b", 3));
    assert_false(msg_name_valid("a\0b", 3));
}

static void ids_are_kept_as_json_text_to_echo(void **state)
{
    (void)state;
    assert_string_equal(parse_ok("{\"op\":\"ping\",\"id\":17}").id.text, "17");
    assert_string_equal(parse_ok("{\"op\":\"ping\",\"id\":-3.25}").id.text, "-3.25");
    assert_string_equal(parse_ok("{\"op\":\"ping\",\"id\":1e300}").id.text, "1e+300");
    assert_string_equal(parse_ok("{\"op\":\"ping\",\"id\":\"a\\\"b\"}").id.text, "\"a\\\"b\"");
    assert_string_equal(parse_ok("{\"op\":\"ping\",\"id\":\"\\t\"}").id.text, "\"\\t\"");
    assert_string_equal(parse_ok("{\"op\":\"ping\",\"id\":\"\"}").id.text, "\"\"");
    /* exactly 32 bytes is allowed (33 is in the malformed table) */
    struct msg_request r =
        parse_ok("{\"op\":\"ping\",\"id\":\"0123456789abcdef0123456789abcdef\"}");
    assert_int_equal(r.id.len, 34);
    /* the worst case of escaping fits MSG_ID_JSON_MAX */
    char dg[400];
    snprintf(dg, sizeof dg, "{\"op\":\"ping\",\"id\":\"%s\"}",
             "\\u0001\\u0001\\u0001\\u0001\\u0001\\u0001\\u0001\\u0001"
             "\\u0001\\u0001\\u0001\\u0001\\u0001\\u0001\\u0001\\u0001"
             "\\u0001\\u0001\\u0001\\u0001\\u0001\\u0001\\u0001\\u0001"
             "\\u0001\\u0001\\u0001\\u0001\\u0001\\u0001\\u0001\\u0001");
    r = parse_ok(dg);
    assert_int_equal(r.id.len, MSG_ID_JSON_MAX);
}

static void unknown_fields_are_ignored_and_keys_are_case_sensitive(void **state)
{
    (void)state;
    struct msg_request r = parse_ok("{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,0,0],"
                                    "\"future\":{\"x\":[1,2,{\"y\":null}]},\"Name\":\"b\"}");
    assert_string_equal(r.u.name, "a");
    parse_as("{\"op\":\"set\",\"Name\":\"a\",\"q\":[1,0,0,0]}", MSG_ERR_MISSING_FIELD);
    /* fields another op uses are not validated */
    parse_ok("{\"op\":\"ping\",\"name\":\"not a name\",\"q\":true,\"hz\":-1}");
}

static void whitespace_around_the_object_is_allowed(void **state)
{
    (void)state;
    parse_ok(" \t\r\n{ \"op\" : \"ping\" }\n");
    parse_ok("{\"op\":\"ping\"}\r\n\r\n");
}

static void list_and_subscribe_fields_are_read(void **state)
{
    (void)state;
    struct msg_request l = parse_ok("{\"op\":\"list\",\"filter\":\"arm/*\",\"after\":\"arm/b\"}");
    assert_int_equal(l.op, MSG_OP_LIST);
    assert_int_equal(l.n_filters, 1);
    assert_string_equal(l.filters[0].text, "arm/*");
    assert_true(l.has_after);
    assert_string_equal(l.after, "arm/b");
    assert_int_equal(l.after_len, 5);
    struct msg_request s = parse_ok("{\"op\":\"subscribe\",\"filter\":[\"arm/*\",\"player-?\"],"
                                    "\"hz\":30,\"cookie\":\"00ff00FFabcdef12\",\"id\":3}");
    assert_int_equal(s.op, MSG_OP_SUBSCRIBE);
    assert_int_equal(s.n_filters, 2);
    assert_string_equal(s.filters[1].text, "player-?");
    assert_int_equal(s.filters[1].len, 8);
    assert_true(s.has_hz);
    assert_true(s.hz == 30);
    assert_string_equal(s.cookie, "00ff00FFabcdef12");
    assert_int_equal(s.cookie_len, 16);
    struct msg_request all = parse_ok("{\"op\":\"subscribe\"}");
    assert_int_equal(all.n_filters, 0);
    assert_false(all.has_hz);
    assert_int_equal(all.cookie_len, 0);
    /* 16 globs is the limit (17 is in the malformed table); any request may carry a cookie */
    struct msg_request m = parse_ok("{\"op\":\"list\",\"filter\":[\"a\",\"b\",\"c\",\"d\",\"e\","
                                    "\"f\",\"g\",\"h\",\"i\",\"j\",\"k\",\"l\",\"m\",\"n\",\"o\","
                                    "\"p\"],\"cookie\":\"ab\"}");
    assert_int_equal(m.n_filters, MSG_FILTER_MAX);
    assert_int_equal(parse_ok("{\"op\":\"stats\",\"cookie\":\"ab\"}").cookie_len, 2);
    assert_true(parse_ok("{\"op\":\"subscribe\",\"hz\":1000}").hz == MSG_HZ_MAX);
    assert_true(parse_ok("{\"op\":\"subscribe\",\"hz\":0.5}").hz == 0.5);
}

static void every_op_is_recognized(void **state)
{
    (void)state;
    for (unsigned i = 1; i < MSG_OP_COUNT; i++) {
        char dg[200];
        snprintf(dg, sizeof dg,
                 "{\"op\":\"%s\",\"name\":\"a\",\"q\":[1,0,0,0],\"from\":\"a\",\"to\":\"b\","
                 "\"items\":[{\"op\":\"delete\",\"name\":\"a\"}]}",
                 msg_op_name((enum msg_op)i));
        assert_int_equal(parse_ok(dg).op, i);
    }
}

static void seq_comparison_follows_rfc_1982_and_wraps(void **state)
{
    (void)state;
    assert_true(msg_seq_newer(18, 17));
    assert_false(msg_seq_newer(17, 17));
    assert_false(msg_seq_newer(16, 17));
    assert_true(msg_seq_newer(0, 0xFFFFFFFFu));  /* wrap-around */
    assert_true(msg_seq_newer(5, 0xFFFFFFF0u));  /* wrap-around */
    assert_false(msg_seq_newer(0xFFFFFFFFu, 0)); /* older across the wrap */
    assert_true(msg_seq_newer(0x7FFFFFFFu, 0));  /* just under half the space */
    assert_false(msg_seq_newer(0x80000000u, 0)); /* exactly half: undefined, so not newer */
    assert_false(msg_seq_newer(0x80000001u, 0));
}

static void error_codes_have_unique_names_that_read_back(void **state)
{
    (void)state;
    assert_string_equal(msg_err_name(MSG_OK), "ok");
    for (unsigned i = 1; i < MSG_ERR_COUNT; i++) {
        const char *n = msg_err_name((enum msg_err)i);
        enum msg_err back;
        assert_true(msg_err_from_name(n, strlen(n), &back));
        assert_int_equal(back, i);
        assert_true(strlen(msg_err_description((enum msg_err)i)) > 10);
        for (unsigned j = 1; j < i; j++)
            assert_string_not_equal(n, msg_err_name((enum msg_err)j));
    }
    enum msg_err e;
    assert_false(msg_err_from_name("nope", 4, &e));
    assert_false(msg_err_from_name("bad_json", 3, &e));
    assert_string_equal(msg_err_name((enum msg_err)999), "internal");
    static const char *const required[] = {
        "bad_json",        "not_object",   "unknown_op",       "missing_field",
        "bad_type",        "bad_name",     "bad_orientation",  "non_finite",
        "zero_quaternion", "bad_order",    "duplicate_key",    "too_large",
        "stale",           "unknown_name", "too_many_objects", "too_many_subscribers",
        "rate_limited",    "bad_cookie"};
    for (size_t i = 0; i < sizeof required / sizeof required[0]; i++)
        assert_true(msg_err_from_name(required[i], strlen(required[i]), &e));
}

static void many_members_are_checked_for_duplicates_by_hash(void **state)
{
    (void)state;
    /* 600 distinct members pass; the same with one repeated far apart is a duplicate */
    char *dg = malloc(MSG_REQUEST_MAX_DEFAULT * 4);
    assert_non_null(dg);
    size_t n = (size_t)sprintf(dg, "{\"op\":\"ping\"");
    for (int i = 0; i < 600; i++)
        n += (size_t)sprintf(dg + n, ",\"%x\":0", i);
    dg[n++] = '}';
    struct msg_request r;
    const char *d;
    assert_int_equal(msg_parse_request(dg, n, n, &r, NULL, 0, &d), MSG_OK);
    dg[n - 1] = '\0';
    n--;
    n += (size_t)sprintf(dg + n, ",\"1\":0}");
    assert_int_equal(msg_parse_request(dg, n, n, &r, NULL, 0, &d), MSG_ERR_DUPLICATE_KEY);
    free(dg);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_set_with_a_q_array_is_normalized),
        cmocka_unit_test(a_named_q_is_read_whatever_the_key_order),
        cmocka_unit_test(axis_angle_in_degrees_equals_radians),
        cmocka_unit_test(a_zero_axis_with_a_zero_angle_is_the_identity),
        cmocka_unit_test(a_rotvec_matches_the_exponential_map),
        cmocka_unit_test(all_24_euler_orders_match_quat_from_euler),
        cmocka_unit_test(update_fields_are_read),
        cmocka_unit_test(own_smoothing_fields_are_read),
        cmocka_unit_test(a_64_byte_name_and_every_allowed_byte_are_accepted),
        cmocka_unit_test(ids_are_kept_as_json_text_to_echo),
        cmocka_unit_test(unknown_fields_are_ignored_and_keys_are_case_sensitive),
        cmocka_unit_test(whitespace_around_the_object_is_allowed),
        cmocka_unit_test(list_and_subscribe_fields_are_read),
        cmocka_unit_test(every_op_is_recognized),
        cmocka_unit_test(seq_comparison_follows_rfc_1982_and_wraps),
        cmocka_unit_test(error_codes_have_unique_names_that_read_back),
        cmocka_unit_test(many_members_are_checked_for_duplicates_by_hash),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
