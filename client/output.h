/* client/output.h: how orientctl prints: numbers that round-trip, quaternions, Euler angles
 * and axis-angle in human form, and JSON lines for --json.
 *
 * Human output is stable, documented in each command's --help, and whitespace-separated so
 * scripts can split it. Numbers are the shortest text that strtod reads back to the same
 * double (at most 17 significant digits); non-negative ones get a leading space in aligned
 * columns so signs line up. JSON output is one object per line (NDJSON) built with cJSON,
 * whose numbers also round-trip. */
#ifndef ORIENT_CLIENT_OUTPUT_H
#define ORIENT_CLIENT_OUTPUT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#include <cjson/cJSON.h>

#include "quat.h"

/* Room for any number out_num writes ("-1.2345678901234567e-308" is 24 bytes) plus NUL. */
#define OUT_NUM_MAX 32
/* Column width of a number in aligned output: " -0.1234567891" (a frame's 10 decimals). */
#define OUT_NUM_WIDTH 14

/* Writes the shortest decimal text of v that reads back as v (NUL-terminated) and returns its
 * length. NaN and infinities are written as "nan", "inf", "-inf". */
size_t out_num(char buf[OUT_NUM_MAX], double v);

/* Prints n numbers separated by one space; with width > 0 each is padded to width and a
 * non-negative one starts with a space (aligned columns). No newline. */
void out_nums(FILE *f, const double *v, size_t n, int width);

/* As out_nums with width > 0, but the last number is padded to width too: for a group of
 * aligned columns that more columns follow on the same line. */
void out_nums_padded(FILE *f, const double *v, size_t n, int width);

/* Prints "W X Y Z" of q (see out_nums). */
void out_quat(FILE *f, quat q, int width);

/* Prints "X Y Z" of v (see out_nums). */
void out_vec3(FILE *f, vec3 v, int width);

/* Prints the Euler angles of q in sequence seq ("A B C", radians or degrees). Returns false
 * (printing nothing) if seq is unknown or q is zero. */
bool out_euler(FILE *f, const char *seq, quat q, bool deg, int width);

/* Prints "X Y Z ANGLE" of q's axis-angle (angle in [0, pi], or degrees). */
void out_axis_angle(FILE *f, quat q, bool deg);

/* Prints len bytes as one line (the datagram as received, for --json), its controls escaped as
 * out_text does but its backslashes as they are, so that a JSON reply prints as the same JSON. */
void out_raw_line(FILE *f, const char *buf, size_t len);

/* Prints text from the network so that it cannot drive a terminal: C0 controls and DEL as \xHH,
 * C1 controls (U+0080..U+009F) as \uHHHH, a byte that is not part of valid UTF-8 as \xHH, and a
 * backslash as \\; everything else as it is. */
void out_text(FILE *f, const char *s, size_t len);

/* Prints item as one unformatted JSON line and frees it (NULL: prints nothing, returns false:
 * cJSON ran out of memory). */
bool out_json_line(FILE *f, cJSON *item);

/* A cJSON array [w, x, y, z], or NULL when out of memory. */
cJSON *out_json_quat(quat q);

/* A cJSON array [x, y, z], or NULL when out of memory. */
cJSON *out_json_vec3(vec3 v);

#endif /* ORIENT_CLIENT_OUTPUT_H */
