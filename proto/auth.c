/* proto/auth.c: the tag of authenticated requests (see auth.h for the format). */
#include "auth.h"

#include <sodium.h>
#include <stdio.h>
#include <string.h>

_Static_assert(AUTH_SECRET_BYTES == crypto_generichash_KEYBYTES, "the secret is BLAKE2b's key");
_Static_assert(AUTH_TAG_BYTES >= crypto_generichash_BYTES_MIN, "a tag BLAKE2b can produce");

static const char tag_member[] = "\"tag\":\"";

static int hex_value(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

static bool is_ws(char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

bool auth_find_tag(const char *buf, size_t len, struct auth_tagged *out)
{
    size_t end = len;
    while (end > 0 && is_ws(buf[end - 1]))
        end--;
    /* ..."tag":"<32 hex>"} */
    size_t tail = (sizeof tag_member - 1) + AUTH_TAG_HEX + 2;
    if (end < tail + 1 || buf[end - 1] != '}' || buf[end - 2] != '"')
        return false;
    size_t hex = end - 2 - AUTH_TAG_HEX;
    if (memcmp(buf + hex - (sizeof tag_member - 1), tag_member, sizeof tag_member - 1) != 0)
        return false;
    for (size_t i = 0; i < AUTH_TAG_BYTES; i++) {
        char hi = buf[hex + 2 * i], lo = buf[hex + 2 * i + 1];
        /* lower case only: the digits must be one exact byte string for the hash */
        if ((hi >= 'A' && hi <= 'F') || (lo >= 'A' && lo <= 'F') || hex_value(hi) < 0 ||
            hex_value(lo) < 0)
            return false;
        out->tag[i] = (uint8_t)(hex_value(hi) << 4 | hex_value(lo));
    }
    out->hex = hex;
    return true;
}

void auth_compute(const uint8_t secret[AUTH_SECRET_BYTES], const char *buf, size_t len, size_t hex,
                  uint8_t out[AUTH_TAG_BYTES])
{
    crypto_generichash_state st;
    crypto_generichash_init(&st, secret, AUTH_SECRET_BYTES, AUTH_TAG_BYTES);
    crypto_generichash_update(&st, (const unsigned char *)buf, hex);
    crypto_generichash_update(&st, (const unsigned char *)buf + hex + AUTH_TAG_HEX,
                              len - hex - AUTH_TAG_HEX);
    crypto_generichash_final(&st, out, AUTH_TAG_BYTES);
}

bool auth_verify(const uint8_t secret[AUTH_SECRET_BYTES], const char *buf, size_t len,
                 const struct auth_tagged *t)
{
    uint8_t want[AUTH_TAG_BYTES];
    auth_compute(secret, buf, len, t->hex, want);
    bool ok = sodium_memcmp(want, t->tag, AUTH_TAG_BYTES) == 0;
    sodium_memzero(want, sizeof want);
    return ok;
}

size_t auth_sign(char *buf, size_t n, size_t cap, const char *name,
                 const uint8_t secret[AUTH_SECRET_BYTES], uint64_t ctr)
{
    while (n > 0 && is_ws(buf[n - 1]))
        n--;
    size_t name_len = strlen(name);
    if (n < 2 || buf[n - 1] != '}' || !auth_name_valid(name, name_len) || ctr == 0 ||
        ctr > AUTH_CTR_MAX)
        return 0;
    /* An empty object takes the members without a leading comma. */
    size_t open = n - 1;
    while (open > 0 && is_ws(buf[open - 1]))
        open--;
    bool empty = open > 0 && buf[open - 1] == '{';
    char members[AUTH_NAME_MAX + 64];
    int m = snprintf(members, sizeof members, "%s\"key\":\"%s\",\"ctr\":%llu,%s", empty ? "" : ",",
                     name, (unsigned long long)ctr, tag_member);
    size_t total = n - 1 + (size_t)m + AUTH_TAG_HEX + 2;
    if (m < 0 || (size_t)m >= sizeof members || total > cap)
        return 0;
    char *p = buf + n - 1;
    memcpy(p, members, (size_t)m);
    p += m;
    size_t hex = (size_t)(p - buf);
    memset(p, '0', AUTH_TAG_HEX); /* not hashed: the digits are taken out */
    memcpy(p + AUTH_TAG_HEX, "\"}", 2);
    uint8_t tag[AUTH_TAG_BYTES];
    auth_compute(secret, buf, total, hex, tag);
    sodium_bin2hex(p, AUTH_TAG_HEX + 1, tag, sizeof tag); /* writes a NUL over the '"' */
    memcpy(p + AUTH_TAG_HEX, "\"}", 2);
    return total;
}

bool auth_name_valid(const char *s, size_t len)
{
    if (s == NULL || len == 0 || len > AUTH_NAME_MAX)
        return false;
    for (size_t i = 0; i < len; i++) {
        char c = s[i];
        if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
              c == '_' || c == '.' || c == '-'))
            return false;
    }
    return true;
}

bool auth_secret_from_hex(const char *hex, size_t len, uint8_t out[AUTH_SECRET_BYTES])
{
    if (len != 2 * AUTH_SECRET_BYTES)
        return false;
    for (size_t i = 0; i < AUTH_SECRET_BYTES; i++) {
        int hi = hex_value(hex[2 * i]), lo = hex_value(hex[2 * i + 1]);
        if (hi < 0 || lo < 0)
            return false;
        out[i] = (uint8_t)(hi << 4 | lo);
    }
    return true;
}
