/* client/args.h: orientctl's argument values: strict number parsing, the ORIENTATION forms
 * of set/rotate (--quat, --axis-angle, --rotvec, --euler with --order and --deg), turned into
 * the quaternion the codec sends, and the object's own smoothing settings (--tau-ms,
 * --delay-ms).
 *
 * Everything here is pure (no I/O, no allocation), so the unit tests can drive it, and every
 * failure comes back as a static one-line message naming the problem, so that invalid numbers
 * and unknown Euler orders are caught before anything is sent. */
#ifndef ORIENT_CLIENT_ARGS_H
#define ORIENT_CLIENT_ARGS_H

#include <stdbool.h>
#include <stdint.h>

#include <stddef.h>

#include "msg.h"
#include "quat.h"

/* Room for one error message: the option, the offending value (cut to 48 bytes) and why. */
#define ARGS_ERR_MAX 160

/* The ORIENTATION form given on the command line. */
enum args_orient_form {
    ARGS_ORIENT_NONE = 0,
    ARGS_ORIENT_QUAT,       /* --quat W X Y Z */
    ARGS_ORIENT_AXIS_ANGLE, /* --axis-angle X Y Z ANGLE */
    ARGS_ORIENT_ROTVEC,     /* --rotvec X Y Z (length = angle) */
    ARGS_ORIENT_EULER       /* --euler A B C [--order SEQ] */
};

/* An ORIENTATION as typed: the form, its numbers in command-line order, the Euler sequence
 * (default "ZYX") and whether angles are in degrees. */
struct args_orient {
    enum args_orient_form form;
    double v[4];
    char order[4]; /* NUL-terminated; one of the 24 sequences of quat_euler_seq_valid */
    bool deg;
};

/* A finite decimal number (e.g. "-0.5", "1e-3"): true and *out set. Empty strings, trailing
 * bytes, hex, "inf", "nan" and values that overflow to infinity are false. */
bool args_parse_double(const char *s, double *out);

/* A decimal integer in [min, max] without sign or trailing bytes: true and *out set. */
bool args_parse_u64(const char *s, uint64_t min, uint64_t max, uint64_t *out);

/* Parses the args_orient_arity(form) numbers of an ORIENTATION option into o and sets o->form.
 * False with a message in err (e.g. `--quat: "x" is not a number`) if one is not a number. */
bool args_orient_numbers(struct args_orient *o, enum args_orient_form form, const char *const *vals,
                         char *err, size_t errcap);

/* Checks that seq is one of the 24 Euler sequences (e.g. "ZYX", "xyz") and copies it to order
 * (4 bytes). False with a message in err otherwise; opt names the option for the message. */
bool args_euler_order(const char *opt, const char *seq, char order[4], char *err, size_t errcap);

/* The quaternion o stands for (w-first; for --quat as typed, not normalized: the daemon
 * normalizes and answers zero_quaternion for a zero one). Angles are radians unless o->deg.
 * False with a message in err for what cannot be sent as a quaternion: no form, or a zero axis
 * with a non-zero angle (the protocol's bad_orientation). */
bool args_orient_to_quat(const struct args_orient *o, quat *out, char *err, size_t errcap);

/* One of an object's own smoothing settings as typed (--tau-ms, --delay-ms): a finite decimal
 * number of milliseconds in [0, max] (*kind MSG_SETTING_VALUE, *ms the number; -0 is 0),
 * "default" (MSG_SETTING_DAEMON: sent as null, back to the daemon's flag) or, where auto_ok,
 * "auto" (MSG_SETTING_AUTO). False with a message in err naming opt otherwise (e.g.
 * `--tau-ms: "-1" is not a number of milliseconds in 0..3600000 or default`); *kind and *ms
 * are then untouched. */
bool args_parse_setting(const char *opt, const char *s, double max, bool auto_ok,
                        enum msg_setting *kind, double *ms, char *err, size_t errcap);

/* The number of values each ORIENTATION option takes (0 for ARGS_ORIENT_NONE). */
int args_orient_arity(enum args_orient_form form);

/* The option name of a form, e.g. "--axis-angle". */
const char *args_orient_option(enum args_orient_form form);

/* Degrees to radians and back, exact for the multiples of 90 that matter in tests. */
double args_deg_to_rad(double deg);
double args_rad_to_deg(double rad);

#endif /* ORIENT_CLIENT_ARGS_H */
