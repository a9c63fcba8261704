/* proto/numfmt.c: fast number formatting (see numfmt.h): digit pairs from a table, written
 * backwards, integer arithmetic for fixed-point values. */
#include "numfmt.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* "00" "01" ... "99": two digits per division halves the divisions of a plain loop. */
static const char numfmt_pairs[201] = "00010203040506070809"
                                      "10111213141516171819"
                                      "20212223242526272829"
                                      "30313233343536373839"
                                      "40414243444546474849"
                                      "50515253545556575859"
                                      "60616263646566676869"
                                      "70717273747576777879"
                                      "80818283848586878889"
                                      "90919293949596979899";

static const uint64_t numfmt_pow10[NUMFMT_FIXED_MAX_DECIMALS + 1] = {
    1ull,           10ull,           100ull,          1000ull,      10000ull,
    100000ull,      1000000ull,      10000000ull,     100000000ull, 1000000000ull,
    10000000000ull, 100000000000ull, 1000000000000ull};

/* Writes exactly `width` digits of v (v < 10^width), zero-padded, ending at end. */
static void numfmt_digits_back(char *end, uint64_t v, unsigned width)
{
    char *p = end;
    while (width >= 2) {
        unsigned r = (unsigned)(v % 100);
        v /= 100;
        p -= 2;
        memcpy(p, numfmt_pairs + 2 * r, 2);
        width -= 2;
    }
    if (width == 1)
        *--p = (char)('0' + v % 10);
}

static unsigned numfmt_count_digits(uint64_t v)
{
    unsigned n = 1;
    while (v >= 10) {
        v /= 10;
        n++;
    }
    return n;
}

size_t numfmt_u64(char *dst, uint64_t v)
{
    unsigned n = numfmt_count_digits(v);
    numfmt_digits_back(dst + n, v, n);
    return n;
}

size_t numfmt_i64(char *dst, int64_t v)
{
    if (v >= 0)
        return numfmt_u64(dst, (uint64_t)v);
    dst[0] = '-';
    /* -(v + 1) + 1 avoids overflow at INT64_MIN */
    return 1 + numfmt_u64(dst + 1, (uint64_t)(-(v + 1)) + 1u);
}

size_t numfmt_fixed(char *dst, double v, unsigned decimals)
{
    if (decimals > NUMFMT_FIXED_MAX_DECIMALS)
        decimals = NUMFMT_FIXED_MAX_DECIMALS;
    double a = fabs(v) * (double)numfmt_pow10[decimals];
    /* also false for NaN */
    if (!(a < 4611686018427387904.0))
        return numfmt_double(dst, v);
    uint64_t n = (uint64_t)(a + 0.5);
    uint64_t p = numfmt_pow10[decimals];
    uint64_t ip = n / p, fp = n % p;
    size_t len = 0;
    if (v < 0 && n != 0)
        dst[len++] = '-';
    len += numfmt_u64(dst + len, ip);
    if (fp == 0)
        return len;
    unsigned width = decimals;
    while (fp % 10 == 0) {
        fp /= 10;
        width--;
    }
    dst[len++] = '.';
    numfmt_digits_back(dst + len + width, fp, width);
    return len + width;
}

/* Five digits of x < 100000, zero-padded, without division: y = x * ceil(2^32 / 10^4) holds
 * the first digit in its high 32 bits and the rest as a binary fraction in the low 32; each
 * multiplication of the fraction by 100 brings the next two digits up (the method of
 * jeaiii/itoa). Exact for every x < 100000 (test_numfmt checks all of them). */
static inline void numfmt_five(char *p, uint32_t x)
{
    uint64_t y = (uint64_t)x * 429497u;
    p[0] = (char)('0' + (y >> 32));
    y = (uint64_t)(uint32_t)y * 100u;
    memcpy(p + 1, numfmt_pairs + 2 * (y >> 32), 2);
    y = (uint64_t)(uint32_t)y * 100u;
    memcpy(p + 3, numfmt_pairs + 2 * (y >> 32), 2);
}

size_t numfmt_unit(char *dst, double v)
{
    /* the frame path: |v| < 9 (always, for unit components) gets a straight-line writer with a
     * one-digit integer part; 9.99999999999 would round up to two digits */
    double a = fabs(v) * 1e10;
    if (!(a < 9e10))
        return numfmt_fixed(dst, v, NUMFMT_UNIT_DECIMALS);
    uint64_t n = (uint64_t)(a + 0.5);
    char *p = dst;
    if (v < 0 && n != 0)
        *p++ = '-';
    uint32_t ip = (uint32_t)(n / 10000000000ull);
    uint64_t fp = n - (uint64_t)ip * 10000000000ull;
    *p++ = (char)('0' + ip);
    if (fp == 0)
        return (size_t)(p - dst);
    *p++ = '.';
    numfmt_five(p, (uint32_t)(fp / 100000));
    numfmt_five(p + 5, (uint32_t)(fp % 100000));
    char *end = p + 10;
    while (end[-1] == '0')
        end--;
    return (size_t)(end - dst);
}

size_t numfmt_exact(char *dst, double v)
{
    if (!isfinite(v)) {
        memcpy(dst, "null", 4);
        return 4;
    }
    if (v == floor(v) && fabs(v) < 9007199254740992.0 && (v != 0.0 || !signbit(v)))
        return numfmt_i64(dst, (int64_t)v); /* integers (most positions, seq-like times) */
    char tmp[NUMFMT_MAX];
    int n = snprintf(tmp, sizeof tmp, "%.17g", v);
    if (n <= 0 || (size_t)n >= sizeof tmp)
        return 0; /* cannot happen: a finite double is at most 24 bytes at %.17g */
    memcpy(dst, tmp, (size_t)n);
    return (size_t)n;
}

size_t numfmt_double(char *dst, double v)
{
    if (!isfinite(v)) {
        memcpy(dst, "null", 4);
        return 4;
    }
    if (v == floor(v) && fabs(v) < 9007199254740992.0)
        return numfmt_i64(dst, (int64_t)v);
    /* the shortest of 15, 16, 17 significant digits that reads back exactly: 0.1, not
     * 0.10000000000000001 */
    char tmp[NUMFMT_MAX];
    int n = 0;
    for (int prec = 15; prec <= 17; prec++) {
        n = snprintf(tmp, sizeof tmp, "%.*g", prec, v);
        if (n <= 0 || (size_t)n >= sizeof tmp)
            return 0; /* cannot happen: a finite double is at most 24 bytes at %.17g */
        if (strtod(tmp, NULL) == v)
            break;
    }
    memcpy(dst, tmp, (size_t)n);
    return (size_t)n;
}
