/* client/output.c: number and orientation printing for orientctl (see output.h). */
#include "output.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

size_t out_num(char buf[OUT_NUM_MAX], double v)
{
    if (isnan(v))
        return (size_t)snprintf(buf, OUT_NUM_MAX, "nan");
    if (isinf(v))
        return (size_t)snprintf(buf, OUT_NUM_MAX, v < 0 ? "-inf" : "inf");
    /* The fewest significant digits that read back as v (17 always do)... */
    int digits = 17;
    for (int p = 1; p < 17; p++) {
        snprintf(buf, OUT_NUM_MAX, "%.*e", p - 1, v);
        if (strtod(buf, NULL) == v) {
            digits = p;
            break;
        }
    }
    /* ...written without an exponent where %g allows (90, not 9e+01). */
    int exp10 = v == 0 ? 0 : (int)floor(log10(fabs(v)));
    if (exp10 >= 0 && exp10 < 17 && digits <= exp10)
        digits = exp10 + 1;
    int n = snprintf(buf, OUT_NUM_MAX, "%.*g", digits, v);
    if (strtod(buf, NULL) != v) /* log10 rounding at a power of ten: be safe */
        n = snprintf(buf, OUT_NUM_MAX, "%.17g", v);
    return (size_t)n;
}

void out_nums(FILE *f, const double *v, size_t n, int width)
{
    char buf[OUT_NUM_MAX];
    for (size_t i = 0; i < n; i++) {
        out_num(buf, v[i]);
        const char *sep = i ? " " : "";
        if (width > 0) {
            bool last = i + 1 == n;
            const char *sign = buf[0] == '-' ? "" : " ";
            int pad = last ? 0 : width - (int)strlen(sign);
            fprintf(f, "%s%s%-*s", sep, sign, pad, buf);
        } else {
            fprintf(f, "%s%s", sep, buf);
        }
    }
}

void out_nums_padded(FILE *f, const double *v, size_t n, int width)
{
    char buf[OUT_NUM_MAX];
    if (n == 0)
        return;
    out_nums(f, v, n, width);
    int used = (int)out_num(buf, v[n - 1]) + (buf[0] == '-' ? 0 : 1); /* out_nums' sign space */
    if (used < width)
        fprintf(f, "%*s", width - used, "");
}

void out_vec3(FILE *f, vec3 v, int width)
{
    double c[3] = {v.x, v.y, v.z};
    out_nums(f, c, 3, width);
}

void out_quat(FILE *f, quat q, int width)
{
    double v[4] = {q.w, q.x, q.y, q.z};
    out_nums(f, v, 4, width);
}

bool out_euler(FILE *f, const char *seq, quat q, bool deg, int width)
{
    vec3 a;
    if (!quat_to_euler(seq, q, &a, NULL))
        return false;
    double k = deg ? QUAT_RAD_TO_DEG : 1.0;
    double v[3] = {a.x * k, a.y * k, a.z * k};
    out_nums(f, v, 3, width);
    return true;
}

void out_axis_angle(FILE *f, quat q, bool deg)
{
    vec3 axis;
    double angle;
    quat_to_axis_angle(q, &axis, &angle);
    double v[4] = {axis.x, axis.y, axis.z, deg ? angle * QUAT_RAD_TO_DEG : angle};
    out_nums(f, v, 4, 0);
}

/* Length of the valid UTF-8 sequence at s (n bytes left), or 0 (RFC 3629: no overlong forms,
 * no surrogates, nothing above U+10FFFF). */
static size_t utf8_len(const unsigned char *s, size_t n)
{
    unsigned char c = s[0];
    size_t len = c >= 0xF0 && c <= 0xF4 ? 4 : c >= 0xE0 ? 3 : c >= 0xC2 && c < 0xE0 ? 2 : 0;
    if (len == 0 || n < len)
        return 0;
    unsigned char lo = c == 0xE0 ? 0xA0 : c == 0xF0 ? 0x90 : 0x80;
    unsigned char hi = c == 0xED ? 0x9F : c == 0xF4 ? 0x8F : 0xBF;
    if (s[1] < lo || s[1] > hi)
        return 0;
    for (size_t i = 2; i < len; i++) {
        if (s[i] < 0x80 || s[i] > 0xBF)
            return 0;
    }
    return len;
}

/* out_text's escaping; a backslash is doubled only for free text (JSON has escaped its own). */
static void put_escaped(FILE *f, const char *s, size_t len, bool double_backslash)
{
    const unsigned char *u = (const unsigned char *)s;
    for (size_t i = 0; i < len;) {
        unsigned char c = u[i];
        if (c == '\\' && double_backslash) {
            fputs("\\\\", f);
            i++;
        } else if (c < 0x20 || c == 0x7f) {
            fprintf(f, "\\x%02x", c);
            i++;
        } else if (c < 0x80) {
            fputc(c, f);
            i++;
        } else {
            size_t k = utf8_len(u + i, len - i);
            if (k == 0) {
                fprintf(f, "\\x%02x", c);
                i++;
            } else if (k == 2 && c == 0xC2 && u[i + 1] <= 0x9F) { /* U+0080..U+009F */
                fprintf(f, "\\u%04x", u[i + 1]);
                i += 2;
            } else {
                fwrite(u + i, 1, k, f);
                i += k;
            }
        }
    }
}

void out_text(FILE *f, const char *s, size_t len)
{
    put_escaped(f, s, len, true);
}

void out_raw_line(FILE *f, const char *buf, size_t len)
{
    /* JSON text stays JSON: its own escapes pass through, only terminal controls are escaped
     * (a valid JSON reply has none outside strings, and none raw inside them). */
    put_escaped(f, buf, len, false);
    fputc('\n', f);
}

bool out_json_line(FILE *f, cJSON *item)
{
    if (!item)
        return false;
    char *s = cJSON_PrintUnformatted(item);
    cJSON_Delete(item);
    if (!s)
        return false;
    fputs(s, f);
    fputc('\n', f);
    cJSON_free(s);
    return true;
}

cJSON *out_json_quat(quat q)
{
    double v[4] = {q.w, q.x, q.y, q.z};
    return cJSON_CreateDoubleArray(v, 4);
}

cJSON *out_json_vec3(vec3 v)
{
    double c[3] = {v.x, v.y, v.z};
    return cJSON_CreateDoubleArray(c, 3);
}
