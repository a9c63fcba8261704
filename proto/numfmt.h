/* proto/numfmt.h: fast number formatting for the wire codec, so the frame path never calls
 * printf. Each function writes at most NUMFMT_MAX bytes at dst (no NUL) and returns how many.
 *
 * Numbers are written so that strtod reads them back: integers exactly; fixed-point values to
 * within half a unit of their last decimal; anything else with 17 significant digits. */
#ifndef ORIENT_NUMFMT_H
#define ORIENT_NUMFMT_H

#include <stddef.h>
#include <stdint.h>

/* The most bytes any numfmt_ function writes ("-1.2345678901234567e-308" is 24). */
#define NUMFMT_MAX 32
/* Decimals for quaternion components: the error is at most 5e-11 per component, far inside
 * the 1e-9 the protocol promises, and a component is at most 13 bytes ("-0.1234567891"). */
#define NUMFMT_UNIT_DECIMALS 10
/* The most decimals numfmt_fixed writes. */
#define NUMFMT_FIXED_MAX_DECIMALS 12

/* Decimal digits of v, e.g. "18446744073709551615". */
size_t numfmt_u64(char *dst, uint64_t v);

/* Decimal digits of v with a leading '-' when negative. */
size_t numfmt_i64(char *dst, int64_t v);

/* v rounded to `decimals` decimals (0..NUMFMT_FIXED_MAX_DECIMALS), trailing zeros and a bare
 * '.' trimmed, e.g. 0.5 -> "0.5", -0.0 -> "0", 1.0 -> "1". Integer arithmetic only, for
 * |v| * 10^decimals < 2^62; larger values, and NaN/Inf, fall back to numfmt_double. */
size_t numfmt_fixed(char *dst, double v, unsigned decimals);

/* A quaternion component (any |v| <= 1 + a little): numfmt_fixed with NUMFMT_UNIT_DECIMALS. */
size_t numfmt_unit(char *dst, double v);

/* Any double: exact integers below 2^53 as integers, else the shortest of 15, 16 or 17
 * significant digits that reads back as v; -0.0 as "0"; NaN and Inf as "null" (JSON has
 * neither). Up to three snprintf and strtod calls: for replies people read, not a hot path. */
size_t numfmt_double(char *dst, double v);

/* Any double exactly, in one snprintf ("%.17g": 17 significant digits always read back as the
 * same binary64), its sign included ("-0"); NaN and Inf as "null". About a third of
 * numfmt_double's cost, for the tap, which writes ten numbers for every update. */
size_t numfmt_exact(char *dst, double v);

#endif /* ORIENT_NUMFMT_H */
