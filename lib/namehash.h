/* client/namehash.h: the hash of object names for orientctl's open-addressing tables (monitor's
 * objtab, list's nameset): FNV-1a, fine for names that come from one trusted daemon. */
#ifndef ORIENT_NAMEHASH_H
#define ORIENT_NAMEHASH_H

#include <stddef.h>
#include <stdint.h>

static inline uint64_t namehash(const char *s, size_t len)
{
    uint64_t h = 1469598103934665603ull; /* FNV-1a offset basis */
    for (size_t i = 0; i < len; i++) {
        h ^= (unsigned char)s[i];
        h *= 1099511628211ull; /* FNV-1a prime */
    }
    return h;
}

#endif /* ORIENT_NAMEHASH_H */
