/* tests/unit/daemon/test_snapshot.c: the state file's format (daemon/snapshot.h): objects come
 * back bit for bit, in order; every truncation and every single flipped bit of a snapshot is
 * refused (and never half-read); an empty file, another file and a newer version are named as
 * such; a file whose hash matches but whose records do not parse gives nothing. */
#include "testutil.h"

#include <stdlib.h>

#include "snapshot.h"

struct seen {
    size_t n;
    struct snapshot_object o[64];
    char names[64][2][MSG_NAME_MAX + 1];
};

static bool keep(void *ctx, const struct snapshot_object *o)
{
    struct seen *s = ctx;
    assert_true(s->n < 64);
    s->o[s->n] = *o;
    memcpy(s->names[s->n][0], o->name, o->name_len);
    s->names[s->n][0][o->name_len] = '\0';
    if (o->parent != NULL) {
        memcpy(s->names[s->n][1], o->parent, o->parent_len);
        s->names[s->n][1][o->parent_len] = '\0';
    }
    s->n++;
    return true;
}

static bool same_bits(double a, double b)
{
    return memcmp(&a, &b, sizeof a) == 0;
}

/* A snapshot of n objects with awkward values: signed zeros, subnormals, huge positions. */
static size_t build(struct snapshot_writer *w, struct rng *g, size_t n, struct snapshot_object *o,
                    char names[][MSG_NAME_MAX + 1])
{
    snapshot_begin(w, 1797330000123456789ull);
    for (size_t i = 0; i < n; i++) {
        snprintf(names[i], MSG_NAME_MAX + 1, "obj/%03zu", i);
        o[i] = (struct snapshot_object){
            .name = names[i],
            .name_len = strlen(names[i]),
            .parent = i > 0 && i % 3 ? names[i - 1] : NULL,
            .parent_len = i > 0 && i % 3 ? strlen(names[i - 1]) : 0,
            .mode = (enum msg_mode)(1 + i % 3),
            .has_p = i % 2,
            .updates = rng_next(g),
            .age = i * 0.25,
            .shown = rng_quat(g),
            .target = rng_quat(g),
            .shown_p = {-0.0, 5e-324, 1e300 * rng_unit(g)},
            .target_p = {rng_unit(g), -rng_unit(g), 0},
        };
        assert_true(snapshot_add(w, &o[i]));
    }
    return snapshot_end(w);
}

static void objects_come_back_bit_for_bit_in_order(void **state)
{
    (void)state;
    struct rng g = {42};
    struct snapshot_writer w;
    snapshot_writer_init(&w);
    struct snapshot_object in[40];
    char names[40][MSG_NAME_MAX + 1];
    size_t len = build(&w, &g, 40, in, names);
    assert_true(len > SNAPSHOT_HEADER + SNAPSHOT_TRAILER);
    struct seen s = {0};
    uint32_t version, bad;
    uint64_t written;
    assert_int_equal(snapshot_read(w.buf, len, keep, &s, &version, &written, &bad), SNAPSHOT_OK);
    assert_int_equal(version, SNAPSHOT_VERSION);
    assert_true(written == 1797330000123456789ull);
    assert_int_equal(s.n, 40);
    for (size_t i = 0; i < 40; i++) {
        const struct snapshot_object *a = &in[i], *b = &s.o[i];
        assert_string_equal(s.names[i][0], names[i]);
        assert_int_equal(b->parent != NULL, a->parent != NULL);
        if (a->parent != NULL)
            assert_memory_equal(s.names[i][1], a->parent, a->parent_len);
        assert_int_equal(b->mode, a->mode);
        assert_int_equal(b->has_p, a->has_p);
        assert_true(b->updates == a->updates && same_bits(b->age, a->age));
        const double *x = &a->shown.w, *y = &b->shown.w;
        for (int k = 0; k < 4; k++)
            assert_true(same_bits(x[k], y[k]));
        x = &a->target.w, y = &b->target.w;
        for (int k = 0; k < 4; k++)
            assert_true(same_bits(x[k], y[k]));
        x = &a->shown_p.x, y = &b->shown_p.x;
        for (int k = 0; k < 3; k++)
            assert_true(same_bits(x[k], y[k]));
        x = &a->target_p.x, y = &b->target_p.x;
        for (int k = 0; k < 3; k++)
            assert_true(same_bits(x[k], y[k]));
    }
    snapshot_writer_free(&w);
}

static void every_truncation_and_every_flipped_bit_is_refused_and_reads_nothing(void **state)
{
    (void)state;
    struct rng g = {7};
    struct snapshot_writer w;
    snapshot_writer_init(&w);
    struct snapshot_object in[5];
    char names[5][MSG_NAME_MAX + 1];
    size_t len = build(&w, &g, 5, in, names);
    unsigned char *copy = malloc(len);
    assert_non_null(copy);
    uint32_t version, bad;
    uint64_t written;
    for (size_t n = 0; n < len; n++) { /* exact-size copies: nothing readable past the end */
        unsigned char *cut = malloc(n ? n : 1);
        assert_non_null(cut);
        memcpy(cut, w.buf, n);
        struct seen s = {0};
        enum snapshot_error e = snapshot_read(cut, n, keep, &s, &version, &written, &bad);
        assert_int_equal(e, n == 0  ? SNAPSHOT_EMPTY
                            : n < 8 ? SNAPSHOT_NOT_STATE
                                    : SNAPSHOT_DAMAGED);
        assert_int_equal(s.n, 0);
        free(cut);
    }
    for (size_t i = 0; i < len; i++) {
        for (int b = 0; b < 8; b++) {
            memcpy(copy, w.buf, len);
            copy[i] ^= (unsigned char)(1u << b);
            struct seen s = {0};
            enum snapshot_error e = snapshot_read(copy, len, keep, &s, &version, &written, &bad);
            assert_int_not_equal(e, SNAPSHOT_OK);
            assert_int_equal(s.n, 0);
            if (i < 8) /* the magic */
                assert_int_equal(e, SNAPSHOT_NOT_STATE);
            else if (i >= 12) /* past the version: the hash catches it */
                assert_int_equal(e, SNAPSHOT_DAMAGED);
        }
    }
    free(copy);
    snapshot_writer_free(&w);
}

static void other_files_and_newer_versions_are_named(void **state)
{
    (void)state;
    uint32_t version = 0, bad;
    uint64_t written;
    struct seen s = {0};
    static const unsigned char text[] = "{\"objects\":[]}\n";
    assert_int_equal(snapshot_read(text, sizeof text - 1, keep, &s, &version, &written, &bad),
                     SNAPSHOT_NOT_STATE);
    struct snapshot_writer w;
    snapshot_writer_init(&w);
    snapshot_begin(&w, 0);
    size_t len = snapshot_end(&w);
    w.buf[8] = SNAPSHOT_VERSION + 1; /* a newer format: not read, whatever follows */
    assert_int_equal(snapshot_read(w.buf, len, keep, &s, &version, &written, &bad),
                     SNAPSHOT_FUTURE);
    assert_int_equal(version, SNAPSHOT_VERSION + 1);
    w.buf[8] = SNAPSHOT_VERSION;
    assert_int_equal(snapshot_read(w.buf, len, keep, &s, &version, &written, &bad), SNAPSHOT_OK);
    assert_int_equal(s.n, 0); /* an empty store */
    for (int e = SNAPSHOT_OK; e <= SNAPSHOT_MALFORMED; e++)
        assert_true(strlen(snapshot_error_text((enum snapshot_error)e)) > 0);
    snapshot_writer_free(&w);
}

/* A record that does not parse, under a hash that matches (a writer's bug, not a disk's): the
 * whole file is refused, naming the record, and nothing of it is read. */
/* Rewrites the version field and the hash after it, as an orientd of that version would have. */
static void as_version(struct snapshot_writer *w, size_t len, uint32_t version)
{
    for (int i = 0; i < 4; i++)
        w->buf[8 + i] = (unsigned char)(version >> (8 * i));
    crypto_generichash(w->buf + len - SNAPSHOT_HASH_BYTES, SNAPSHOT_HASH_BYTES, w->buf,
                       len - SNAPSHOT_HASH_BYTES, NULL, 0);
}

/* Version 2: an object's own tau and delay come back exactly (a number, or auto), one without
 * them has none; a file of version 1 (records without settings) still reads; a settings record
 * in a version-1 file, or one that gives no setting, an unknown kind or a value out of range,
 * is malformed. */
static void own_smoothing_settings_come_back_and_version_1_still_reads(void **state)
{
    (void)state;
    struct rng g = {12};
    struct snapshot_writer w;
    snapshot_writer_init(&w);
    snapshot_begin(&w, 0);
    struct snapshot_object o = {.name = "cam",
                                .name_len = 3,
                                .mode = MSG_MODE_FOLLOW,
                                .shown = rng_quat(&g),
                                .target = rng_quat(&g)};
    assert_true(snapshot_add(&w, &o)); /* none of its own */
    o.own = (struct msg_smoothing){MSG_SETTING_VALUE, MSG_SETTING_AUTO, 333.25, 0};
    assert_true(snapshot_add(&w, &o));
    o.own = (struct msg_smoothing){MSG_SETTING_KEEP, MSG_SETTING_VALUE, 0, 60000};
    assert_true(snapshot_add(&w, &o));
    size_t len = snapshot_end(&w);
    uint32_t version, bad;
    uint64_t written;
    struct seen s = {0};
    assert_int_equal(snapshot_read(w.buf, len, keep, &s, &version, &written, &bad), SNAPSHOT_OK);
    assert_int_equal(version, 2);
    assert_int_equal(s.n, 3);
    assert_true(s.o[0].own.tau == MSG_SETTING_KEEP && s.o[0].own.delay == MSG_SETTING_KEEP);
    assert_true(s.o[1].own.tau == MSG_SETTING_VALUE && s.o[1].own.tau_ms == 333.25);
    assert_int_equal(s.o[1].own.delay, MSG_SETTING_AUTO);
    assert_true(s.o[2].own.tau == MSG_SETTING_KEEP && s.o[2].own.delay == MSG_SETTING_VALUE);
    assert_true(s.o[2].own.delay_ms == 60000);
    /* the same bytes claimed by version 1: its second record is of a kind it did not have */
    as_version(&w, len, 1);
    assert_int_equal(snapshot_read(w.buf, len, keep, &s, &version, &written, &bad),
                     SNAPSHOT_MALFORMED);
    assert_int_equal(bad, 2);
    snapshot_writer_free(&w);
    /* a version-1 file of plain records reads */
    snapshot_writer_init(&w);
    snapshot_begin(&w, 0);
    o.own = (struct msg_smoothing){MSG_SETTING_KEEP, MSG_SETTING_KEEP, 0, 0};
    assert_true(snapshot_add(&w, &o));
    len = snapshot_end(&w);
    as_version(&w, len, 1);
    s.n = 0;
    assert_int_equal(snapshot_read(w.buf, len, keep, &s, &version, &written, &bad), SNAPSHOT_OK);
    assert_true(version == 1 && s.n == 1);
    snapshot_writer_free(&w);
    /* settings out of range, of a kind a setting cannot have, or none at all */
    static const struct msg_smoothing wrong[] = {
        {MSG_SETTING_VALUE, MSG_SETTING_KEEP, MSG_TAU_MS_MAX * 2.0, 0},
        {MSG_SETTING_KEEP, MSG_SETTING_VALUE, 0, -1},
        {MSG_SETTING_AUTO, MSG_SETTING_KEEP, 0, 0},
        {MSG_SETTING_DAEMON, MSG_SETTING_KEEP, 0, 0},
    };
    for (size_t i = 0; i < sizeof wrong / sizeof wrong[0]; i++) {
        snapshot_writer_init(&w);
        snapshot_begin(&w, 0);
        o.own = wrong[i];
        assert_true(snapshot_add(&w, &o));
        len = snapshot_end(&w);
        s.n = 0;
        assert_int_equal(snapshot_read(w.buf, len, keep, &s, &version, &written, &bad),
                         SNAPSHOT_MALFORMED);
        assert_int_equal(s.n, 0);
        snapshot_writer_free(&w);
    }
}

static void a_bad_record_under_a_good_hash_reads_nothing(void **state)
{
    (void)state;
    struct rng g = {9};
    struct snapshot_writer w;
    snapshot_writer_init(&w);
    snapshot_begin(&w, 0);
    struct snapshot_object o = {.name = "good",
                                .name_len = 4,
                                .mode = MSG_MODE_SNAP,
                                .shown = rng_quat(&g),
                                .target = rng_quat(&g)};
    for (int i = 0; i < 3; i++)
        assert_true(snapshot_add(&w, &o));
    o.name = "bad name"; /* not a valid name: the reader must refuse it */
    o.name_len = 8;
    assert_true(snapshot_add(&w, &o));
    size_t len = snapshot_end(&w);
    uint32_t version, bad;
    uint64_t written;
    struct seen s = {0};
    assert_int_equal(snapshot_read(w.buf, len, keep, &s, &version, &written, &bad),
                     SNAPSHOT_MALFORMED);
    assert_int_equal(bad, 4);
    assert_int_equal(s.n, 0);
    snapshot_writer_free(&w);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(objects_come_back_bit_for_bit_in_order),
        cmocka_unit_test(every_truncation_and_every_flipped_bit_is_refused_and_reads_nothing),
        cmocka_unit_test(other_files_and_newer_versions_are_named),
        cmocka_unit_test(own_smoothing_settings_come_back_and_version_1_still_reads),
        cmocka_unit_test(a_bad_record_under_a_good_hash_reads_nothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
