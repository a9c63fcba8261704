/* daemon/cookie.h: stateless address validation, as QUIC's Retry token (RFC 9000 section 8).
 * Owns the random per-process key. A cookie proves that a client receives at the address and
 * port it sends from, without the daemon keeping any per-client state.
 *
 * cookie = lower-case hex of a 16-byte keyed BLAKE2b (libsodium crypto_generichash) over
 * (address family, port, IPv6 scope, address, window index), window index = floor(now / 15 s).
 * cookie_check accepts the current and the previous window, so a cookie is valid for 15 to 30
 * seconds after it was made. Comparison is constant-time (sodium_memcmp). Time is the daemon
 * clock in seconds. */
#ifndef ORIENTD_COOKIE_H
#define ORIENTD_COOKIE_H

#include <stdbool.h>
#include <stddef.h>

#include "netaddr.h"

/* Width of a time window (s); a cookie lives one to two windows. */
#define COOKIE_WINDOW_S 15.0
/* Bytes of keyed hash, and the hex text that carries them (without NUL). 16 bytes: forging
 * one needs 2^128 guesses, and the challenge stays small under the 3x amplification budget. */
#define COOKIE_HASH_BYTES 16
#define COOKIE_HEX_LEN    (2 * COOKIE_HASH_BYTES)

/* The key. The caller owns the memory; fields are private. */
struct cookie_key {
    unsigned char k[32]; /* crypto_generichash_KEYBYTES */
};

/* Calls sodium_init and draws a fresh random key (randombytes_buf). 0, or UV_EIO if libsodium
 * cannot initialize. */
int cookie_init(struct cookie_key *key);

/* Wipes the key (sodium_memzero). Accepts NULL. */
void cookie_close(struct cookie_key *key);

/* Writes the cookie for address a at now into out: COOKIE_HEX_LEN lower-case hex digits and a
 * NUL. Returns COOKIE_HEX_LEN, or 0 (out = "") for a NULL address or a non-finite or negative
 * now. */
size_t cookie_make(const struct cookie_key *key, const struct netaddr *a, double now,
                   char out[COOKIE_HEX_LEN + 1]);

/* True if the len bytes at hex (no NUL needed) are the cookie of a for the window of now or the
 * one before; hex digits in either case. False for any other length, a non-hex character,
 * another address or port, an expired window, or a cookie from a later window. */
bool cookie_check(const struct cookie_key *key, const struct netaddr *a, const char *hex,
                  size_t len, double now);

/* The cookie an address last proved itself with, and until when it stays valid: kept by its
 * source (source.h), so that the address's next datagrams are checked with one constant-time
 * comparison instead of two keyed hashes (about 5,000 instructions each time). Only the exact
 * cookie the check accepted is remembered, for the address it was made for, and only for as long
 * as cookie_check itself would accept it, so the memo never accepts what cookie_check refuses. */
struct cookie_memo {
    char hex[COOKIE_HEX_LEN]; /* lower-case */
    char raw[COOKIE_HEX_LEN]; /* hex as the client wrote it (its case), compared first */
    double until;             /* daemon clock; -inf (or anything <= now): nothing remembered */
};

/* An empty memo. */
void cookie_memo_init(struct cookie_memo *m);

/* cookie_check, answered from m when the cookie is the one m holds and still valid; a cookie that
 * cookie_check accepts is remembered in m. Same result as cookie_check for the same arguments,
 * provided m is used for address a only. */
bool cookie_check_memo(const struct cookie_key *key, struct cookie_memo *m, const struct netaddr *a,
                       const char *hex, size_t len, double now);

#endif /* ORIENTD_COOKIE_H */
