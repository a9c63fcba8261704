/* proto/glob.c: fnmatch(3)-compatible glob matching (flags 0) in O(pattern x name) steps.
 *
 * A '*' can always absorb one more byte, so when a later element fails only the most recent '*'
 * needs to take one more byte and retry: earlier stars never need to move (the classic
 * single-backtrack-point argument). Everything else matches exactly one byte. */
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

/* A bracket expression at p (just after '['): returns its length up to and including ']' and
 * sets *matched for c, or 0 when it has no closing ']' (the '[' is then a literal byte). */
static int bracket_match(const char *p, unsigned char c, bool *matched)
{
    const char *q = p;
    bool negate = *q == '!' || *q == '^';
    bool hit = false;
    q += negate;
    for (bool first = true; *q != '\0' && (first || *q != ']'); first = false) {
        unsigned char lo = bracket_byte(&q), hi = lo;
        if (q[0] == '-' && q[1] != ']' && q[1] != '\0') {
            q++;
            hi = bracket_byte(&q);
        }
        hit |= lo <= c && c <= hi;
    }
    if (*q != ']') {
        return 0;
    }
    *matched = hit != negate;
    return (int)(q + 1 - p);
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
