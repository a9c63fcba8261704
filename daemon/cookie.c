/* daemon/cookie.c: stateless address-validation cookies (see cookie.h for the contract).
 *
 * The hashed message is the address's canonical key (netaddr.h: family, port, scope, address,
 * the same bytes for the same endpoint however the sockaddr was filled) followed by the window
 * index as 8 little-endian bytes. */
#include "cookie.h"

#include <math.h>
#include <sodium.h>
#include <stdint.h>
#include <string.h>
#include <uv.h>

_Static_assert(sizeof(((struct cookie_key *)0)->k) == crypto_generichash_KEYBYTES,
               "cookie key size is libsodium's generichash key size");

int cookie_init(struct cookie_key *key)
{
    if (sodium_init() < 0)
        return UV_EIO;
    randombytes_buf(key->k, sizeof key->k);
    return 0;
}

void cookie_close(struct cookie_key *key)
{
    if (key != NULL)
        sodium_memzero(key->k, sizeof key->k);
}

/* floor(now / window) into *w; false for a time no cookie can belong to. */
static bool window_of(double now, int64_t *w)
{
    if (!isfinite(now) || now < 0 || now > 1e15)
        return false;
    *w = (int64_t)floor(now / COOKIE_WINDOW_S);
    return true;
}

/* The hex cookie of address a in window w (COOKIE_HEX_LEN digits and a NUL). */
static void make_hex(const struct cookie_key *key, const struct netaddr *a, int64_t w,
                     char out[COOKIE_HEX_LEN + 1])
{
    unsigned char msg[NETADDR_KEY_BYTES + 8];
    unsigned char hash[COOKIE_HASH_BYTES];
    uint64_t uw = (uint64_t)w;

    memcpy(msg, a->key.b, NETADDR_KEY_BYTES);
    for (int i = 0; i < 8; i++)
        msg[NETADDR_KEY_BYTES + (size_t)i] = (unsigned char)(uw >> (8 * i));
    crypto_generichash(hash, sizeof hash, msg, sizeof msg, key->k, sizeof key->k);
    sodium_bin2hex(out, COOKIE_HEX_LEN + 1, hash, sizeof hash);
}

size_t cookie_make(const struct cookie_key *key, const struct netaddr *a, double now,
                   char out[COOKIE_HEX_LEN + 1])
{
    int64_t w;

    out[0] = '\0';
    if (a == NULL || !window_of(now, &w))
        return 0;
    make_hex(key, a, w, out);
    return COOKIE_HEX_LEN;
}

/* Lower-cases len hex digits into out; false on any other byte. */
static bool lower_hex(const char *hex, size_t len, char *out)
{
    for (size_t i = 0; i < len; i++) {
        char c = hex[i];
        if (c >= 'A' && c <= 'F')
            c = (char)(c - 'A' + 'a');
        if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f')))
            return false;
        out[i] = c;
    }
    return true;
}

/* The check itself on got (lower-case hex): 0 if it is neither window's cookie, else the end of
 * its validity on the daemon clock (the end of the window after the one it was made in). */
static double check_windows(const struct cookie_key *key, const struct netaddr *a,
                            const char got[COOKIE_HEX_LEN], double now)
{
    char cur[COOKIE_HEX_LEN + 1], prev[COOKIE_HEX_LEN + 1];
    int64_t w;

    if (a == NULL || !window_of(now, &w))
        return 0;
    make_hex(key, a, w, cur);
    make_hex(key, a, w - 1, prev);
    /* Both comparisons always run and their results are combined without short-circuits, so the
     * time taken says nothing about which window matched. Window -1 (asked for in window 0) was
     * never issued: its match is masked out rather than skipped. */
    int ok_cur = sodium_memcmp(got, cur, COOKIE_HEX_LEN) == 0;
    int ok_prev = (sodium_memcmp(got, prev, COOKIE_HEX_LEN) == 0) & (w > 0);
    if (!(ok_cur | ok_prev))
        return 0;
    return (double)(w + (ok_cur ? 2 : 1)) * COOKIE_WINDOW_S;
}

bool cookie_check(const struct cookie_key *key, const struct netaddr *a, const char *hex,
                  size_t len, double now)
{
    char got[COOKIE_HEX_LEN];
    if (hex == NULL || len != COOKIE_HEX_LEN || !lower_hex(hex, len, got))
        return false;
    return check_windows(key, a, got, now) > 0;
}

void cookie_memo_init(struct cookie_memo *m)
{
    memset(m->hex, 0, sizeof m->hex);
    memset(m->raw, 0, sizeof m->raw);
    m->until = -INFINITY;
}

/* True if the 32 bytes at a and b are equal, in a time that does not depend on where they
 * differ: an OR of XORs over four words, where sodium_memcmp's byte loop costs ten times more on
 * the path of every datagram. */
static bool equal_32(const char *a, const char *b)
{
    uint64_t diff = 0;
    for (int i = 0; i < COOKIE_HEX_LEN; i += 8) {
        uint64_t x, y;
        memcpy(&x, a + i, 8);
        memcpy(&y, b + i, 8);
        diff |= x ^ y;
    }
    return diff == 0;
}

bool cookie_check_memo(const struct cookie_key *key, struct cookie_memo *m, const struct netaddr *a,
                       const char *hex, size_t len, double now)
{
    if (hex == NULL || len != COOKIE_HEX_LEN)
        return false;
    /* now < until also refuses a clock gone back before the memo's window: NaN compares false.
     * The bytes as sent are compared first: a client repeats its cookie as it got it, so the
     * usual datagram needs neither the case folding nor a hash. */
    bool fresh = now < m->until && now >= m->until - 2 * COOKIE_WINDOW_S;
    if (fresh && equal_32(hex, m->raw))
        return true;
    char got[COOKIE_HEX_LEN];
    if (!lower_hex(hex, len, got))
        return false;
    if (fresh && equal_32(got, m->hex)) {
        memcpy(m->raw, hex, COOKIE_HEX_LEN);
        return true;
    }
    double until = check_windows(key, a, got, now);
    if (!(until > 0))
        return false;
    memcpy(m->hex, got, COOKIE_HEX_LEN);
    memcpy(m->raw, hex, COOKIE_HEX_LEN);
    m->until = until;
    return true;
}
