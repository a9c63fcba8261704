/* proto/msg_fast.c: the fast path's one-pass reader and its exact number reader (msg_fast.h).
 *
 * The number reader: a strict JSON number is m x 10^e with m the (at most 19) significant digits.
 * For e in -19..19 the value is an exact ratio or product of two 64-bit integers, so it is rounded
 * once, to nearest with ties to even, in 128-bit integer arithmetic: exactly what a correct strtod
 * does. Anything else (more digits, larger exponents: a rare 17-digit component below 1e-2) goes
 * to strtod itself, called exactly as cJSON calls it. */
#include "msg_fast.h"

#include "msg.h"

#include <float.h>
#include <limits.h>
#include <locale.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#if defined(__SIZEOF_INT128__)
__extension__ typedef unsigned __int128 u128; /* GCC and Clang on 64-bit targets */
#define MSG_FAST_U128 1
#endif

/* ---- Numbers ---------------------------------------------------------------------------- */

/* The longest number cJSON reads whole: it copies at most 63 bytes for strtod, so a longer one
 * would parse differently there; the fast path leaves it to cJSON. */
#define NUMBER_MAX 63
#define DIGITS_MAX 19 /* significant digits that fit a uint64_t */
#define EXP10_MAX  19 /* 10^19 < 2^64 */

#ifdef MSG_FAST_U128
static const uint64_t pow10_u64[EXP10_MAX + 1] = {1ull,
                                                  10ull,
                                                  100ull,
                                                  1000ull,
                                                  10000ull,
                                                  100000ull,
                                                  1000000ull,
                                                  10000000ull,
                                                  100000000ull,
                                                  1000000000ull,
                                                  10000000000ull,
                                                  100000000000ull,
                                                  1000000000000ull,
                                                  10000000000000ull,
                                                  100000000000000ull,
                                                  1000000000000000ull,
                                                  10000000000000000ull,
                                                  100000000000000000ull,
                                                  1000000000000000000ull,
                                                  10000000000000000000ull};

static int bitlen(u128 v)
{
    uint64_t hi = (uint64_t)(v >> 64), lo = (uint64_t)v;
    if (hi != 0)
        return 128 - __builtin_clzll(hi);
    return lo != 0 ? 64 - __builtin_clzll(lo) : 0;
}

/* n x 2^e (n > 0) rounded to the nearest double, ties to even: the top 53 bits of n, rounded on
 * the rest. Exact for the normal range, which is all a 19-digit m x 10^(-19..19) reaches. */
static double round_scaled(u128 n, int e)
{
    int shift = bitlen(n) - 53;
    if (shift <= 0)
        return ldexp((double)(uint64_t)n, e); /* exact: n < 2^53 */
    u128 mant = n >> shift, rest = n & (((u128)1 << shift) - 1), half = (u128)1 << (shift - 1);
    if (rest > half || (rest == half && (mant & 1)))
        mant++; /* 2^53 after a carry is still exact */
    return ldexp((double)(uint64_t)mant, e + shift);
}

/* floor(n / d) and its remainder, for a quotient that fits 64 bits: one divq on x86-64 (the
 * generic 128-bit division is a library call several times slower). */
static uint64_t div_128_64(u128 n, uint64_t d, uint64_t *rem)
{
#if defined(__x86_64__)
    uint64_t q, r;
    __asm__("divq %4" : "=a"(q), "=d"(r) : "a"((uint64_t)n), "d"((uint64_t)(n >> 64)), "rm"(d));
    *rem = r;
    return q;
#else
    *rem = (uint64_t)(n % d);
    return (uint64_t)(n / d);
#endif
}

#endif

/* Powers of ten exact as doubles (up to 10^22 < 2^53 x 2^22). */
static const double pow10_exact[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                     1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                     1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* m x 10^e10 into *out, m > 0, |e10| <= EXP10_MAX. With m < 2^53 both operands are exact doubles
 * and one IEEE operation rounds correctly (Clinger's fast path). Otherwise a product is exact in
 * 128 bits, and a quotient q of m 2^s by 10^k (s such that q has 63 or 64 bits) carries a sticky
 * bit for the remainder, below the rounding position, so that a tie is a tie only when it is
 * exact. False where neither applies (no 128-bit integers, or x87 arithmetic): strtod's turn. */
static bool scale10(uint64_t m, int e10, double *out)
{
    if (FLT_EVAL_METHOD == 0 && m < (1ull << 53)) { /* doubles evaluated as doubles: not x87 */
        *out = e10 >= 0 ? (double)m * pow10_exact[e10] : (double)m / pow10_exact[-e10];
        return true;
    }
#ifdef MSG_FAST_U128
    if (e10 >= 0) {
        *out = round_scaled((u128)m * pow10_u64[e10], 0);
        return true;
    }
    uint64_t d = pow10_u64[-e10], r;
    int s = 63 + bitlen(d) - bitlen(m); /* q = m 2^s / d in [2^62, 2^64) */
    uint64_t q = div_128_64((u128)m << s, d, &r);
    *out = round_scaled(((u128)q << 1) | (r != 0), -s - 1);
    return true;
#else
    return false;
#endif
}

static bool is_digit(char c)
{
    return c >= '0' && c <= '9';
}

/* The n <= NUMBER_MAX bytes at s through strtod as cJSON does it: copied, the point replaced by
 * the locale's, so the result is cJSON's whatever the locale. Returns n. */
static size_t by_strtod(const char *s, size_t n, double *out)
{
    char text[NUMBER_MAX + 1];
    char point = localeconv()->decimal_point[0];
    memcpy(text, s, n);
    for (size_t i = 0; i < n; i++) {
        if (text[i] == '.')
            text[i] = point;
    }
    text[n] = '\0';
    *out = strtod(text, NULL);
    return n;
}

/* Eight digits at a time: the numbers of a pose have ten or so after the point. Little-endian
 * loads (the first digit in the low byte); elsewhere the byte loops do it all. */
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
#define EIGHT_DIGITS 1

static uint64_t load8(const char *p)
{
    uint64_t x;
    memcpy(&x, p, sizeof x);
    return x;
}

/* How many of the 8 bytes of x, from the first (low) one, are '0'..'9' before another byte: a
 * digit's high nibble is 3 and stays 3 when 6 is added (from ':' up it carries). A carry can
 * disturb only the bytes above a byte that is no digit, so the lowest flag is the first one. */
static unsigned leading_digits(uint64_t x)
{
    const uint64_t highs = 0xF0F0F0F0F0F0F0F0ull, threes = 0x3030303030303030ull;
    uint64_t bad = ((x & highs) ^ threes) | (((x + 0x0606060606060606ull) & highs) ^ threes);
    return bad == 0 ? 8 : (unsigned)__builtin_ctzll(bad) / 8;
}

/* The value of 8 digits: pairs, then quadruples, then the whole, each step one multiplication
 * that adds the higher digit times 10, 100 or 10^4 to the lower (the first digit is the most
 * significant and sits in the low byte). */
static uint64_t value8(uint64_t x)
{
    x = ((x & 0x0F0F0F0F0F0F0F0Full) * (10 * 256 + 1)) >> 8;
    x = ((x & 0x00FF00FF00FF00FFull) * (100 * 65536 + 1)) >> 16;
    return ((x & 0x0000FFFF0000FFFFull) * (10000 * 4294967296ull + 1)) >> 32;
}
#endif

/* The significant digits read so far: m, and an upper bound on its count of digits (m <
 * 10^sig), so that m provably fits 64 bits; exact is cleared when a digit no longer fits. */
struct mantissa {
    uint64_t m;
    int sig;
    bool exact;
};

static void take_digit(struct mantissa *d, char c)
{
    if (d->sig < DIGITS_MAX) {
        d->m = d->m * 10 + (uint64_t)(c - '0');
        d->sig += d->m != 0; /* leading zeros are not significant */
    } else {
        d->exact = false;
    }
}

/* The run of digits from i into d, in one pass (up to eight a step while they fit); its end. */
/* Inlined whatever the compiler judges: it is called twice per number, on the hottest path. */
__attribute__((always_inline)) static inline size_t read_digits(const char *s, size_t n, size_t i,
                                                                struct mantissa *d)
{
#ifdef EIGHT_DIGITS
    static const uint32_t scale[9] = {1,      10,      100,      1000,     10000,
                                      100000, 1000000, 10000000, 100000000};
    while (n - i >= 8) {
        uint64_t x = load8(s + i);
        unsigned k = leading_digits(x);
        if (k == 0)
            return i;
        if (d->sig + (int)k > DIGITS_MAX)
            break; /* the digit by digit loop marks where they stop fitting */
        /* the k digits moved to the top, zero bytes below them: value8 gives their value */
        d->m = d->m * scale[k] + value8(x << (8 * (8 - k)));
        d->sig = d->m != 0 ? d->sig + (int)k : 0; /* an upper bound: leading zeros count */
        i += k;
        if (k < 8)
            return i;
    }
#endif
    for (; i < n && is_digit(s[i]); i++)
        take_digit(d, s[i]);
    return i;
}

/* The exponent's digits from i (saturated far past any exponent scale10 takes); their end. */
static size_t read_exponent(const char *s, size_t n, size_t i, int *x)
{
    *x = 0;
    for (; i < n && is_digit(s[i]); i++)
        *x = *x < 100000 ? *x * 10 + (s[i] - '0') : *x;
    return i;
}

/* The grammar: -? int (. frac)? ([eE] [+-]? exp)?, read in one pass; the significant digits are
 * the integer part's (unless it is 0) and the fraction's after its leading zeros. */
size_t msg_fast_number(const char *s, size_t n, double *out)
{
    size_t i = n > 0 && s[0] == '-';
    if (i >= n || !is_digit(s[i]))
        return 0;
    struct mantissa d = {0, 0, true};
    i = s[i] == '0' ? i + 1 : read_digits(s, n, i, &d);
    int e10 = 0;
    if (i < n && s[i] == '.') {
        size_t frac = ++i;
        i = read_digits(s, n, i, &d);
        if (i == frac)
            return 0;
        e10 = -(int)(i - frac);
    }
    if (i < n && (s[i] == 'e' || s[i] == 'E')) {
        bool eneg = ++i < n && s[i] == '-';
        i += i < n && (s[i] == '-' || s[i] == '+');
        int x;
        size_t exp_end = read_exponent(s, n, i, &x);
        if (exp_end == i)
            return 0;
        i = exp_end;
        e10 += eneg ? -x : x;
    }
    if (i > NUMBER_MAX)
        return 0;
    if (d.exact && d.m == 0) { /* zero whatever the exponent, with its sign */
        *out = s[0] == '-' ? -0.0 : 0.0;
        return i;
    }
    double v;
    if (!d.exact || e10 < -EXP10_MAX || e10 > EXP10_MAX || !scale10(d.m, e10, &v))
        return by_strtod(s, i, out);
    *out = s[0] == '-' ? -v : v;
    return i;
}

/* ---- The tree ---------------------------------------------------------------------------- */

struct msg_parse_arena *msg_parse_arena_new(size_t max_len)
{
    struct msg_parse_arena *a = calloc(1, sizeof *a);
    if (a == NULL)
        return NULL;
    /* every value but the last takes at least two bytes ("0,"), every string its quotes */
    a->nodes_cap = max_len / 2 + 1;
    a->text_cap = max_len + 1;
    a->nodes = malloc(a->nodes_cap * sizeof *a->nodes);
    a->text = malloc(a->text_cap);
    if (a->nodes == NULL || a->text == NULL) {
        msg_parse_arena_free(a);
        return NULL;
    }
    return a;
}

void msg_parse_arena_free(struct msg_parse_arena *a)
{
    if (a == NULL)
        return;
    free(a->nodes);
    free(a->text);
    free(a);
}

struct reader {
    const char *p, *end;
    struct msg_parse_arena *a;
};

static bool is_ws(char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

static void skip_ws(struct reader *r)
{
    while (r->p < r->end && is_ws(*r->p))
        r->p++;
}

static cJSON *new_node(struct reader *r, int type)
{
    if (r->a->n_nodes == r->a->nodes_cap)
        return NULL;
    cJSON *n = &r->a->nodes[r->a->n_nodes++];
    memset(n, 0, sizeof *n);
    n->type = type;
    return n;
}

/* A plain string (r->p at its opening quote): printable ASCII without escapes, copied with a NUL
 * into the arena. NULL for anything else. */
static char *read_string(struct reader *r)
{
    const char *s = r->p + 1, *q = msg_fast_plain_end(s, r->end);
    if (q == NULL)
        return NULL;
    size_t n = (size_t)(q - s);
    if (n + 1 > r->a->text_cap - r->a->n_text)
        return NULL;
    char *t = r->a->text + r->a->n_text;
    memcpy(t, s, n);
    t[n] = '\0';
    r->a->n_text += n + 1;
    r->p = q + 1;
    return t;
}

/* Appends child to parent's list as cJSON links it (first->prev is the last). */
static void append(cJSON *parent, cJSON **last, cJSON *child)
{
    if (*last == NULL) {
        parent->child = child;
    } else {
        (*last)->next = child;
        child->prev = *last;
    }
    *last = child;
    parent->child->prev = child;
}

static cJSON *read_value(struct reader *r, int depth);

/* The members or elements of a container after its opening bracket, to its closing one. */
static bool read_items(struct reader *r, cJSON *c, bool object, int depth)
{
    char close = object ? '}' : ']';
    cJSON *last = NULL;
    skip_ws(r);
    if (r->p < r->end && *r->p == close) {
        r->p++;
        return true;
    }
    for (;;) {
        char *key = NULL;
        skip_ws(r);
        if (object) {
            if (r->p >= r->end || *r->p != '"' || (key = read_string(r)) == NULL)
                return false;
            skip_ws(r);
            if (r->p >= r->end || *r->p != ':')
                return false;
            r->p++;
            skip_ws(r);
        }
        cJSON *v = read_value(r, depth + 1);
        if (v == NULL)
            return false;
        v->string = key;
        append(c, &last, v);
        skip_ws(r);
        if (r->p >= r->end)
            return false;
        char d = *r->p++;
        if (d == close)
            return true;
        if (d != ',')
            return false;
    }
}

/* true, false or null, whole. */
static cJSON *read_literal(struct reader *r)
{
    static const struct {
        const char *text;
        int type;
    } lit[] = {{"true", cJSON_True}, {"false", cJSON_False}, {"null", cJSON_NULL}};
    for (size_t i = 0; i < sizeof lit / sizeof lit[0]; i++) {
        size_t n = strlen(lit[i].text);
        if ((size_t)(r->end - r->p) >= n && memcmp(r->p, lit[i].text, n) == 0) {
            cJSON *v = new_node(r, lit[i].type);
            if (v != NULL && lit[i].type == cJSON_True)
                v->valueint = 1;
            r->p += n;
            return v;
        }
    }
    return NULL;
}

/* A number, with valueint as cJSON sets it (saturated). */
static cJSON *read_number(struct reader *r)
{
    double d;
    size_t n = msg_fast_number(r->p, (size_t)(r->end - r->p), &d);
    cJSON *v = n > 0 ? new_node(r, cJSON_Number) : NULL;
    if (v == NULL)
        return NULL;
    v->valuedouble = d;
    v->valueint = d >= INT_MAX ? INT_MAX : d <= (double)INT_MIN ? INT_MIN : (int)d;
    r->p += n;
    return v;
}

static cJSON *read_value(struct reader *r, int depth)
{
    if (r->p >= r->end || depth > MSG_FAST_DEPTH)
        return NULL;
    char c = *r->p;
    cJSON *v;
    if (c == '{' || c == '[') {
        r->p++;
        v = new_node(r, c == '{' ? cJSON_Object : cJSON_Array);
        return v != NULL && read_items(r, v, c == '{', depth) ? v : NULL;
    }
    if (c == '"') {
        char *s = read_string(r);
        v = s != NULL ? new_node(r, cJSON_String) : NULL;
        if (v != NULL)
            v->valuestring = s;
        return v;
    }
    if (c == '-' || is_digit(c))
        return read_number(r);
    return read_literal(r);
}

const cJSON *msg_fast_parse(const char *buf, size_t len, struct msg_parse_arena *a)
{
    a->n_nodes = a->n_text = 0; /* before the reader takes a: the arena is fresh stack memory */
    struct reader r = {buf, buf + len, a};
    skip_ws(&r);
    if (r.p >= r.end || *r.p != '{') /* a request is an object; the rest is cJSON's to judge */
        return NULL;
    const cJSON *root = read_value(&r, 1);
    skip_ws(&r);
    return root != NULL && r.p == r.end ? root : NULL;
}
