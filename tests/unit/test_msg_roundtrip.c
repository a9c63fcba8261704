/* tests/unit/test_msg_roundtrip.c: encode, then parse, every message type: the client's
 * requests through msg_parse_request, the daemon's replies through msg_parse_reply; decoded
 * orientations within 1e-8 rad of the source, and a tap entry's numbers bit for bit. Seeded
 * random content. */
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

#define ROUNDS    2000
#define ANGLE_EPS 1e-8

static uint64_t rng_state = 0x94D049BB133111EBull;
static uint64_t next_u64(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * 2685821657736338717ull;
}
static double uniform(double lo, double hi)
{
    return lo + (hi - lo) * (double)(next_u64() >> 11) / 9007199254740992.0;
}

static quat random_unit(void)
{
    quat q, out;
    do {
        q = (quat){uniform(-1, 1), uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
    } while (!quat_normalize(q, &out) || quat_norm(q) < 0.1);
    return out;
}

static size_t random_name(char *dst)
{
    static const char set[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.:/-";
    size_t n = 1 + next_u64() % MSG_NAME_MAX;
    for (size_t i = 0; i < n; i++)
        dst[i] = set[next_u64() % (sizeof set - 1)];
    dst[n] = '\0';
    return n;
}

/* A random id: none, an integer, or a string with bytes that need escaping. */
static void random_id(struct msg_id *id)
{
    switch (next_u64() % 3) {
    case 0:
        id->len = 0;
        id->text[0] = '\0';
        break;
    case 1:
        id->len = (uint8_t)snprintf(id->text, sizeof id->text, "%u", (unsigned)next_u64());
        break;
    default:
        id->len = (uint8_t)snprintf(id->text, sizeof id->text, "\"r\\\"%u\\\\\\n\"",
                                    (unsigned)(next_u64() % 100000));
    }
}

/* Encodes req, then parses the bytes from an exact-size copy. */
static struct msg_request through_the_wire(const struct msg_request *req)
{
    char buf[MSG_REQUEST_MAX_DEFAULT];
    size_t n = msg_encode_request(buf, sizeof buf, req);
    assert_true(n > 0);
    /* one byte less does not fit: the length is exact */
    assert_int_equal(msg_encode_request(buf, n - 1, req), 0);
    assert_int_equal(msg_encode_request(buf, n, req), n);
    char *copy = malloc(n);
    assert_non_null(copy);
    memcpy(copy, buf, n);
    struct msg_request out;
    const char *detail;
    enum msg_err e = msg_parse_request(copy, n, MSG_REQUEST_MAX_DEFAULT, &out, NULL, 0, &detail);
    if (e)
        print_error("%.*s: %s (%s)\n", (int)n, buf, msg_err_name(e), detail);
    assert_int_equal(e, MSG_OK);
    free(copy);
    return out;
}

/* Random own smoothing settings: tau KEEP, DAEMON or VALUE; delay also AUTO. A tap entry's are the
 * object's own, never DAEMON. */
static struct msg_smoothing random_smoothing(bool tap)
{
    struct msg_smoothing s = {.tau = (enum msg_setting)(next_u64() % 3),
                              .delay = (enum msg_setting)(next_u64() % 4),
                              .tau_ms = uniform(0, MSG_TAU_MS_MAX),
                              .delay_ms = uniform(0, MSG_DELAY_MS_MAX)};
    if (tap && s.tau == MSG_SETTING_DAEMON)
        s.tau = MSG_SETTING_KEEP;
    if (tap && s.delay == MSG_SETTING_DAEMON)
        s.delay = MSG_SETTING_AUTO;
    return s;
}

/* Settings travel exactly: the kind, and the number bit for bit where there is one. */
static void assert_same_smoothing(const struct msg_smoothing *got, const struct msg_smoothing *want)
{
    assert_int_equal(got->tau, want->tau);
    assert_int_equal(got->delay, want->delay);
    if (want->tau == MSG_SETTING_VALUE)
        assert_true(got->tau_ms == want->tau_ms);
    if (want->delay == MSG_SETTING_VALUE)
        assert_true(got->delay_ms == want->delay_ms);
}

static void updates_round_trip_with_orientation_within_1e_8_rad(void **state)
{
    (void)state;
    double worst = 0;
    for (int i = 0; i < ROUNDS; i++) {
        struct msg_request r;
        memset(&r, 0, sizeof r);
        r.op = (i & 1) ? MSG_OP_ROTATE : MSG_OP_SET;
        random_id(&r.id);
        r.u.name_len = random_name(r.u.name);
        r.u.form = MSG_ORIENT_Q;
        r.u.q = random_unit();
        r.u.has_p = next_u64() & 1;
        r.u.p = (vec3){uniform(-1e6, 1e6), uniform(-1, 1), uniform(-1e-6, 1e-6)};
        r.u.parent = (enum msg_parent)(next_u64() % 3);
        r.u.parent_len = random_name(r.u.parent_name);
        r.u.has_seq = next_u64() & 1;
        r.u.seq = (uint32_t)next_u64();
        r.u.has_t = next_u64() & 1;
        r.u.t = uniform(-1e9, 1e9);
        r.ack = next_u64() & 1;
        r.u.teleport = next_u64() & 1;
        r.u.mode = (enum msg_mode)(next_u64() % 4);
        r.u.space = (enum msg_space)(next_u64() % 2);
        r.u.smoothing = random_smoothing(false);
        struct msg_request got = through_the_wire(&r);
        assert_int_equal(got.op, r.op);
        assert_int_equal(got.id.len, r.id.len);
        assert_memory_equal(got.id.text, r.id.text, r.id.len);
        assert_string_equal(got.u.name, r.u.name);
        double a = quat_angle(got.u.q, r.u.q);
        worst = a > worst ? a : worst;
        assert_true(a <= ANGLE_EPS);
        assert_int_equal(got.u.has_p, r.u.has_p);
        if (r.u.has_p) /* positions travel exactly: 17 significant digits */
            assert_true(got.u.p.x == r.u.p.x && got.u.p.y == r.u.p.y && got.u.p.z == r.u.p.z);
        assert_int_equal(got.u.parent, r.u.parent);
        if (r.u.parent == MSG_PARENT_NAME)
            assert_string_equal(got.u.parent_name, r.u.parent_name);
        assert_int_equal(got.u.has_seq, r.u.has_seq);
        if (r.u.has_seq)
            assert_int_equal(got.u.seq, r.u.seq);
        assert_int_equal(got.u.has_t, r.u.has_t);
        if (r.u.has_t)
            assert_true(got.u.t == r.u.t);
        assert_int_equal(got.ack, r.ack);
        assert_int_equal(got.u.teleport, r.u.teleport);
        assert_int_equal(got.u.mode, r.u.mode);
        assert_int_equal(got.u.space, r.op == MSG_OP_ROTATE ? r.u.space : MSG_SPACE_WORLD);
        assert_same_smoothing(&got.u.smoothing, &r.u.smoothing);
    }
    print_message("worst orientation error after a round trip: %.3g rad\n", worst);
}

/* A request's p and t keep every bit, the sign of zero included (a replay of a recording). */
static void a_requests_numbers_keep_the_sign_of_zero(void **state)
{
    (void)state;
    struct msg_request r;
    memset(&r, 0, sizeof r);
    r.op = MSG_OP_SET;
    r.u.name_len = 1;
    memcpy(r.u.name, "a", 2);
    r.u.form = MSG_ORIENT_Q;
    r.u.q = (quat){1, 0, 0, 0};
    r.u.has_p = true;
    r.u.p = (vec3){-0.0, 0.1, -0.0};
    r.u.has_t = true;
    r.u.t = -0.0;
    struct msg_request got = through_the_wire(&r);
    assert_true(signbit(got.u.p.x) && got.u.p.y == 0.1 && signbit(got.u.p.z));
    assert_true(got.u.t == 0 && signbit(got.u.t));
}

static void queries_round_trip(void **state)
{
    (void)state;
    static const enum msg_op ops[] = {MSG_OP_GET,        MSG_OP_DELETE, MSG_OP_LIST,
                                      MSG_OP_STATS,      MSG_OP_PING,   MSG_OP_SUBSCRIBE,
                                      MSG_OP_UNSUBSCRIBE};
    for (int i = 0; i < ROUNDS; i++) {
        struct msg_request r;
        memset(&r, 0, sizeof r);
        r.op = ops[next_u64() % (sizeof ops / sizeof ops[0])];
        random_id(&r.id);
        r.u.name_len = random_name(r.u.name);
        r.n_filters = next_u64() % (MSG_FILTER_MAX + 1);
        for (size_t k = 0; k < r.n_filters; k++) {
            size_t n = random_name(r.filters[k].text);
            r.filters[k].text[n - 1] = '*';
            r.filters[k].len = (uint8_t)n;
        }
        r.has_after = next_u64() & 1;
        r.after_len = random_name(r.after);
        r.has_hz = next_u64() & 1;
        r.hz = (double)(1 + next_u64() % 1000);
        r.cookie_len = next_u64() % (MSG_COOKIE_HEX_MAX + 1);
        for (size_t k = 0; k < r.cookie_len; k++)
            r.cookie[k] = "0123456789abcdef"[next_u64() % 16];
        r.cookie[r.cookie_len] = '\0';
        struct msg_request got = through_the_wire(&r);
        assert_int_equal(got.op, r.op);
        assert_int_equal(got.id.len, r.id.len);
        assert_int_equal(got.cookie_len, r.cookie_len);
        assert_memory_equal(got.cookie, r.cookie, r.cookie_len);
        if (r.op == MSG_OP_GET || r.op == MSG_OP_DELETE)
            assert_string_equal(got.u.name, r.u.name);
        if (r.op == MSG_OP_LIST || r.op == MSG_OP_SUBSCRIBE) {
            assert_int_equal(got.n_filters, r.n_filters);
            for (size_t k = 0; k < r.n_filters; k++)
                assert_string_equal(got.filters[k].text, r.filters[k].text);
        }
        if (r.op == MSG_OP_LIST) {
            assert_int_equal(got.has_after, r.has_after);
            if (r.has_after)
                assert_string_equal(got.after, r.after);
        }
        if (r.op == MSG_OP_SUBSCRIBE) {
            assert_int_equal(got.has_hz, r.has_hz);
            if (r.has_hz)
                assert_true(got.hz == r.hz);
        }
    }
}

/* Parses a reply from an exact-size copy. */
static struct msg_reply reply_of(const char *buf, size_t n, const struct msg_reply_handlers *h)
{
    assert_true(n > 0);
    char *copy = malloc(n);
    assert_non_null(copy);
    memcpy(copy, buf, n);
    struct msg_reply r;
    const char *detail;
    enum msg_err e = msg_parse_reply(copy, n, &r, h, &detail);
    if (e)
        print_error("%.*s: %s (%s)\n", (int)n, buf, msg_err_name(e), detail);
    assert_int_equal(e, MSG_OK);
    free(copy);
    return r;
}

static void assert_same_id(const struct msg_reply *r, const struct msg_id *id)
{
    assert_int_equal(r->id.len, id->len);
    assert_memory_equal(r->id.text, id->text, id->len);
}

static void ack_error_pong_subscribed_challenge_round_trip(void **state)
{
    (void)state;
    char buf[MSG_PAYLOAD_DEFAULT];
    for (int i = 0; i < ROUNDS; i++) {
        struct msg_id id;
        random_id(&id);
        uint32_t seq = (uint32_t)next_u64();
        struct msg_reply r = reply_of(buf, msg_encode_ack(buf, sizeof buf, &id, i & 1, seq), NULL);
        assert_int_equal(r.op, MSG_REPLY_ACK);
        assert_same_id(&r, &id);
        assert_int_equal(r.has_seq, i & 1);
        if (i & 1)
            assert_int_equal(r.seq, seq);

        enum msg_err code = (enum msg_err)(1 + next_u64() % (MSG_ERR_COUNT - 1));
        const char *detail = msg_err_description(code);
        r = reply_of(buf, msg_encode_error(buf, sizeof buf, code, detail, &id), NULL);
        assert_int_equal(r.op, MSG_REPLY_ERROR);
        assert_int_equal(r.code, code);
        assert_string_equal(r.detail, detail);
        assert_same_id(&r, &id);

        double t = uniform(0, 1e7);
        r = reply_of(buf, msg_encode_pong(buf, sizeof buf, t, &id), NULL);
        assert_int_equal(r.op, MSG_REPLY_PONG);
        assert_true(fabs(r.t - t) <= 1e-9 * fmax(1, t / 1e6));
        assert_same_id(&r, &id);

        double hz = uniform(0.1, 1000);
        r = reply_of(buf, msg_encode_subscribed(buf, sizeof buf, 10.0, hz, 3, &id), NULL);
        assert_int_equal(r.op, MSG_REPLY_SUBSCRIBED);
        assert_true(r.expires == 10.0);
        assert_true(r.hz == hz);
        assert_int_equal(r.every, 3);

        static const char cookie[] = "0123456789abcdef0123456789abcdef";
        r = reply_of(buf, msg_encode_challenge(buf, sizeof buf, cookie, 32, &id), NULL);
        assert_int_equal(r.op, MSG_REPLY_CHALLENGE);
        assert_string_equal(r.cookie, cookie);
        assert_same_id(&r, &id);
    }
    /* an error without detail or id */
    struct msg_reply r =
        reply_of(buf, msg_encode_error(buf, sizeof buf, MSG_ERR_STALE, NULL, NULL), NULL);
    assert_int_equal(r.code, MSG_ERR_STALE);
    assert_string_equal(r.detail, "");
    assert_int_equal(r.id.len, 0);
}

static void objects_round_trip_within_1e_8_rad(void **state)
{
    (void)state;
    char buf[MSG_PAYLOAD_DEFAULT];
    for (int i = 0; i < ROUNDS; i++) {
        char name[MSG_NAME_MAX + 1];
        struct msg_object_info o = {.name = name,
                                    .name_len = random_name(name),
                                    .q = random_unit(),
                                    .target = random_unit(),
                                    .age = uniform(0, 1e5),
                                    .updates = next_u64() >> 12,
                                    .mode = (enum msg_mode)(1 + next_u64() % 3),
                                    .tau_ms = uniform(0, MSG_TAU_MS_MAX),
                                    .delay_ms = uniform(0, MSG_DELAY_MS_MAX),
                                    .delay_auto = next_u64() & 1,
                                    .interval_ms = uniform(0, 1000),
                                    .spread_ms = (next_u64() & 1) ? uniform(0, 1000) : NAN};
        struct msg_id id;
        random_id(&id);
        size_t n = msg_encode_object(buf, sizeof buf, &o, &id);
        assert_int_equal(msg_encode_object(buf, n - 1, &o, &id), 0);
        struct msg_reply r = reply_of(buf, n, NULL);
        assert_int_equal(r.op, MSG_REPLY_OBJECT);
        assert_string_equal(r.name, name);
        assert_true(quat_angle(r.q, o.q) <= ANGLE_EPS);
        assert_true(quat_angle(r.target, o.target) <= ANGLE_EPS);
        assert_true(fabs(r.age - o.age) <= 5e-7);
        assert_true(r.updates == o.updates);
        assert_int_equal(r.mode, o.mode);
        assert_true(r.tau_ms == o.tau_ms); /* 17 significant digits */
        assert_true(fabs(r.delay_ms - o.delay_ms) <= 5e-4);
        assert_int_equal(r.delay_auto, o.delay_auto);
        if (o.delay_auto && isfinite(o.spread_ms)) {
            assert_true(fabs(r.interval_ms - o.interval_ms) <= 5e-4);
            assert_true(fabs(r.spread_ms - o.spread_ms) <= 5e-4);
        } else { /* only an adaptive delay that has measured them shows them */
            assert_true(isnan(r.interval_ms) && isnan(r.spread_ms));
        }
        assert_same_id(&r, &id);
    }
}

struct names_seen {
    char names[200][MSG_NAME_MAX + 1];
    size_t n;
};

static void on_name(void *ctx, const char *name, size_t len)
{
    struct names_seen *s = ctx;
    assert_true(s->n < 200 && len <= MSG_NAME_MAX);
    memcpy(s->names[s->n], name, len);
    s->names[s->n++][len] = '\0';
}

static void names_page_to_fit_and_round_trip(void **state)
{
    (void)state;
    char all[200][MSG_NAME_MAX + 1];
    for (int i = 0; i < 200; i++)
        random_name(all[i]);
    struct msg_id id = {"\"page\"", 6};
    char buf[MSG_PAYLOAD_DEFAULT];
    size_t next = 0, pages = 0;
    while (next < 200) {
        struct msg_names_writer w;
        msg_names_begin(&w, buf, sizeof buf, &id);
        size_t first = next;
        while (next < 200 && msg_names_add(&w, all[next], strlen(all[next])))
            next++;
        assert_true(next > first); /* every page makes progress */
        size_t n = msg_names_end(&w, next < 200);
        assert_true(n > 0 && n <= sizeof buf);
        struct names_seen seen = {.n = 0};
        struct msg_reply_handlers h = {.ctx = &seen, .name = on_name};
        struct msg_reply r = reply_of(buf, n, &h);
        assert_int_equal(r.op, MSG_REPLY_NAMES);
        assert_int_equal(r.n_names, next - first);
        assert_int_equal(r.more, next < 200);
        assert_same_id(&r, &id);
        for (size_t k = 0; k < seen.n; k++)
            assert_string_equal(seen.names[k], all[first + k]);
        pages++;
    }
    assert_true(pages > 1);
    /* an empty list, and a buffer too small for even that */
    struct msg_names_writer w;
    msg_names_begin(&w, buf, sizeof buf, NULL);
    struct msg_reply r = reply_of(buf, msg_names_end(&w, false), NULL);
    assert_int_equal(r.n_names, 0);
    assert_false(r.more);
    msg_names_begin(&w, buf, 10, NULL);
    assert_false(msg_names_add(&w, "a", 1));
    assert_int_equal(msg_names_end(&w, false), 0);
}

/* The "next" cursor: written by msg_names_end_next, read back by msg_parse_reply; a page filled
 * to the last byte still has room for the longest cursor; an invalid one is refused both ways. */
static void names_carry_the_next_cursor(void **state)
{
    (void)state;
    char longest[MSG_NAME_MAX + 1];
    memset(longest, 'n', MSG_NAME_MAX);
    longest[MSG_NAME_MAX] = '\0';
    struct msg_id id = {"7", 1};
    char buf[MSG_PAYLOAD_DEFAULT];
    struct msg_names_writer w;
    msg_names_begin(&w, buf, sizeof buf, &id);
    size_t added = 0;
    while (msg_names_add(&w, longest, MSG_NAME_MAX))
        added++;
    size_t n = msg_names_end_next(&w, longest, MSG_NAME_MAX);
    assert_true(n > 0 && n <= sizeof buf);
    struct msg_reply r = reply_of(buf, n, NULL);
    assert_int_equal(r.n_names, added);
    assert_true(r.more);
    assert_int_equal(r.next_len, MSG_NAME_MAX);
    assert_string_equal(r.next, longest);
    assert_same_id(&r, &id);

    msg_names_begin(&w, buf, sizeof buf, NULL);
    r = reply_of(buf, msg_names_end(&w, true), NULL);
    assert_true(r.more);
    assert_int_equal(r.next_len, 0); /* no cursor: the client pages by the last name */

    msg_names_begin(&w, buf, sizeof buf, NULL);
    assert_int_equal(msg_names_end_next(&w, "bad name", 8), 0);
    static const char bad[] = "{\"op\":\"names\",\"names\":[],\"more\":true,\"next\":\"a b\"}";
    struct msg_reply out;
    const char *detail = NULL;
    assert_int_equal(msg_parse_reply(bad, sizeof bad - 1, &out, NULL, &detail), MSG_ERR_BAD_NAME);
    static const char num[] = "{\"op\":\"names\",\"names\":[],\"more\":true,\"next\":5}";
    assert_int_equal(msg_parse_reply(num, sizeof num - 1, &out, NULL, &detail), MSG_ERR_BAD_NAME);
}

struct stats_seen {
    int count;
    double bad_json, uptime, datagrams;
    bool saw_null;
};

static void on_stat(void *ctx, const char *key, double v)
{
    struct stats_seen *s = ctx;
    s->count++;
    if (strcmp(key, "rejected.bad_json") == 0)
        s->bad_json = v;
    else if (strcmp(key, "uptime") == 0)
        s->uptime = v;
    else if (strcmp(key, "datagrams_in") == 0)
        s->datagrams = v;
    else if (strcmp(key, "nan") == 0)
        s->saw_null = isnan(v);
}

static void stats_round_trip_with_nested_counters(void **state)
{
    (void)state;
    const struct msg_stat st[] = {
        {"datagrams_in", MSG_STAT_U64, {.u = 123456789}},
        {"rejected", MSG_STAT_BEGIN, {0}},
        {"bad_json", MSG_STAT_U64, {.u = 3}},
        {"stale", MSG_STAT_U64, {.u = 0}},
        {NULL, MSG_STAT_END, {0}},
        {"uptime", MSG_STAT_F64, {.d = 12.75}},
        {"nan", MSG_STAT_F64, {.d = NAN}},
    };
    char buf[MSG_PAYLOAD_DEFAULT];
    struct msg_id id = {"5", 1};
    size_t n = msg_encode_stats(buf, sizeof buf, st, 7, &id);
    assert_int_equal(msg_encode_stats(buf, n - 1, st, 7, &id), 0);
    struct stats_seen seen = {0};
    struct msg_reply_handlers h = {.ctx = &seen, .stat = on_stat};
    struct msg_reply r = reply_of(buf, n, &h);
    assert_int_equal(r.op, MSG_REPLY_STATS);
    assert_same_id(&r, &id);
    assert_int_equal(seen.count, 5);
    assert_true(seen.bad_json == 3);
    assert_true(seen.uptime == 12.75);
    assert_true(seen.datagrams == 123456789);
    assert_true(seen.saw_null);
    /* unbalanced nesting is refused */
    assert_int_equal(msg_encode_stats(buf, sizeof buf, st, 3, &id), 0);
    assert_int_equal(msg_encode_stats(buf, sizeof buf, st + 4, 1, &id), 0);
}

struct text_seen {
    char version[32], mode[32], on[8];
    bool path_null;
    size_t texts;
};

static void on_stat_text(void *ctx, const char *key, const char *v)
{
    struct text_seen *s = ctx;
    s->texts++;
    if (strcmp(key, "version") == 0)
        snprintf(s->version, sizeof s->version, "%s", v);
    else if (strcmp(key, "settings.mode") == 0)
        snprintf(s->mode, sizeof s->mode, "%s", v);
    else if (strcmp(key, "settings.state-reset") == 0)
        snprintf(s->on, sizeof s->on, "%s", v);
}

static void on_stat_null(void *ctx, const char *key, double v)
{
    struct text_seen *s = ctx;
    if (strcmp(key, "settings.keys") == 0)
        s->path_null = isnan(v);
}

/* Texts are escaped and reach stat_text, as do booleans; a NULL text is null (NaN to stat). */
static void stats_carry_texts_and_switches(void **state)
{
    (void)state;
    const struct msg_stat st[] = {
        {"version", MSG_STAT_STR, {.s = "0.1.0 \"dev\""}}, {"settings", MSG_STAT_BEGIN, {0}},
        {"mode", MSG_STAT_STR, {.s = "follow"}},           {"keys", MSG_STAT_STR, {.s = NULL}},
        {"state-reset", MSG_STAT_BOOL, {.b = true}},       {NULL, MSG_STAT_END, {0}},
    };
    char buf[MSG_PAYLOAD_DEFAULT];
    size_t n = msg_encode_stats(buf, sizeof buf, st, 6, NULL);
    assert_true(n > 0);
    assert_non_null(strstr(buf, "\"version\":\"0.1.0 \\\"dev\\\"\""));
    assert_non_null(strstr(buf, "\"keys\":null,\"state-reset\":true}"));
    struct text_seen seen = {0};
    struct msg_reply_handlers h = {.ctx = &seen, .stat = on_stat_null, .stat_text = on_stat_text};
    struct msg_reply r = reply_of(buf, n, &h);
    assert_int_equal(r.op, MSG_REPLY_STATS);
    assert_string_equal(seen.version, "0.1.0 \"dev\"");
    assert_string_equal(seen.mode, "follow");
    assert_string_equal(seen.on, "true");
    assert_true(seen.path_null);
    assert_int_equal(seen.texts, 3);
    /* a parser with only a stat handler skips them, as clients older than the texts did */
    struct msg_reply_handlers only_numbers = {.ctx = &seen, .stat = on_stat_null};
    seen.texts = 0;
    r = reply_of(buf, n, &only_numbers);
    assert_int_equal(r.op, MSG_REPLY_STATS);
    assert_int_equal(seen.texts, 0);
}

/* ---- Tap entries: every number to the last bit ------------------------------------------- */

/* Any finite double, from random bits: subnormals, huge exponents and every digit. */
static double any_double(void)
{
    for (;;) {
        uint64_t bits = next_u64();
        double d;
        memcpy(&d, &bits, sizeof d);
        if (isfinite(d))
            return d;
    }
}

/* A number as a tap carries one: random bits, a unit-range value, a whole number or zero. */
static double tap_number(void)
{
    switch (next_u64() % 4) {
    case 0:
        return any_double();
    case 1:
        return uniform(-1, 1);
    case 2:
        return (double)(int64_t)(next_u64() >> 12) * (next_u64() & 1 ? 1 : -1);
    default:
        return 0;
    }
}

static bool same_bits(double a, double b)
{
    return memcmp(&a, &b, sizeof a) == 0;
}

#define assert_same_bits(a, b)                                                                     \
    do {                                                                                           \
        double a_ = (a), b_ = (b);                                                                 \
        if (!same_bits(a_, b_))                                                                    \
            fail_msg("%s = %.17g (%a) came back as %.17g (%a)", #b, b_, b_, a_, a_);               \
    } while (0)

/* A key name: 1 to 32 of [A-Za-z0-9_.-]. */
static size_t random_key(char *dst)
{
    static const char set[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.-";
    size_t n = 1 + next_u64() % MSG_KEY_NAME_MAX;
    for (size_t i = 0; i < n; i++)
        dst[i] = set[next_u64() % (sizeof set - 1)];
    dst[n] = '\0';
    return n;
}

/* Encodes e (checking that the length is exact) and parses it back. */
static struct msg_reply tap_through_the_wire(char *buf, size_t cap, const struct msg_tap_info *e)
{
    size_t n = msg_encode_tap(buf, cap, e);
    assert_true(n > 0);
    assert_int_equal(msg_encode_tap(buf, n - 1, e), 0);
    assert_int_equal(msg_encode_tap(buf, n, e), n);
    struct msg_reply r = reply_of(buf, n, NULL);
    assert_int_equal(r.op, MSG_REPLY_TAP);
    return r;
}

/* Every field of entry e is in r: the doubles bit for bit. */
static void assert_same_entry(const struct msg_reply *r, const struct msg_tap_info *e)
{
    assert_int_equal(r->entry.kind, e->kind);
    assert_int_equal(r->name_len, e->name_len);
    assert_memory_equal(r->name, e->name, e->name_len);
    if (e->kind != MSG_OP_DELETE) {
        assert_same_bits(r->q.w, e->q.w);
        assert_same_bits(r->q.x, e->q.x);
        assert_same_bits(r->q.y, e->q.y);
        assert_same_bits(r->q.z, e->q.z);
        assert_int_equal(r->entry.has_p, e->has_p);
        if (e->has_p) {
            assert_same_bits(r->p.x, e->p.x);
            assert_same_bits(r->p.y, e->p.y);
            assert_same_bits(r->p.z, e->p.z);
        }
        assert_int_equal(r->has_parent, e->parent != NULL);
        if (e->parent != NULL) {
            assert_int_equal(r->parent_len, e->parent_len);
            assert_memory_equal(r->parent, e->parent, e->parent_len);
        }
        assert_int_equal(r->mode, e->mode);
        assert_same_smoothing(&r->smoothing, &e->smoothing);
        assert_int_equal(r->entry.teleport, e->teleport);
        assert_int_equal(r->has_seq, e->has_seq);
        if (e->has_seq)
            assert_int_equal(r->seq, e->seq);
        assert_int_equal(r->entry.has_t, e->has_t);
        if (e->has_t)
            assert_same_bits(r->entry.t, e->t);
    } else { /* a delete carries none of the update's fields */
        assert_false(r->entry.has_p);
        assert_false(r->has_parent);
        assert_false(r->has_seq);
        assert_false(r->entry.has_t);
        assert_false(r->entry.teleport);
    }
    assert_same_bits(r->entry.at, e->at);
    assert_same_bits(r->entry.arrival, e->arrival);
    assert_string_equal(r->entry.source, e->source);
    assert_int_equal(r->entry.has_key, e->key != NULL);
    if (e->key != NULL)
        assert_string_equal(r->entry.key, e->key);
    assert_true(r->entry.dropped == e->dropped);
}

static void tap_entries_round_trip_bit_exact(void **state)
{
    (void)state;
    char buf[1024]; /* TAP_ENTRY_MAX, the daemon's bound */
    for (int i = 0; i < ROUNDS; i++) {
        char name[MSG_NAME_MAX + 1], parent[MSG_NAME_MAX + 1], key[MSG_KEY_NAME_MAX + 1];
        char source[64];
        static const enum msg_op kinds[] = {MSG_OP_SET, MSG_OP_ROTATE, MSG_OP_DELETE};
        int source_len =
            next_u64() & 1
                ? snprintf(source, sizeof source, "%u.%u.%u.%u:%u", (unsigned)(next_u64() % 256),
                           (unsigned)(next_u64() % 256), (unsigned)(next_u64() % 256),
                           (unsigned)(next_u64() % 256), (unsigned)(next_u64() % 65536))
                : snprintf(source, sizeof source, "[ffff:%x::%x]:%u",
                           (unsigned)(next_u64() % 65536), (unsigned)(next_u64() % 65536),
                           (unsigned)(next_u64() % 65536));
        struct msg_tap_info e = {
            .kind = kinds[next_u64() % 3],
            .name = name,
            .name_len = random_name(name),
            .q = {tap_number(), tap_number(), tap_number(), tap_number()},
            .has_p = next_u64() & 1,
            .p = {tap_number(), tap_number(), tap_number()},
            .mode = (enum msg_mode)(1 + next_u64() % 3),
            .smoothing = random_smoothing(true),
            .teleport = next_u64() & 1,
            .has_seq = next_u64() & 1,
            .seq = (uint32_t)next_u64(),
            .has_t = next_u64() & 1,
            .t = tap_number(),
            .at = tap_number(),
            .arrival = tap_number(),
            .source = source,
            .source_len = (size_t)source_len,
            .dropped = next_u64() & 1 ? next_u64() >> 11 : 0, /* below 2^53: exact in JSON */
        };
        if (i % 4 == 0) /* a unit quaternion, as the daemon sends */
            e.q = random_unit();
        if (next_u64() & 1) {
            e.parent = parent;
            e.parent_len = random_name(parent);
        }
        if (next_u64() & 1) {
            e.key = key;
            e.key_len = random_key(key);
        }
        struct msg_reply r = tap_through_the_wire(buf, sizeof buf, &e);
        assert_same_entry(&r, &e);
    }
}

/* The documented examples' shapes, each field on or off: without p, parent, key or dropped; a
 * delete with and without them; the extremes of seq and dropped. */
static void tap_entries_with_and_without_their_optional_fields_round_trip(void **state)
{
    (void)state;
    char buf[1024];
    struct msg_tap_info full = {
        .kind = MSG_OP_SET,
        .name = "arm/wrist",
        .name_len = 9,
        .q = {0.9238795325112867, 0, 0.3826834323650898, 0},
        .has_p = true,
        .p = {0, 0, 0.3},
        .parent = "arm/base",
        .parent_len = 8,
        .mode = MSG_MODE_INTERP,
        .teleport = true,
        .has_seq = true,
        .seq = 17,
        .has_t = true,
        .t = 1041.25,
        .at = 12.003118,
        .arrival = 12.004001,
        .source = "127.0.0.1:51234",
        .source_len = 15,
        .key = "arm-controller",
        .key_len = 14,
        .dropped = 3,
    };
    struct msg_reply r = tap_through_the_wire(buf, sizeof buf, &full);
    assert_same_entry(&r, &full);
    assert_non_null(strstr(buf, "\"dropped\":3"));

    struct msg_tap_info bare = full; /* no p, a root, no seq, t, key, teleport or loss */
    bare.has_p = false;
    bare.parent = NULL;
    bare.parent_len = 0;
    bare.teleport = false;
    bare.has_seq = false;
    bare.has_t = false;
    bare.key = NULL;
    bare.key_len = 0;
    bare.dropped = 0;
    bare.mode = MSG_MODE_SNAP;
    size_t n = msg_encode_tap(buf, sizeof buf, &bare);
    assert_true(n > 0);
    buf[n] = '\0';
    static const char bare_text[] =
        "{\"op\":\"tap\",\"kind\":\"set\",\"name\":\"arm/wrist\","
        "\"q\":[0.92387953251128674,0,0.38268343236508978,0],\"parent\":null,\"mode\":\"snap\","
        "\"at\":12.003118000000001,\"arrival\":12.004001000000001,\"source\":\"127.0.0.1:51234\"}";
    assert_string_equal(buf, bare_text);
    r = tap_through_the_wire(buf, sizeof buf, &bare);
    assert_same_entry(&r, &bare);

    struct msg_tap_info rotate = bare;
    rotate.kind = MSG_OP_ROTATE;
    rotate.mode = MSG_MODE_FOLLOW;
    rotate.has_seq = true;
    rotate.seq = UINT32_MAX;
    rotate.dropped = (UINT64_C(1) << 53) - 1;
    r = tap_through_the_wire(buf, sizeof buf, &rotate);
    assert_same_entry(&r, &rotate);

    /* a delete: kind, name, at, arrival, source, and key and dropped when there */
    struct msg_tap_info del = full;
    del.kind = MSG_OP_DELETE;
    del.name = "arm/old";
    del.name_len = 7;
    del.at = del.arrival = 12.5;
    del.source = "[::1]:5";
    del.source_len = 7;
    r = tap_through_the_wire(buf, sizeof buf, &del);
    assert_same_entry(&r, &del);
    n = msg_encode_tap(buf, sizeof buf, &del);
    buf[n] = '\0';
    assert_null(strstr(buf, "\"q\""));
    assert_null(strstr(buf, "\"seq\""));
    assert_null(strstr(buf, "\"parent\""));
    del.key = NULL;
    del.key_len = 0;
    del.dropped = 0;
    n = msg_encode_tap(buf, sizeof buf, &del);
    buf[n] = '\0';
    assert_string_equal(buf, "{\"op\":\"tap\",\"kind\":\"delete\",\"name\":\"arm/old\",\"at\":12.5,"
                             "\"arrival\":12.5,\"source\":\"[::1]:5\"}");
    r = tap_through_the_wire(buf, sizeof buf, &del);
    assert_same_entry(&r, &del);
    assert_int_equal(r.entry.dropped, 0);
}

/* docs/PROTOCOL.md: "Every number is written exactly ... so that a recording replays to the
 * last bit." -0.0 is a double of its own (a sender's "q":[1,-0.0,0,0] is held as it came). */
static void a_negative_zero_in_a_tap_entry_keeps_its_sign(void **state)
{
    (void)state;
    char buf[1024];
    struct msg_tap_info e = {
        .kind = MSG_OP_SET,
        .name = "a",
        .name_len = 1,
        .q = {1, -0.0, 0, -0.0},
        .has_p = true,
        .p = {-0.0, 1, 2},
        .mode = MSG_MODE_SNAP,
        .has_t = true,
        .t = -0.0,
        .at = 1,
        .arrival = 1,
        .source = "127.0.0.1:1",
        .source_len = 11,
    };
    size_t n = msg_encode_tap(buf, sizeof buf, &e);
    assert_true(n > 0);
    buf[n] = '\0';
    struct msg_reply r = tap_through_the_wire(buf, sizeof buf, &e);
    if (!same_bits(r.q.x, -0.0))
        fail_msg("-0.0 came back as +0.0 from %s", buf);
    assert_same_entry(&r, &e);
}

static void tap_subscribed_round_trips(void **state)
{
    (void)state;
    char buf[MSG_PAYLOAD_DEFAULT];
    for (int i = 0; i < ROUNDS; i++) {
        struct msg_id id;
        random_id(&id);
        double expires = i % 3 == 0 ? 10 : uniform(0.05, 3600);
        double rate = i % 5 == 0 ? 0 : i % 5 == 1 ? 1e7 : uniform(0, 1e7);
        size_t n = msg_encode_tap_subscribed(buf, sizeof buf, expires, rate, &id);
        assert_true(n > 0);
        assert_int_equal(msg_encode_tap_subscribed(buf, n - 1, expires, rate, &id), 0);
        struct msg_reply r = reply_of(buf, n, NULL);
        assert_int_equal(r.op, MSG_REPLY_SUBSCRIBED);
        assert_true(r.tap);
        assert_same_bits(r.expires, expires);
        assert_same_bits(r.tap_rate, rate);
        assert_same_id(&r, &id);
        assert_true(r.hz == 0);
        assert_int_equal(r.every, 0);
    }
    /* the documented reply, and an ordinary subscribed says no tap */
    struct msg_id id = {"9", 1};
    size_t n = msg_encode_tap_subscribed(buf, sizeof buf, 10, 10000, &id);
    buf[n] = '\0';
    assert_string_equal(buf, "{\"op\":\"subscribed\",\"expires\":10,\"tap\":true,\"rate\":10000,"
                             "\"id\":9}");
    struct msg_reply r =
        reply_of(buf, msg_encode_subscribed(buf, sizeof buf, 10, 60, 1, &id), NULL);
    assert_int_equal(r.op, MSG_REPLY_SUBSCRIBED);
    assert_false(r.tap);
    assert_true(r.tap_rate == 0);
}

static void every_encoder_reports_exactly_when_it_does_not_fit(void **state)
{
    (void)state;
    char buf[MSG_PAYLOAD_DEFAULT];
    struct msg_id id = {"\"abc\"", 5};
    for (size_t cap = 0; cap < 120; cap++) {
        size_t n = msg_encode_ack(buf, cap, &id, true, 77);
        assert_true(n == 0 || n <= cap);
        n = msg_encode_error(buf, cap, MSG_ERR_BAD_JSON, "not valid JSON", &id);
        assert_true(n == 0 || n <= cap);
        n = msg_encode_pong(buf, cap, 1.5, &id);
        assert_true(n == 0 || n <= cap);
        n = msg_encode_challenge(buf, cap, "abcd", 4, &id);
        assert_true(n == 0 || n <= cap);
    }
    size_t full = msg_encode_error(buf, sizeof buf, MSG_ERR_BAD_JSON, "x", &id);
    assert_int_equal(msg_encode_error(buf, full - 1, MSG_ERR_BAD_JSON, "x", &id), 0);
    assert_int_equal(msg_encode_error(buf, full, MSG_ERR_BAD_JSON, "x", &id), full);
}

/* Found by the reply fuzzer: out-of-range numbers where a reply has integers were converted
 * to integers (undefined behaviour); they are bad_value now. */
static void out_of_range_integers_in_a_reply_are_bad_value(void **state)
{
    (void)state;
    static const char *const bad[] = {
        "{\"op\":\"state\",\"tick\":5,\"t\":1.5,\"part\":[1e990,1]}",
        "{\"op\":\"state\",\"tick\":5,\"t\":1.5,\"part\":[0,-1]}",
        "{\"op\":\"state\",\"tick\":5,\"t\":1.5,\"part\":[1,1]}",
        "{\"op\":\"state\",\"tick\":1e300,\"t\":1.5,\"part\":[0,1]}",
        "{\"op\":\"state\",\"tick\":-1,\"t\":1.5,\"part\":[0,1]}",
        "{\"op\":\"ack\",\"seq\":4294967296}",
        "{\"op\":\"ack\",\"seq\":0.5}",
        "{\"op\":\"subscribed\",\"expires\":10,\"every\":1e20}",
        ("{\"op\":\"object\",\"name\":\"a\",\"q\":[1,0,0,0],\"target\":[1,0,0,0],"
         "\"updates\":1e30}"),
        /* a tap entry's own settings: auto is a delay's only, and none is negative */
        ("{\"op\":\"tap\",\"kind\":\"set\",\"name\":\"a\",\"q\":[1,0,0,0],\"mode\":\"follow\","
         "\"tau_ms\":\"auto\",\"at\":1,\"arrival\":1,\"source\":\"127.0.0.1:1\"}"),
        ("{\"op\":\"tap\",\"kind\":\"set\",\"name\":\"a\",\"q\":[1,0,0,0],\"mode\":\"follow\","
         "\"delay_ms\":-1,\"at\":1,\"arrival\":1,\"source\":\"127.0.0.1:1\"}"),
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        struct msg_reply r;
        const char *detail;
        assert_int_equal(msg_parse_reply(bad[i], strlen(bad[i]), &r, NULL, &detail),
                         MSG_ERR_BAD_VALUE);
    }
    struct msg_reply r;
    const char *detail;
    static const char edge[] = "{\"op\":\"ack\",\"seq\":4294967295}";
    assert_int_equal(msg_parse_reply(edge, sizeof edge - 1, &r, NULL, &detail), MSG_OK);
    assert_int_equal(r.seq, 4294967295u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(updates_round_trip_with_orientation_within_1e_8_rad),
        cmocka_unit_test(a_requests_numbers_keep_the_sign_of_zero),
        cmocka_unit_test(queries_round_trip),
        cmocka_unit_test(ack_error_pong_subscribed_challenge_round_trip),
        cmocka_unit_test(objects_round_trip_within_1e_8_rad),
        cmocka_unit_test(names_page_to_fit_and_round_trip),
        cmocka_unit_test(names_carry_the_next_cursor),
        cmocka_unit_test(stats_round_trip_with_nested_counters),
        cmocka_unit_test(stats_carry_texts_and_switches),
        cmocka_unit_test(tap_entries_round_trip_bit_exact),
        cmocka_unit_test(tap_entries_with_and_without_their_optional_fields_round_trip),
        cmocka_unit_test(a_negative_zero_in_a_tap_entry_keeps_its_sign),
        cmocka_unit_test(tap_subscribed_round_trips),
        cmocka_unit_test(every_encoder_reports_exactly_when_it_does_not_fit),
        cmocka_unit_test(out_of_range_integers_in_a_reply_are_bad_value),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
