/* proto/glob.h: matching object names against the globs of a list or subscribe filter.
 *
 * The syntax is fnmatch(3)'s with no flags, less what no object name needs: '*' matches any run
 * of bytes ('/' too), '?' one byte, '[...]' one byte of a set ('!' or '^' first negates it,
 * 'a-z' is a range, ']' first is a member), '\' escapes the next byte; a '[' without its ']'
 * is a literal '['. Inside a set '[' is an ordinary member: there are no POSIX classes
 * ("[:digit:]"), collating symbols or equivalence classes (names are [A-Za-z0-9_.:/-], so
 * "[0-9]" and "[A-Za-z]" say the same). A pattern ending in a lone '\' matches nothing.
 *
 * Two matchers with the same answers. glob_match, the reference, remembers only the last '*' and
 * so takes at most len(pattern) x len(name) steps (glibc's fnmatch backtracks and can take time
 * exponential in the number of '*': "*a*a*a*a*b" against a long name). glob_compile turns a
 * pattern into a glob_prog once, when it is received, and glob_run then costs one table load and
 * a few word operations per byte of the name, however the pattern is written: a bit-parallel
 * simulation of the pattern's automaton (Shift-And, with '*' as a self-loop), whose states are
 * the pattern's single-byte elements. glob_set is the union of a filter's globs. The daemon
 * compiles every glob it matches: a peer chooses the patterns. */
#ifndef ORIENT_GLOB_H
#define ORIENT_GLOB_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* True if the len bytes at name match the NUL-terminated pattern. Never reads past either; a
 * NUL byte inside name is matched like any other byte. */
bool glob_match(const char *pattern, const char *name, size_t len);

/* ---- Compiled globs ---------------------------------------------------------------------- */

/* Single-byte elements (a literal, '?' or a set; '*' is not one) a compiled glob may have. Each
 * element consumes one byte, and a name has at most 64 (MSG_NAME_MAX), so a glob with more
 * could never match a name: the protocol refuses it (bad_value). */
#define GLOB_ELEMENTS_MAX 64
/* The byte classes of a program: one for every byte outside the name charset, and one for each
 * of the 67 bytes a name may hold ([A-Za-z0-9_.:/-]). */
#define GLOB_CLASSES 68

/* A compiled glob: state i (bit i of a 128-bit set, two words) means "i elements matched". */
struct glob_prog {
    uint64_t enter[GLOB_CLASSES][2]; /* bit i + 1 set if element i accepts a byte of the class */
    uint64_t loop[2];                /* states a '*' keeps on any byte */
    uint64_t accept[2];              /* the state after the last element */
    uint8_t elements;
    bool never; /* a pattern ending in a lone '\': matches nothing, as glob_match */
    bool all;   /* only stars: matches every name */
};

/* The number of single-byte elements of the NUL-terminated pattern (its length when it has no
 * '*', '[...]' or escape). */
size_t glob_elements(const char *pattern);

/* Compiles the NUL-terminated pattern into *g. 0, or -1 (g unusable) when it has more than
 * GLOB_ELEMENTS_MAX elements. The program is about 1.1 KB and holds no pointer; compiling costs
 * O(pattern length x 256). */
int glob_compile(struct glob_prog *g, const char *pattern);

/* True if the len bytes at name match the compiled glob: for names (msg_name_valid) the same
 * answer as glob_match; a byte outside the name charset matches only '?' and negated sets. At
 * most len steps of a table load and six word operations, stopping early at a mismatch. */
bool glob_run(const struct glob_prog *g, const char *name, size_t len);

/* A filter: the union of compiled globs, in storage the caller owns (n programs). */
struct glob_set {
    size_t n;               /* 0: every name */
    bool all;               /* no glob, or one of them matches every name */
    struct glob_prog *prog; /* borrowed: n programs */
};

/* Compiles the n NUL-terminated patterns into *s, using storage (room for n programs, borrowed
 * for the life of the set). 0, or -1 if one of them does not compile (glob_compile). */
int glob_set_compile(struct glob_set *s, struct glob_prog *storage, const char *const *patterns,
                     size_t n);

/* True if the name matches any glob of the set (or the set is empty). */
bool glob_set_run(const struct glob_set *s, const char *name, size_t len);

#endif /* ORIENT_GLOB_H */
