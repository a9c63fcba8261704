/* proto/glob.c: fnmatch(3)-compatible glob matching (flags 0): the reference matcher in
 * O(pattern x name) steps, and compiled programs in O(name) steps (see glob.h).
 *
 * The reference: a '*' can always absorb one more byte, so when a later element fails only the
 * most recent '*' needs to take one more byte and retry: earlier stars never need to move (the
 * classic single-backtrack-point argument). Everything else matches exactly one byte.
 *
 * The compiled form: the pattern's automaton has one state per count of elements matched, a
 * transition i -> i + 1 on the bytes element i accepts and a self-loop on any byte at each
 * position a '*' stands; all its states are simulated at once, one bit each (Shift-And,
 * Baeza-Yates and Gonnet), with a table of the states each byte class may enter. Both read
 * patterns through the same element and bracket readers. */
#include "glob.h"

#include <string.h>

/* Returned for a pattern that fnmatch calls malformed (a trailing '\'): it matches nothing. */
#define GLOB_INVALID (-1)

/* One end of a range, or a lone member: a byte, or "\x" for x. Advances *q past it. */
static unsigned char bracket_byte(const char **q)
{
    if (**q == '\\' && (*q)[1] != '\0') {
        (*q)++;
    }
    return (unsigned char)*(*q)++;
}

static void set_add(uint64_t set[4], unsigned c)
{
    set[c >> 6] |= UINT64_C(1) << (c & 63);
}

static bool set_has(const uint64_t set[4], unsigned c)
{
    return (set[c >> 6] >> (c & 63)) & 1;
}

/* A bracket expression at p (just after '['): returns its length up to and including ']' and
 * fills set with the bytes it accepts (negation applied), or returns 0 when it has no closing
 * ']' (the '[' is then a literal byte). The one reader of brackets, for both matchers. */
static int bracket_set(const char *p, uint64_t set[4])
{
    const char *q = p;
    bool negate = *q == '!' || *q == '^';
    memset(set, 0, 4 * sizeof set[0]);
    q += negate;
    for (bool first = true; *q != '\0' && (first || *q != ']'); first = false) {
        unsigned lo = bracket_byte(&q), hi = lo;
        if (q[0] == '-' && q[1] != ']' && q[1] != '\0') {
            q++;
            hi = bracket_byte(&q);
        }
        for (unsigned c = lo; c <= hi; c++) /* none for a reversed range such as z-a */
            set_add(set, c);
    }
    if (*q != ']') {
        return 0;
    }
    if (negate) {
        for (int i = 0; i < 4; i++)
            set[i] = ~set[i];
    }
    return (int)(q + 1 - p);
}

/* A bracket expression at p (just after '['): its length as bracket_set, and *matched for c. */
static int bracket_match(const char *p, unsigned char c, bool *matched)
{
    uint64_t set[4];
    int n = bracket_set(p, set);
    if (n != 0) {
        *matched = set_has(set, c);
    }
    return n;
}

/* One single-byte element at p against c: returns its length in the pattern, 0 for no match,
 * or GLOB_INVALID (p is never at '*' or at the end here). */
static int element_match(const char *p, unsigned char c)
{
    if (*p == '?') {
        return 1;
    }
    if (*p == '[') {
        bool matched = false;
        int n = bracket_match(p + 1, c, &matched);
        if (n != 0) {
            return matched ? n + 1 : 0;
        }
    } else if (*p == '\\') {
        /* a trailing '\' escapes nothing: fnmatch calls that malformed */
        return p[1] == '\0' ? GLOB_INVALID : (unsigned char)p[1] == c ? 2 : 0;
    }
    return (unsigned char)*p == c ? 1 : 0;
}

bool glob_match(const char *pattern, const char *name, size_t len)
{
    const char *p = pattern;
    const char *star = NULL; /* the pattern just after the last '*' seen */
    size_t star_at = 0;      /* the name byte that '*' would take next */
    size_t i = 0;
    while (i < len) {
        if (*p == '*') {
            while (*p == '*') {
                p++;
            }
            star = p;
            star_at = i;
            continue;
        }
        int n = *p != '\0' ? element_match(p, (unsigned char)name[i]) : 0;
        if (n == GLOB_INVALID) {
            return false;
        }
        if (n > 0) {
            p += n;
            i++;
        } else if (star != NULL) {
            p = star;
            i = ++star_at;
        } else {
            return false;
        }
    }
    while (*p == '*') {
        p++;
    }
    return *p == '\0';
}

/* ---- Compiled globs ---------------------------------------------------------------------- */

/* The bytes of names, in class order: byte names[k - 1] is class k; class 0 is every other
 * byte. */
static const char name_bytes[] =
    "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.:/-";

/* The class of each byte (0 for bytes outside the name charset), from name_bytes. */
static const uint8_t byte_class[256] = {
    ['A'] = 1,  ['B'] = 2,  ['C'] = 3,  ['D'] = 4,  ['E'] = 5,  ['F'] = 6,  ['G'] = 7,  ['H'] = 8,
    ['I'] = 9,  ['J'] = 10, ['K'] = 11, ['L'] = 12, ['M'] = 13, ['N'] = 14, ['O'] = 15, ['P'] = 16,
    ['Q'] = 17, ['R'] = 18, ['S'] = 19, ['T'] = 20, ['U'] = 21, ['V'] = 22, ['W'] = 23, ['X'] = 24,
    ['Y'] = 25, ['Z'] = 26, ['a'] = 27, ['b'] = 28, ['c'] = 29, ['d'] = 30, ['e'] = 31, ['f'] = 32,
    ['g'] = 33, ['h'] = 34, ['i'] = 35, ['j'] = 36, ['k'] = 37, ['l'] = 38, ['m'] = 39, ['n'] = 40,
    ['o'] = 41, ['p'] = 42, ['q'] = 43, ['r'] = 44, ['s'] = 45, ['t'] = 46, ['u'] = 47, ['v'] = 48,
    ['w'] = 49, ['x'] = 50, ['y'] = 51, ['z'] = 52, ['0'] = 53, ['1'] = 54, ['2'] = 55, ['3'] = 56,
    ['4'] = 57, ['5'] = 58, ['6'] = 59, ['7'] = 60, ['8'] = 61, ['9'] = 62, ['_'] = 63, ['.'] = 64,
    [':'] = 65, ['/'] = 66, ['-'] = 67,
};

_Static_assert(sizeof name_bytes - 1 == GLOB_CLASSES - 1, "67 name bytes, one class each");

/* One element at p (not '*', not the end) as the 256-bit set of bytes it accepts; returns its
 * length in the pattern, or GLOB_INVALID for a lone trailing '\'. */
static int element_set(const char *p, uint64_t set[4])
{
    memset(set, 0, 4 * sizeof set[0]);
    if (*p == '?') {
        memset(set, 0xff, 4 * sizeof set[0]);
        return 1;
    }
    if (*p == '\\') {
        if (p[1] == '\0')
            return GLOB_INVALID;
        set_add(set, (unsigned char)p[1]);
        return 2;
    }
    if (*p == '[') {
        int n = bracket_set(p + 1, set);
        if (n != 0)
            return n + 1;
        memset(set, 0, 4 * sizeof set[0]); /* no ']': a literal '[', not what was read so far */
    }
    set_add(set, (unsigned char)*p);
    return 1;
}

size_t glob_elements(const char *pattern)
{
    size_t n = 0;
    uint64_t set[4];
    for (const char *p = pattern; *p != '\0';) {
        if (*p == '*') {
            p++;
            continue;
        }
        int len = element_set(p, set);
        if (len == GLOB_INVALID)
            break;
        p += len;
        n++;
    }
    return n;
}

static void state_add(uint64_t w[2], unsigned i)
{
    w[i >> 6] |= UINT64_C(1) << (i & 63);
}

/* Whether element set accepts class k: its one byte for a name class; for class 0, every byte
 * outside the name charset (so only '?' and negated sets accept it). */
static bool accepts_class(const uint64_t set[4], unsigned k)
{
    if (k > 0)
        return set_has(set, (unsigned char)name_bytes[k - 1]);
    for (unsigned c = 0; c < 256; c++) {
        if (byte_class[c] == 0 && !set_has(set, c))
            return false;
    }
    return true;
}

int glob_compile(struct glob_prog *g, const char *pattern)
{
    memset(g, 0, sizeof *g);
    unsigned state = 0; /* elements so far */
    uint64_t set[4];
    for (const char *p = pattern; *p != '\0';) {
        if (*p == '*') {
            state_add(g->loop, state);
            p++;
            continue;
        }
        int len = element_set(p, set);
        if (len == GLOB_INVALID) {
            g->never = true;
            return 0;
        }
        if (state == GLOB_ELEMENTS_MAX)
            return -1;
        for (unsigned k = 0; k < GLOB_CLASSES; k++) {
            if (accepts_class(set, k))
                state_add(g->enter[k], state + 1);
        }
        state++;
        p += len;
    }
    g->elements = (uint8_t)state;
    state_add(g->accept, state);
    g->all = state == 0 && (g->loop[0] & 1);
    return 0;
}

bool glob_run(const struct glob_prog *g, const char *name, size_t len)
{
    if (g->never)
        return false;
    if (g->all)
        return true;
    uint64_t lo = 1, hi = 0; /* state 0: nothing matched yet */
    for (size_t i = 0; i < len; i++) {
        const uint64_t *e = g->enter[byte_class[(unsigned char)name[i]]];
        uint64_t nlo = ((lo << 1) & e[0]) | (lo & g->loop[0]);
        uint64_t nhi = (((hi << 1) | (lo >> 63)) & e[1]) | (hi & g->loop[1]);
        lo = nlo;
        hi = nhi;
        if ((lo | hi) == 0)
            return false; /* no state left: nothing later can match */
    }
    return ((lo & g->accept[0]) | (hi & g->accept[1])) != 0;
}

int glob_set_compile(struct glob_set *s, struct glob_prog *storage, const char *const *patterns,
                     size_t n)
{
    s->n = n;
    s->prog = storage;
    s->all = n == 0;
    for (size_t i = 0; i < n; i++) {
        if (glob_compile(&storage[i], patterns[i]) != 0)
            return -1;
        s->all |= storage[i].all;
    }
    return 0;
}

bool glob_set_run(const struct glob_set *s, const char *name, size_t len)
{
    if (s->all)
        return true;
    for (size_t i = 0; i < s->n; i++) {
        if (glob_run(&s->prog[i], name, len))
            return true;
    }
    return false;
}
