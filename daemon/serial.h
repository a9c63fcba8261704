/* daemon/serial.h: RFC 1982 serial-number arithmetic for the 32-bit per-source seq of set and
 * rotate. Owns nothing; header-only so the per-datagram check inlines to two instructions.
 *
 * seq wraps: 0xFFFFFFFF is followed by 0. a is newer than b when it lies in the half of the
 * circle ahead of b: a != b and (a - b) mod 2^32 < 2^31. Exactly 2^31 apart is undefined in
 * RFC 1982 (section 3.2); here it is "not newer" in both directions, so such an update is stale.
 * Same rule as proto's msg_seq_newer (the client's side); this one inlines. */
#ifndef ORIENTD_SERIAL_H
#define ORIENTD_SERIAL_H

#include <stdbool.h>
#include <stdint.h>

/* Half the serial space: a distance of this or more (mod 2^32) is "behind", not "ahead". */
#define SERIAL_HALF UINT32_C(0x80000000)

/* True if a is newer than b in RFC 1982 order on 32 bits; false for a == b, for a older than b
 * and for the undefined case a - b == 2^31. Unsigned subtraction: well defined on wrap. */
static inline bool serial_newer(uint32_t a, uint32_t b)
{
    uint32_t d = a - b;
    return d != 0 && d < SERIAL_HALF;
}

#endif /* ORIENTD_SERIAL_H */
