/* proto/glob.h: matching object names against the globs of a list or subscribe filter.
 *
 * The syntax is fnmatch(3)'s with no flags, less what no object name needs: '*' matches any run
 * of bytes ('/' too), '?' one byte, '[...]' one byte of a set ('!' or '^' first negates it,
 * 'a-z' is a range, ']' first is a member), '\' escapes the next byte; a '[' without its ']'
 * is a literal '['. Inside a set '[' is an ordinary member: there are no POSIX classes
 * ("[:digit:]"), collating symbols or equivalence classes (names are [A-Za-z0-9_.:/-], so
 * "[0-9]" and "[A-Za-z]" say the same). A pattern ending in a lone '\' matches nothing.
 *
 * Unlike glibc's fnmatch, which backtracks and can take time exponential in the number of '*'
 * ("*a*a*a*a*b" against a long name), this matcher remembers only the last '*' and so takes at
 * most len(pattern) x len(name) steps: the daemon runs it on every list and keyframe, for
 * patterns anyone may send. */
#ifndef ORIENT_GLOB_H
#define ORIENT_GLOB_H

#include <stdbool.h>
#include <stddef.h>

/* True if the len bytes at name match the NUL-terminated pattern. Never reads past either; a
 * NUL byte inside name is matched like any other byte. */
bool glob_match(const char *pattern, const char *name, size_t len);

#endif /* ORIENT_GLOB_H */
