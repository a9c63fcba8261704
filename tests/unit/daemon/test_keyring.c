/* tests/unit/daemon/test_keyring.c: the keys orientd holds (daemon/keyring.h): the replay window
 * (in order, reordered within 64, too old, a duplicate, the counter's end), a right and a wrong
 * tag, roles and the anonymous one, and a reload that keeps what a surviving key has seen and
 * keeps the old keys when the file is bad. */
#include "testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include "keyring.h"

#define SECRET "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f"

static char path[64];

static void write_keys(const char *text)
{
    if (path[0] == '\0') {
        strcpy(path, "/tmp/orient-keyring-XXXXXX");
        int fd = mkstemp(path);
        assert_true(fd >= 0);
        close(fd);
    }
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    assert_int_equal(chmod(path, 0600), 0);
}

static struct log quiet = {LOG_ERROR, NULL};

/* A signed ping from key k (secret SECRET) with counter ctr, in buf; returns its length. */
static size_t signed_ping(char *buf, size_t cap, const char *k, uint64_t ctr)
{
    uint8_t secret[AUTH_SECRET_BYTES];
    assert_true(auth_secret_from_hex(SECRET, 64, secret));
    strcpy(buf, "{\"op\":\"ping\"}");
    size_t n = auth_sign(buf, strlen(buf), cap, k, secret, ctr);
    assert_true(n > 0);
    return n;
}

static enum keyring_result check(struct keyring *t, const char *k, uint64_t ctr, double now)
{
    char buf[256];
    size_t n = signed_ping(buf, sizeof buf, k, ctr);
    return keyring_check(keyring_find(t, k, strlen(k)), ctr, buf, n, now);
}

static void the_window_takes_each_counter_once_within_sixty_four_of_the_largest(void **state)
{
    (void)state;
    struct keyring t;
    write_keys("a " SECRET " read:*\n");
    assert_int_equal(keyring_init(&t, path, NULL, &quiet), 0);
    assert_int_equal(check(&t, "a", 100, 1), KEYRING_OK);
    assert_int_equal(check(&t, "a", 101, 1), KEYRING_OK);       /* in order */
    assert_int_equal(check(&t, "a", 101, 1), KEYRING_REPLAYED); /* a duplicate */
    assert_int_equal(check(&t, "a", 200, 1), KEYRING_OK);       /* a jump */
    assert_int_equal(check(&t, "a", 150, 1), KEYRING_OK);       /* reordered, within 64 */
    assert_int_equal(check(&t, "a", 150, 1), KEYRING_REPLAYED);
    assert_int_equal(check(&t, "a", 200 - 63, 1), KEYRING_OK);       /* the window's last one */
    assert_int_equal(check(&t, "a", 200 - 64, 1), KEYRING_REPLAYED); /* too old */
    assert_int_equal(check(&t, "a", 101, 1), KEYRING_REPLAYED);
    assert_int_equal(check(&t, "a", AUTH_CTR_MAX, 1), KEYRING_OK);       /* the counter's end... */
    assert_int_equal(check(&t, "a", AUTH_CTR_MAX, 1), KEYRING_REPLAYED); /* ...does not wrap */
    assert_int_equal(check(&t, "a", 1, 1), KEYRING_REPLAYED);
    keyring_close(&t);
}

static void a_wrong_tag_an_unknown_key_or_a_flipped_byte_is_bad_and_moves_nothing(void **state)
{
    (void)state;
    struct keyring t;
    write_keys("a " SECRET " read:*\n"
               "b 1111111111111111111111111111111111111111111111111111111111111111 read:*\n");
    assert_int_equal(keyring_init(&t, path, NULL, &quiet), 0);
    char buf[256];
    size_t n = signed_ping(buf, sizeof buf, "b", 5); /* signed with a's secret, named b */
    assert_int_equal(keyring_check(keyring_find(&t, "b", 1), 5, buf, n, 1), KEYRING_BAD);
    assert_int_equal(keyring_find(&t, "b", 1)->top, 0); /* the window did not move */
    n = signed_ping(buf, sizeof buf, "a", 5);
    for (size_t i = 0; i < n; i++) {
        buf[i] ^= 0x20;
        assert_int_not_equal(keyring_check(keyring_find(&t, "a", 1), 5, buf, n, 1), KEYRING_OK);
        buf[i] ^= 0x20;
    }
    assert_int_equal(keyring_check(keyring_find(&t, "a", 1), 5, buf, n, 1), KEYRING_OK);
    assert_int_equal(keyring_check(NULL, 6, buf, n, 1), KEYRING_BAD); /* unknown */
    assert_null(keyring_find(&t, "c", 1));
    keyring_close(&t);
}

static void roles_allow_what_their_globs_say_and_anonymous_what_the_flag_says(void **state)
{
    (void)state;
    struct keyring t;
    write_keys("arm " SECRET " write:arm/* read:*\nops " SECRET " admin\n");
    assert_int_equal(keyring_init(&t, path, "read:public/*", &quiet), 0);
    const struct keyring_role *arm = &keyring_find(&t, "arm", 3)->role;
    assert_true(keyring_may_write(arm, "arm/wrist", 9));
    assert_false(keyring_may_write(arm, "leg/knee", 8));
    assert_true(keyring_may_read(arm, "leg/knee", 8));
    assert_false(keyring_is_admin(arm));
    struct msg_glob g[KEYFILE_PERMS_MAX];
    assert_int_equal(keyring_read_globs(arm, g), 0); /* reads everything: no restriction */
    const struct keyring_role *ops = &keyring_find(&t, "ops", 3)->role;
    assert_true(keyring_is_admin(ops));
    assert_false(keyring_reads_anything(ops));
    assert_false(keyring_may_read(ops, "x", 1));
    const struct keyring_role *anon = keyring_anonymous(&t);
    assert_true(keyring_may_read(anon, "public/sun", 10));
    assert_false(keyring_may_read(anon, "arm/wrist", 9));
    assert_false(keyring_may_write(anon, "public/sun", 10));
    assert_int_equal(keyring_read_globs(anon, g), 1);
    assert_string_equal(g[0].text, "public/*");
    keyring_close(&t);
    /* Without --keys: everyone may do everything. */
    assert_int_equal(keyring_init(&t, NULL, NULL, &quiet), 0);
    assert_false(t.enabled);
    anon = keyring_anonymous(&t);
    assert_true(keyring_may_write(anon, "anything", 8) && keyring_is_admin(anon));
    assert_int_equal(keyring_read_globs(anon, g), 0);
    keyring_close(&t);
}

static void a_reload_keeps_a_surviving_keys_window_and_a_bad_file_changes_nothing(void **state)
{
    (void)state;
    struct keyring t;
    write_keys("a " SECRET " read:*\nb " SECRET " read:*\n");
    assert_int_equal(keyring_init(&t, path, NULL, &quiet), 0);
    assert_int_equal(check(&t, "a", 1000, 1), KEYRING_OK);
    write_keys("a " SECRET " write:*\nc " SECRET " read:*\n"); /* b goes, c comes */
    assert_int_equal(keyring_reload(&t, path, &quiet), 0);
    assert_null(keyring_find(&t, "b", 1));
    assert_non_null(keyring_find(&t, "c", 1));
    assert_int_equal(check(&t, "a", 1000, 2), KEYRING_REPLAYED); /* its window survived */
    assert_true(keyring_may_write(&keyring_find(&t, "a", 1)->role, "x", 1)); /* new role */
    write_keys("a " SECRET " read:*\nbroken line\n");
    assert_int_not_equal(keyring_reload(&t, path, &quiet), 0);
    assert_non_null(keyring_find(&t, "c", 1)); /* the old keys stay in force */
    assert_int_equal(check(&t, "c", 1, 3), KEYRING_OK);
    keyring_close(&t);
}

static void a_bad_file_or_anonymous_flag_fails_init(void **state)
{
    (void)state;
    struct keyring t;
    write_keys("a nothex read:*\n");
    assert_int_not_equal(keyring_init(&t, path, NULL, &quiet), 0);
    keyring_close(&t);
    write_keys("a " SECRET " read:*\n");
    assert_int_not_equal(keyring_init(&t, path, "read", &quiet), 0);
    keyring_close(&t);
    assert_int_equal(chmod(path, 0644), 0);
    assert_int_not_equal(keyring_init(&t, path, NULL, &quiet), 0);
    keyring_close(&t);
    unlink(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_window_takes_each_counter_once_within_sixty_four_of_the_largest),
        cmocka_unit_test(a_wrong_tag_an_unknown_key_or_a_flipped_byte_is_bad_and_moves_nothing),
        cmocka_unit_test(roles_allow_what_their_globs_say_and_anonymous_what_the_flag_says),
        cmocka_unit_test(a_reload_keeps_a_surviving_keys_window_and_a_bad_file_changes_nothing),
        cmocka_unit_test(a_bad_file_or_anonymous_flag_fails_init),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
