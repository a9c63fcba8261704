/* tests/unit/test_msg_frame.c: the state-frame writer. Every part within the payload size and
 * complete JSON on its own, the part count right in every part, every object and removed name
 * exactly once and in order, components within 1e-9; on seeded random frames. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "msg.h"

#define MAX_OBJECTS 3000
#define MAX_PARTS   2000

static uint64_t rng_state = 0xD1B54A32D192ED03ull;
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

struct expect {
    char names[MAX_OBJECTS][MSG_NAME_MAX + 1];
    size_t lens[MAX_OBJECTS];
    quat qs[MAX_OBJECTS];
    size_t n_objects, n_removed;
    char removed[MAX_OBJECTS][MSG_NAME_MAX + 1];
    /* what the parser saw */
    size_t seen_objects, seen_removed;
    bool mismatch;
};

static void on_object(void *ctx, const struct msg_frame_entry *fe)
{
    const char *name = fe->name;
    size_t len = fe->name_len;
    quat q = fe->q;
    struct expect *e = ctx;
    size_t i = e->seen_objects++;
    if (i >= e->n_objects || len != e->lens[i] || memcmp(name, e->names[i], len) != 0 ||
        fabs(q.w - e->qs[i].w) > 1e-9 || fabs(q.x - e->qs[i].x) > 1e-9 ||
        fabs(q.y - e->qs[i].y) > 1e-9 || fabs(q.z - e->qs[i].z) > 1e-9)
        e->mismatch = true;
}

static void on_removed(void *ctx, const char *name, size_t len)
{
    struct expect *e = ctx;
    size_t i = e->seen_removed++;
    if (i >= e->n_removed || strlen(e->removed[i]) != len || memcmp(name, e->removed[i], len))
        e->mismatch = true;
}

static void random_name(char *dst, size_t *len)
{
    static const char set[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.:/-";
    size_t n = 1 + next_u64() % MSG_NAME_MAX;
    for (size_t i = 0; i < n; i++)
        dst[i] = set[next_u64() % (sizeof set - 1)];
    dst[n] = '\0';
    *len = n;
}

static quat random_unit(void)
{
    quat q = {uniform(-1, 1), uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
    quat out;
    if (!quat_normalize(q, &out))
        return quat_identity();
    return out;
}

/* Writes a frame of the expected content, checks every part; returns the part count. */
static size_t write_and_check(struct expect *e, char *arena, size_t payload, uint64_t tick,
                              double t, bool full)
{
    size_t part_len[MAX_PARTS];
    struct msg_frame_writer w;
    msg_frame_begin(&w, arena, payload, MAX_PARTS, part_len, tick, t, full);
    for (size_t i = 0; i < e->n_objects; i++) {
        bool added = msg_frame_add_object(&w, e->names[i], e->lens[i], e->qs[i]);
        if (!added)
            print_error("object %zu of %zu (name %zu bytes) refused: payload %zu, part %zu, "
                        "len %zu\n",
                        i, e->n_objects, e->lens[i], payload, w.nparts, w.len);
        assert_true(added);
    }
    for (size_t i = 0; i < e->n_removed; i++)
        assert_true(msg_frame_add_removed(&w, e->removed[i], strlen(e->removed[i])));
    size_t n = msg_frame_end(&w);
    assert_true(n >= 1);
    e->seen_objects = e->seen_removed = 0;
    e->mismatch = false;
    struct msg_reply_handlers h = {.ctx = e, .object = on_object, .removed = on_removed};
    for (size_t i = 0; i < n; i++) {
        assert_true(part_len[i] <= payload);
        /* each part is complete JSON on its own, read from an exact-size copy */
        char *copy = malloc(part_len[i]);
        assert_non_null(copy);
        memcpy(copy, arena + i * payload, part_len[i]);
        const char *end;
        cJSON *root = cJSON_ParseWithLengthOpts(copy, part_len[i], &end, false);
        assert_non_null(root);
        assert_true(end == copy + part_len[i]);
        cJSON_Delete(root);
        struct msg_reply r;
        const char *detail;
        assert_int_equal(msg_parse_reply(copy, part_len[i], &r, &h, &detail), MSG_OK);
        free(copy);
        assert_int_equal(r.op, MSG_REPLY_STATE);
        assert_int_equal(r.part, i);
        assert_int_equal(r.parts, n);
        assert_true(r.tick == tick);
        assert_true(fabs(r.t - t) <= 5e-7);
        assert_true(r.full == full);
        /* no part but the first is empty */
        assert_true(i == 0 || r.n_objects + r.n_removed > 0);
    }
    assert_false(e->mismatch);
    assert_int_equal(e->seen_objects, e->n_objects);
    assert_int_equal(e->seen_removed, e->n_removed);
    return n;
}

static void random_frames_fit_the_payload_and_parse_part_by_part(void **state)
{
    (void)state;
    struct expect *e = calloc(1, sizeof *e);
    char *arena = malloc((size_t)MAX_PARTS * 1500);
    assert_non_null(e);
    assert_non_null(arena);
    for (int round = 0; round < 60; round++) {
        size_t payload = MSG_PAYLOAD_MIN + next_u64() % (1500 - MSG_PAYLOAD_MIN + 1);
        e->n_objects = next_u64() % (round < 30 ? 40 : MAX_OBJECTS);
        e->n_removed = next_u64() % 5 == 0 ? next_u64() % 200 : 0;
        for (size_t i = 0; i < e->n_objects; i++) {
            random_name(e->names[i], &e->lens[i]);
            e->qs[i] = random_unit();
        }
        for (size_t i = 0; i < e->n_removed; i++) {
            size_t l;
            random_name(e->removed[i], &l);
        }
        /* ticks stay below 2^53, exact in a double (and in JavaScript) */
        uint64_t tick = next_u64() >> (11 + next_u64() % 53);
        double t = uniform(0, 1e6);
        write_and_check(e, arena, payload, tick, t, round & 1);
    }
    free(arena);
    free(e);
}

static void an_empty_frame_is_one_part_with_empty_arrays(void **state)
{
    (void)state;
    char arena[MSG_PAYLOAD_DEFAULT];
    size_t len[1];
    struct msg_frame_writer w;
    msg_frame_begin(&w, arena, sizeof arena, 1, len, 7, 0.5, false);
    assert_int_equal(msg_frame_end(&w), 1);
    static const char want[] = "{\"op\":\"state\",\"tick\":7,\"t\":0.5,\"full\":false,"
                               "\"part\":[0,1],\"objects\":[],\"removed\":[]}";
    assert_int_equal(len[0], sizeof want - 1);
    assert_memory_equal(arena, want, sizeof want - 1);
}

static void a_frame_with_objects_and_removed_reads_as_documented(void **state)
{
    (void)state;
    char arena[MSG_PAYLOAD_DEFAULT];
    size_t len[1];
    struct msg_frame_writer w;
    msg_frame_begin(&w, arena, sizeof arena, 1, len, 42, 12.25, true);
    assert_true(msg_frame_add_object(&w, "arm/wrist", 9, (quat){1, 0, 0, 0}));
    assert_true(msg_frame_add_object(&w, "b", 1, (quat){0.5, -0.5, 0.5, -0.5}));
    assert_true(msg_frame_add_removed(&w, "gone", 4));
    assert_true(msg_frame_add_removed(&w, "old", 3));
    /* objects after removed are refused: the arrays are written in order */
    assert_false(msg_frame_add_object(&w, "c", 1, (quat){1, 0, 0, 0}));
    assert_int_equal(msg_frame_end(&w), 1);
    static const char want[] =
        "{\"op\":\"state\",\"tick\":42,\"t\":12.25,\"full\":true,\"part\":[0,1],\"objects\":["
        "{\"name\":\"arm/wrist\",\"q\":[1,0,0,0]},{\"name\":\"b\",\"q\":[0.5,-0.5,0.5,-0.5]}],"
        "\"removed\":[\"gone\",\"old\"]}";
    assert_int_equal(len[0], sizeof want - 1);
    assert_memory_equal(arena, want, sizeof want - 1);
}

static void a_full_arena_refuses_more_and_keeps_the_frame_valid(void **state)
{
    (void)state;
    enum { PAYLOAD = MSG_PAYLOAD_MIN, PARTS = 3 };
    static char arena[PARTS * PAYLOAD];
    size_t len[PARTS];
    struct msg_frame_writer w;
    msg_frame_begin(&w, arena, PAYLOAD, PARTS, len, 1, 1, true);
    size_t added = 0;
    while (msg_frame_add_object(&w, "some/object/name", 16, (quat){0.1, 0.2, 0.3, 0.9}))
        added++;
    assert_true(added > 3);
    assert_false(msg_frame_add_removed(&w, "x", 1));
    assert_int_equal(msg_frame_end(&w), PARTS);
    size_t seen = 0;
    for (size_t i = 0; i < PARTS; i++) {
        struct msg_reply r;
        const char *d;
        assert_true(len[i] <= PAYLOAD);
        assert_int_equal(msg_parse_reply(arena + i * PAYLOAD, len[i], &r, NULL, &d), MSG_OK);
        assert_int_equal(r.parts, PARTS);
        seen += r.n_objects;
    }
    assert_int_equal(seen, added);
}

/* More than 65,535 parts (a full frame of about a million objects): every part counts them all,
 * and the first and the last read back. */
static void a_frame_of_more_than_65535_parts_is_whole(void **state)
{
    (void)state;
    enum { PARTS = 70000 };
    char *arena = malloc((size_t)PARTS * MSG_PAYLOAD_MIN);
    size_t *len = malloc(PARTS * sizeof *len);
    assert_true(arena != NULL && len != NULL);
    struct msg_frame_writer w;
    msg_frame_begin(&w, arena, MSG_PAYLOAD_MIN, PARTS, len, 7, 1.5, true);
    size_t added = 0;
    char name[32];
    for (;; added++) {
        int n = snprintf(name, sizeof name, "o/%07zu", added);
        if (!msg_frame_add_object(&w, name, (size_t)n, (quat){0.5, 0.5, 0.5, 0.5}))
            break;
    }
    assert_int_equal(msg_frame_end(&w), PARTS);
    assert_true(added > 65535 * 10);
    for (size_t i = 0; i < PARTS; i += PARTS - 1) {
        struct msg_reply r;
        const char *d;
        assert_true(len[i] <= MSG_PAYLOAD_MIN);
        assert_int_equal(msg_parse_reply(arena + i * MSG_PAYLOAD_MIN, len[i], &r, NULL, &d),
                         MSG_OK);
        assert_true(r.part == i && r.parts == PARTS);
    }
    free(arena);
    free(len);
}

static void parts_use_the_payload_well(void **state)
{
    (void)state;
    /* 1000 entries of a 20-byte name in 1200-byte parts: every part but the last is at least
     * 90% full, so a frame needs few datagrams */
    enum { N = 1000, PARTS = 200 };
    char *arena = malloc((size_t)PARTS * MSG_PAYLOAD_DEFAULT);
    size_t len[PARTS];
    assert_non_null(arena);
    struct msg_frame_writer w;
    msg_frame_begin(&w, arena, MSG_PAYLOAD_DEFAULT, PARTS, len, 123456, 1234.5678, false);
    for (int i = 0; i < N; i++) {
        char name[32];
        int n = snprintf(name, sizeof name, "robot/arm-%04d/joint-3", i);
        assert_true(msg_frame_add_object(&w, name, (size_t)n, random_unit()));
    }
    size_t parts = msg_frame_end(&w);
    for (size_t i = 0; i + 1 < parts; i++)
        assert_true(len[i] >= MSG_PAYLOAD_DEFAULT * 9 / 10);
    free(arena);
}

static void invalid_arguments_give_no_frame(void **state)
{
    (void)state;
    char arena[100];
    size_t len[1];
    struct msg_frame_writer w;
    msg_frame_begin(&w, arena, sizeof arena, 1, len, 1, 1, true); /* below MSG_PAYLOAD_MIN */
    assert_false(msg_frame_add_object(&w, "a", 1, quat_identity()));
    assert_int_equal(msg_frame_end(&w), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(random_frames_fit_the_payload_and_parse_part_by_part),
        cmocka_unit_test(an_empty_frame_is_one_part_with_empty_arrays),
        cmocka_unit_test(a_frame_with_objects_and_removed_reads_as_documented),
        cmocka_unit_test(a_full_arena_refuses_more_and_keeps_the_frame_valid),
        cmocka_unit_test(parts_use_the_payload_well),
        cmocka_unit_test(a_frame_of_more_than_65535_parts_is_whole),
        cmocka_unit_test(invalid_arguments_give_no_frame),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
