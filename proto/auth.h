/* proto/auth.h: authenticated requests, as both sides compute them: the tag of a datagram, its
 * check, and the signing of a request a client is about to send.
 *
 * An authenticated request is an ordinary JSON request with three more members, "key" (the key's
 * name), "ctr" (a counter the key's sender never repeats) and "tag", which must be the LAST member
 * of the object: the datagram ends with "tag":"<32 lower-case hex digits>"} (and optional
 * whitespace). The tag is the 16-byte keyed BLAKE2b (libsodium crypto_generichash, the key's 32
 * bytes as its key) of the datagram's exact bytes as they would be with an empty tag, i.e. with
 * the 32 hex digits taken out: ...,"tag":""} . No JSON canonicalization is involved, so any
 * language with BLAKE2b can sign a request by writing it with "tag":"" last, hashing those bytes,
 * and putting the digest's hex in between the quotes (docs/PROTOCOL.md has the example).
 *
 * Pure functions, no allocation; libsodium's crypto_generichash does the hashing, and the check
 * compares in constant time (sodium_memcmp). */
#ifndef ORIENT_AUTH_H
#define ORIENT_AUTH_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* A key's secret (32 bytes, written as 64 hex digits in key files) and the tag's size (16 bytes,
 * 32 hex digits on the wire). */
#define AUTH_SECRET_BYTES 32
#define AUTH_TAG_BYTES    16
#define AUTH_TAG_HEX      (2 * AUTH_TAG_BYTES)
/* Key names: 1..32 bytes of [A-Za-z0-9_.-]. */
#define AUTH_NAME_MAX 32
/* The counter is a JSON integer 1..2^53-1, so that JavaScript and every JSON library read it
 * exactly; microseconds since 1970 (about 1.8e15 today) fit for 285 years. */
#define AUTH_CTR_MAX 9007199254740991ull

/* Where the tag of a datagram is: its 32 hex digits start at offset `hex` of the datagram. */
struct auth_tagged {
    size_t hex;                  /* offset of the first hex digit */
    uint8_t tag[AUTH_TAG_BYTES]; /* the digits, decoded */
};

/* Finds the tag at the end of the len bytes at buf: the object must end with
 * "tag":"<32 hex digits>"} (whitespace may follow). True and *out filled; false if it does not end
 * so (a tag elsewhere, upper-case or missing digits, nothing after it but '}'). The parser's own
 * checks (one "tag" member, valid JSON) come on top of this. */
bool auth_find_tag(const char *buf, size_t len, struct auth_tagged *out);

/* The tag of the len bytes at buf whose tag digits start at offset hex (auth_find_tag), under
 * secret: the keyed BLAKE2b-128 of buf with those 32 digits taken out. */
void auth_compute(const uint8_t secret[AUTH_SECRET_BYTES], const char *buf, size_t len, size_t hex,
                  uint8_t out[AUTH_TAG_BYTES]);

/* True if the datagram's tag is right for secret: one hash and a constant-time comparison. */
bool auth_verify(const uint8_t secret[AUTH_SECRET_BYTES], const char *buf, size_t len,
                 const struct auth_tagged *t);

/* Signs the JSON object of n bytes in buf (it must end in '}', whitespace after it is dropped)
 * for key `name` with counter ctr: appends ,"key":"NAME","ctr":N,"tag":"<hex>"} in place of the
 * closing brace. Returns the new length, or 0 if it does not fit cap, buf does not end in '}',
 * name is not a valid key name, or ctr is 0 or above AUTH_CTR_MAX. */
size_t auth_sign(char *buf, size_t n, size_t cap, const char *name,
                 const uint8_t secret[AUTH_SECRET_BYTES], uint64_t ctr);

/* True if len bytes at s are a valid key name: 1..AUTH_NAME_MAX of [A-Za-z0-9_.-]. */
bool auth_name_valid(const char *s, size_t len);

/* Reads 64 hex digits (either case) into a secret; false for anything else. */
bool auth_secret_from_hex(const char *hex, size_t len, uint8_t out[AUTH_SECRET_BYTES]);

#endif /* ORIENT_AUTH_H */
