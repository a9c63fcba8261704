/* client/args.c: strict parsing of numbers, ORIENTATION options and smoothing settings (see
 * args.h). */
#include "args.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Only plain decimal notation: strtod alone would also take "inf", "nan", hex floats and
 * leading blanks, none of which a user means as an angle. */
static bool is_decimal_text(const char *s)
{
    bool digit = false;
    for (const char *p = s; *p; p++) {
        if (*p >= '0' && *p <= '9')
            digit = true;
        else if (!strchr("+-.eE", *p))
            return false;
    }
    return digit;
}

bool args_parse_double(const char *s, double *out)
{
    if (s == NULL || !is_decimal_text(s))
        return false;
    char *end = NULL;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end != '\0' || !isfinite(v))
        return false;
    /* ERANGE with a finite result is underflow to (almost) zero: harmless for angles. */
    *out = v;
    return true;
}

bool args_parse_u64(const char *s, uint64_t min, uint64_t max, uint64_t *out)
{
    if (s == NULL || *s == '\0')
        return false;
    for (const char *p = s; *p; p++) {
        if (*p < '0' || *p > '9')
            return false;
    }
    char *end = NULL;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno == ERANGE || *end != '\0' || v < min || v > max)
        return false;
    *out = (uint64_t)v;
    return true;
}

bool args_parse_setting(const char *opt, const char *s, double max, bool auto_ok,
                        enum msg_setting *kind, double *ms, char *err, size_t errcap)
{
    double v;
    if (s != NULL && strcmp(s, "default") == 0) {
        *kind = MSG_SETTING_DAEMON;
        return true;
    }
    if (s != NULL && auto_ok && strcmp(s, "auto") == 0) {
        *kind = MSG_SETTING_AUTO;
        return true;
    }
    if (!args_parse_double(s, &v) || !(v >= 0 && v <= max)) {
        snprintf(err, errcap, "%s: \"%.48s\" is not a number of milliseconds in 0..%.0f%s", opt,
                 s ? s : "", max, auto_ok ? ", auto or default" : " or default");
        return false;
    }
    *kind = MSG_SETTING_VALUE;
    *ms = v + 0.0; /* -0 is sent as 0 */
    return true;
}

int args_orient_arity(enum args_orient_form form)
{
    switch (form) {
    case ARGS_ORIENT_QUAT:
    case ARGS_ORIENT_AXIS_ANGLE:
        return 4;
    case ARGS_ORIENT_ROTVEC:
    case ARGS_ORIENT_EULER:
        return 3;
    case ARGS_ORIENT_NONE:
        break;
    }
    return 0;
}

const char *args_orient_option(enum args_orient_form form)
{
    switch (form) {
    case ARGS_ORIENT_QUAT:
        return "--quat";
    case ARGS_ORIENT_AXIS_ANGLE:
        return "--axis-angle";
    case ARGS_ORIENT_ROTVEC:
        return "--rotvec";
    case ARGS_ORIENT_EULER:
        return "--euler";
    case ARGS_ORIENT_NONE:
        break;
    }
    return "(none)";
}

bool args_orient_numbers(struct args_orient *o, enum args_orient_form form, const char *const *vals,
                         char *err, size_t errcap)
{
    int n = args_orient_arity(form);
    if (n == 0) {
        snprintf(err, errcap, "no orientation form given");
        return false;
    }
    for (int i = 0; i < n; i++) {
        if (!args_parse_double(vals[i], &o->v[i])) {
            snprintf(err, errcap, "%s: \"%.48s\" is not a finite decimal number",
                     args_orient_option(form), vals[i] ? vals[i] : "");
            return false;
        }
    }
    o->form = form;
    return true;
}

bool args_euler_order(const char *opt, const char *seq, char order[4], char *err, size_t errcap)
{
    if (!quat_euler_seq_valid(seq)) {
        snprintf(err, errcap,
                 "%s: \"%.48s\" is not an Euler sequence (one of XYZ XZY YXZ YZX ZXY ZYX XYX "
                 "XZX YXY YZY ZXZ ZYZ, lower-case for extrinsic)",
                 opt, seq ? seq : "");
        return false;
    }
    memcpy(order, seq, 3);
    order[3] = '\0';
    return true;
}

double args_deg_to_rad(double deg)
{
    return deg * QUAT_DEG_TO_RAD;
}

double args_rad_to_deg(double rad)
{
    return rad * QUAT_RAD_TO_DEG;
}

bool args_orient_to_quat(const struct args_orient *o, quat *out, char *err, size_t errcap)
{
    double k = o->deg ? QUAT_DEG_TO_RAD : 1.0;
    vec3 v = {o->v[0], o->v[1], o->v[2]};
    switch (o->form) {
    case ARGS_ORIENT_QUAT:
        *out = (quat){o->v[0], o->v[1], o->v[2], o->v[3]};
        return true;
    case ARGS_ORIENT_AXIS_ANGLE:
        /* quat_from_axis_angle maps a zero axis to identity; the protocol calls a zero axis
         * with a non-zero angle bad_orientation, so refuse it here rather than send identity. */
        if (vec3_norm(v) < 1e-9 && o->v[3] != 0.0) {
            snprintf(err, errcap, "--axis-angle: the axis has length zero");
            return false;
        }
        *out = quat_from_axis_angle(v, o->v[3] * k);
        return true;
    case ARGS_ORIENT_ROTVEC:
        *out = quat_from_rotvec(vec3_scale(v, k));
        return true;
    case ARGS_ORIENT_EULER:
        if (!quat_from_euler(o->order[0] ? o->order : "ZYX", vec3_scale(v, k), out)) {
            snprintf(err, errcap, "--euler: cannot convert with order \"%s\"", o->order);
            return false;
        }
        return true;
    case ARGS_ORIENT_NONE:
        break;
    }
    snprintf(err, errcap, "no orientation given (--quat, --axis-angle, --rotvec or --euler)");
    return false;
}
