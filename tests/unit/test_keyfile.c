/* tests/unit/test_keyfile.c: key files and permissions (proto/keyfile.h): every malformed line
 * refused with its file and line, comments and blank lines, duplicate names, a file others may
 * read or write refused, the permission syntax of --anonymous, and keygen's lines read back. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "keyfile.h"

#define SECRET "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f"

/* Writes text to a fresh file of the given mode; returns its path (static storage). */
static const char *write_keys(const char *text, mode_t mode)
{
    static char path[64];
    snprintf(path, sizeof path, "/tmp/orient-test-keys-XXXXXX");
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    assert_int_equal(write(fd, text, strlen(text)), (ssize_t)strlen(text));
    assert_int_equal(fchmod(fd, mode), 0);
    close(fd);
    return path;
}

/* Loads text; returns 0 or -1 and leaves the error in err. */
static int load(const char *text, mode_t mode, struct keyfile_entry **e, size_t *n, char *err)
{
    const char *path = write_keys(text, mode);
    int rc = keyfile_load(path, e, n, err, KEYFILE_ERR_MAX);
    unlink(path);
    return rc;
}

static void a_good_file_gives_every_key_with_its_permissions(void **state)
{
    (void)state;
    struct keyfile_entry *e;
    size_t n;
    char err[KEYFILE_ERR_MAX];
    const char *text = "# the cell's keys\n"
                       "\n"
                       "arm-controller " SECRET " write:arm/* read:*   # the arm's own\n"
                       "   \t\n"
                       "viewer\t" SECRET "\tread:public/*\n"
                       "ops " SECRET " admin read:*";
    assert_int_equal(load(text, 0600, &e, &n, err), 0);
    assert_int_equal(n, 3);
    assert_string_equal(e[0].name, "arm-controller");
    assert_int_equal(e[0].secret[31], 0x1f);
    assert_int_equal(e[0].perms.n, 2);
    assert_int_equal(e[0].perms.p[0].kind, KEYFILE_WRITE);
    assert_string_equal(e[0].perms.p[0].glob, "arm/*");
    assert_int_equal(e[0].perms.p[1].kind, KEYFILE_READ);
    assert_string_equal(e[1].perms.p[0].glob, "public/*");
    assert_int_equal(e[2].perms.p[0].kind, KEYFILE_ADMIN); /* a last line without a newline */
    keyfile_free(e, n);
    keyfile_free(NULL, 0);
}

static void every_malformed_line_is_refused_naming_the_file_and_the_line(void **state)
{
    (void)state;
    static const struct {
        const char *line, *why;
    } cases[] = {
        {"bad/name " SECRET " read:*", "name"},
        {"0123456789012345678901234567890xy " SECRET " read:*", "name"},
        {"k 0001020304 read:*", "64 hex"},
        {"k " SECRET "00 read:*", "64 hex"},
        {"k 000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1eZZ read:*", "64 hex"},
        {"k " SECRET, "at least one permission"},
        {"k " SECRET " reed:*", "read:GLOB, write:GLOB or admin"},
        {"k " SECRET " read:", "read:GLOB, write:GLOB or admin"},
        {"k " SECRET " admins", "read:GLOB, write:GLOB or admin"},
        {"k " SECRET " read:a\xc3\xa9", "printable ASCII"},
        {"k " SECRET " read:?????????????????????????????????????????????????????????????????",
         "64 single-byte elements"},
        {"k " SECRET " read:a read:b read:c read:d read:e read:f read:g read:h read:i read:j "
         "read:k read:l read:m read:n read:o read:p read:q",
         "more than 16"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char text[4096], err[KEYFILE_ERR_MAX];
        snprintf(text, sizeof text, "# comment\nok " SECRET " read:*\n%s\n", cases[i].line);
        struct keyfile_entry *e = NULL;
        size_t n = 0;
        assert_int_equal(load(text, 0600, &e, &n, err), -1);
        assert_null(e);
        if (strstr(err, ":3: ") == NULL || strstr(err, cases[i].why) == NULL)
            fail_msg("case %zu: \"%s\"", i, err);
        assert_non_null(strstr(err, "/tmp/orient-test-keys-"));
    }
}

static void a_duplicate_name_is_refused(void **state)
{
    (void)state;
    struct keyfile_entry *e;
    size_t n;
    char err[KEYFILE_ERR_MAX];
    assert_int_equal(
        load("a " SECRET " read:*\nb " SECRET " read:*\na " SECRET " admin\n", 0600, &e, &n, err),
        -1);
    assert_non_null(strstr(err, ":3: a duplicate name"));
}

static void a_file_others_may_read_or_write_is_refused(void **state)
{
    (void)state;
    static const mode_t modes[] = {0644, 0640, 0620, 0602, 0606};
    for (size_t i = 0; i < sizeof modes / sizeof modes[0]; i++) {
        struct keyfile_entry *e;
        size_t n;
        char err[KEYFILE_ERR_MAX];
        assert_int_equal(load("a " SECRET " read:*\n", modes[i], &e, &n, err), -1);
        assert_non_null(strstr(err, "readable or writable by group or others"));
    }
    struct keyfile_entry *e;
    size_t n;
    char err[KEYFILE_ERR_MAX];
    assert_int_equal(load("a " SECRET " read:*\n", 0400, &e, &n, err), 0); /* read-only: fine */
    keyfile_free(e, n);
    assert_int_equal(keyfile_load("/nonexistent/keys", &e, &n, err, sizeof err), -1);
    assert_non_null(strstr(err, "/nonexistent/keys: "));
}

static void anonymous_permissions_are_a_list_of_the_same_kind(void **state)
{
    (void)state;
    struct keyfile_perms p = {0};
    char err[KEYFILE_ERR_MAX];
    assert_true(keyfile_parse_perms("read:public/*, write:scratch/* admin", &p, err, sizeof err));
    assert_int_equal(p.n, 3);
    assert_int_equal(p.p[2].kind, KEYFILE_ADMIN);
    assert_true(keyfile_parse_perms("", &p, err, sizeof err)); /* nothing more */
    assert_int_equal(p.n, 3);
    assert_false(keyfile_parse_perms("read:ok write", &p, err, sizeof err));
    assert_non_null(strstr(err, "\"write\""));
}

static void keygen_lines_read_back_with_a_fresh_secret_each(void **state)
{
    (void)state;
    char a[KEYFILE_LINE_MAX], b[KEYFILE_LINE_MAX];
    assert_true(keyfile_generate(a, sizeof a, "arm", "write:arm/* read:*") > 0);
    assert_true(keyfile_generate(b, sizeof b, "arm", "write:arm/* read:*") > 0);
    assert_string_not_equal(a, b); /* 2^-256 to fail */
    char text[2 * KEYFILE_LINE_MAX + 8], err[KEYFILE_ERR_MAX];
    snprintf(text, sizeof text, "%s\n", a);
    struct keyfile_entry *e;
    size_t n;
    assert_int_equal(load(text, 0600, &e, &n, err), 0);
    assert_int_equal(n, 1);
    assert_string_equal(e[0].name, "arm");
    assert_int_equal(e[0].perms.n, 2);
    keyfile_free(e, n);
    assert_int_equal(keyfile_generate(a, sizeof a, "bad name", "read:*"), 0);
    assert_int_equal(keyfile_generate(a, sizeof a, "arm", "read"), 0);
    assert_int_equal(keyfile_generate(a, sizeof a, "arm", ""), 0);
    assert_int_equal(keyfile_generate(a, 20, "arm", "read:*"), 0); /* no room */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_good_file_gives_every_key_with_its_permissions),
        cmocka_unit_test(every_malformed_line_is_refused_naming_the_file_and_the_line),
        cmocka_unit_test(a_duplicate_name_is_refused),
        cmocka_unit_test(a_file_others_may_read_or_write_is_refused),
        cmocka_unit_test(anonymous_permissions_are_a_list_of_the_same_kind),
        cmocka_unit_test(keygen_lines_read_back_with_a_fresh_secret_each),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
