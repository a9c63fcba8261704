/* tests/unit/test_auth.c: the tags of authenticated requests (proto/auth.h): the worked example
 * of docs/PROTOCOL.md, 200 requests whose tags Python's hashlib.blake2b computed
 * (tests/data/gen_auth_vectors.py), where the tag must stand, and signing. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "auth.h"

#ifndef AUTH_VECTORS
#error "AUTH_VECTORS must name tests/data/auth_vectors.txt"
#endif
#ifndef PROTOCOL_DOC
#error "PROTOCOL_DOC must name docs/PROTOCOL.md"
#endif

static void hex_secret(const char *hex, uint8_t out[AUTH_SECRET_BYTES])
{
    assert_true(auth_secret_from_hex(hex, strlen(hex), out));
}

/* The text after `label` on the line that starts with it in the document (a copy). */
static char *doc_line(const char *doc, const char *label)
{
    const char *p = strstr(doc, label);
    assert_non_null(p);
    p += strlen(label);
    size_t n = strcspn(p, "\n");
    char *s = malloc(n + 1);
    assert_non_null(s);
    memcpy(s, p, n);
    s[n] = '\0';
    return s;
}

static char *read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    static char buf[1 << 20];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    return buf;
}

static void the_worked_example_of_the_protocol_document_holds(void **state)
{
    (void)state;
    const char *doc = read_file(PROTOCOL_DOC);
    char *secret_hex = doc_line(doc, "with the secret\n`");
    secret_hex[strcspn(secret_hex, "`")] = '\0';
    char *hashed = doc_line(doc, "    hashed: ");
    char *tag = doc_line(doc, "    tag:    ");
    char *sent = doc_line(doc, "    sent:   ");
    uint8_t secret[AUTH_SECRET_BYTES];
    hex_secret(secret_hex, secret);
    struct auth_tagged t;
    assert_true(auth_find_tag(sent, strlen(sent), &t));
    assert_true(auth_verify(secret, sent, strlen(sent), &t));
    /* The hashed bytes are the sent ones with the 32 digits taken out. */
    assert_int_equal(strlen(hashed) + AUTH_TAG_HEX, strlen(sent));
    assert_memory_equal(hashed, sent, t.hex);
    assert_memory_equal(sent + t.hex, tag, AUTH_TAG_HEX);
    /* Signing the unsigned request gives exactly the document's datagram. */
    char buf[1024];
    const char *end = strstr(hashed, ",\"key\":");
    assert_non_null(end);
    size_t n = (size_t)(end - hashed);
    memcpy(buf, hashed, n);
    buf[n++] = '}';
    char *ctr = strstr(hashed, "\"ctr\":") + 6;
    n = auth_sign(buf, n, sizeof buf, "arm-controller", secret, strtoull(ctr, NULL, 10));
    assert_int_equal(n, strlen(sent));
    assert_memory_equal(buf, sent, n);
    free(secret_hex);
    free(hashed);
    free(tag);
    free(sent);
}

static void tags_agree_with_pythons_blake2b(void **state)
{
    (void)state;
    FILE *f = fopen(AUTH_VECTORS, "r");
    assert_non_null(f);
    static char line[8192];
    int checked = 0;
    while (fgets(line, sizeof line, f)) {
        if (line[0] == '#')
            continue;
        line[strcspn(line, "\n")] = '\0';
        char *tag = strchr(line, ' ');
        assert_non_null(tag);
        *tag++ = '\0';
        char *dgram = strchr(tag, ' ');
        assert_non_null(dgram);
        *dgram++ = '\0';
        uint8_t secret[AUTH_SECRET_BYTES], want[AUTH_TAG_BYTES], got[AUTH_TAG_BYTES];
        hex_secret(line, secret);
        for (int i = 0; i < AUTH_TAG_BYTES; i++) {
            unsigned v;
            assert_int_equal(sscanf(tag + 2 * i, "%2x", &v), 1);
            want[i] = (uint8_t)v;
        }
        struct auth_tagged t;
        size_t len = strlen(dgram);
        assert_true(auth_find_tag(dgram, len, &t));
        auth_compute(secret, dgram, len, t.hex, got);
        assert_memory_equal(got, want, AUTH_TAG_BYTES);
        assert_true(auth_verify(secret, dgram, len, &t));
        assert_true(len / 2 < t.hex);
        dgram[len / 2] ^= 1; /* any hashed byte changed: refused */
        assert_false(auth_verify(secret, dgram, len, &t));
        checked++;
    }
    fclose(f);
    assert_int_equal(checked, 200);
}

static void the_tag_must_be_the_last_member_in_lower_case(void **state)
{
    (void)state;
    struct auth_tagged t;
    const char *ok = "{\"op\":\"ping\",\"tag\":\"000102030405060708090a0b0c0d0e0f\"}";
    assert_true(auth_find_tag(ok, strlen(ok), &t));
    assert_int_equal(t.hex, strlen("{\"op\":\"ping\",\"tag\":\""));
    assert_int_equal(t.tag[15], 0x0f);
    const char *ws = "{\"op\":\"ping\",\"tag\":\"000102030405060708090a0b0c0d0e0f\"}\n\t ";
    assert_true(auth_find_tag(ws, strlen(ws), &t)); /* netcat's newline may follow */
    static const char *const bad[] = {
        "{\"op\":\"ping\",\"tag\":\"000102030405060708090A0B0C0D0E0F\"}",  /* upper case */
        "{\"op\":\"ping\",\"tag\":\"000102030405060708090a0b0c0d0e0\"}",   /* 31 digits */
        "{\"op\":\"ping\",\"tag\":\"000102030405060708090a0b0c0d0e0f0\"}", /* 33 */
        "{\"tag\":\"000102030405060708090a0b0c0d0e0f\",\"op\":\"ping\"}",  /* not last */
        "{\"op\":\"ping\",\"tag\": \"000102030405060708090a0b0c0d0e0f\"}", /* a space */
        "{\"op\":\"ping\",\"tag\":\"000102030405060708090a0b0c0d0e0g\"}",  /* not hex */
        "{\"op\":\"ping\",\"Tag\":\"000102030405060708090a0b0c0d0e0f\"}",  /* another key */
        "\"tag\":\"000102030405060708090a0b0c0d0e0f\"}",                   /* too short */
        "",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        assert_false(auth_find_tag(bad[i], strlen(bad[i]), &t));
}

static void signing_appends_key_ctr_and_tag_and_refuses_what_it_cannot(void **state)
{
    (void)state;
    uint8_t secret[AUTH_SECRET_BYTES] = {1, 2, 3};
    char buf[256] = "{}";
    size_t n = auth_sign(buf, 2, sizeof buf, "k", secret, 1);
    assert_true(n > 0);
    buf[n] = '\0';
    assert_true(strncmp(buf, "{\"key\":\"k\",\"ctr\":1,\"tag\":\"", 26) == 0); /* no comma */
    struct auth_tagged t;
    assert_true(auth_find_tag(buf, n, &t));
    assert_true(auth_verify(secret, buf, n, &t));
    strcpy(buf, "{\"op\":\"ping\"}  \n");
    n = auth_sign(buf, strlen(buf), sizeof buf, "robot.1", secret, AUTH_CTR_MAX);
    assert_true(n > 0);
    assert_true(auth_find_tag(buf, n, &t));
    uint8_t other[AUTH_SECRET_BYTES] = {1, 2, 4};
    assert_false(auth_verify(other, buf, n, &t)); /* another secret */
    strcpy(buf, "{\"op\":\"ping\"}");
    assert_int_equal(auth_sign(buf, strlen(buf), sizeof buf, "k", secret, 0), 0);
    assert_int_equal(auth_sign(buf, strlen(buf), sizeof buf, "k", secret, AUTH_CTR_MAX + 1), 0);
    assert_int_equal(auth_sign(buf, strlen(buf), sizeof buf, "bad name", secret, 1), 0);
    assert_int_equal(auth_sign(buf, strlen(buf), 40, "k", secret, 1), 0); /* no room */
    strcpy(buf, "[1,2]");
    assert_int_equal(auth_sign(buf, strlen(buf), sizeof buf, "k", secret, 1), 0);
}

static void names_and_secrets_follow_the_key_file_rules(void **state)
{
    (void)state;
    assert_true(auth_name_valid("a", 1));
    assert_true(auth_name_valid("Arm_controller-1.2", 18));
    assert_false(auth_name_valid("", 0));
    assert_false(auth_name_valid("a/b", 3));
    assert_false(auth_name_valid("a:b", 3));
    assert_true(auth_name_valid("0123456789012345678901234567890x", 32));
    assert_false(auth_name_valid("0123456789012345678901234567890xy", 33));
    uint8_t s[AUTH_SECRET_BYTES];
    const char *h = "000102030405060708090A0B0C0D0E0F101112131415161718191a1b1c1d1e1f";
    assert_true(auth_secret_from_hex(h, 64, s));
    assert_int_equal(s[31], 0x1f);
    assert_false(auth_secret_from_hex(h, 63, s));
    assert_false(auth_secret_from_hex(
        "zz02030405060708090A0B0C0D0E0F101112131415161718191a1b1c1d1e1f", 64, s));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_worked_example_of_the_protocol_document_holds),
        cmocka_unit_test(tags_agree_with_pythons_blake2b),
        cmocka_unit_test(the_tag_must_be_the_last_member_in_lower_case),
        cmocka_unit_test(signing_appends_key_ctr_and_tag_and_refuses_what_it_cannot),
        cmocka_unit_test(names_and_secrets_follow_the_key_file_rules),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
