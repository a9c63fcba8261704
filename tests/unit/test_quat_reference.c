/* test_quat_reference.c: proto/quat.c against known values from scipy.spatial.transform.Rotation,
 * read at run time from tests/data/quat_reference.txt (made by tests/data/gen_quat_reference.py;
 * the format is in its docstring), each checked to 1e-12. Needs no scipy to run. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "quat.h"

#ifndef ORIENT_TEST_DATA_DIR
#error "ORIENT_TEST_DATA_DIR must name tests/data (set in tests/unit/quat.cmake)"
#endif

static const char *const TABLE = ORIENT_TEST_DATA_DIR "/quat_reference.txt";
static const double TOL = 1e-12;
static const double PI = 3.14159265358979323846;
enum { MAX_NUMBERS = 24, LINE_MAX_LEN = 1024 };

/* One line of the table: its keyword, an optional Euler sequence, and its numbers. */
typedef struct {
    char kind[16];
    char seq[8];
    double v[MAX_NUMBERS];
    int n;
} ref_case;

/* The worst error seen per kind, and how many cases were checked. */
typedef struct {
    const char *kind;
    int expect_n; /* numbers per line */
    bool has_seq;
    int count;
    double worst;
} kind_stats;

static kind_stats KINDS_TEMPLATE[] = {
    {"euler", 7, true, 0, 0.0},        {"to_euler", 7, true, 0, 0.0},
    {"to_matrix", 13, false, 0, 0.0},  {"from_matrix", 13, false, 0, 0.0},
    {"from_rotvec", 7, false, 0, 0.0}, {"to_rotvec", 7, false, 0, 0.0},
    {"apply", 10, false, 0, 0.0},      {"compose", 12, false, 0, 0.0},
    {"slerp", 13, false, 0, 0.0},      {"angle", 9, false, 0, 0.0},
};
enum { N_KINDS = sizeof KINDS_TEMPLATE / sizeof KINDS_TEMPLATE[0] };

static quat q_at(const double *v)
{
    return (quat){v[0], v[1], v[2], v[3]};
}

static vec3 v_at(const double *v)
{
    return (vec3){v[0], v[1], v[2]};
}

static double max_abs_diff(const double *a, const double *b, int n)
{
    double m = 0.0;
    for (int i = 0; i < n; i++) {
        m = fmax(m, fabs(a[i] - b[i]));
    }
    return m;
}

/* Component distance between two quaternions for the same rotation, q and -q alike. */
static double quat_diff(quat a, quat b)
{
    double pa[4] = {a.w, a.x, a.y, a.z}, pb[4] = {b.w, b.x, b.y, b.z};
    double nb[4] = {-b.w, -b.x, -b.y, -b.z};
    return fmin(max_abs_diff(pa, pb, 4), max_abs_diff(pa, nb, 4));
}

static double vec_diff(vec3 a, vec3 b)
{
    double pa[3] = {a.x, a.y, a.z}, pb[3] = {b.x, b.y, b.z};
    return max_abs_diff(pa, pb, 3);
}

static bool parse_line(char *line, ref_case *c)
{
    char *save = NULL;
    char *tok = strtok_r(line, " \t\r\n", &save);
    if (tok == NULL || tok[0] == '#' || strlen(tok) >= sizeof c->kind) {
        return false;
    }
    strcpy(c->kind, tok);
    c->seq[0] = '\0';
    c->n = 0;
    while ((tok = strtok_r(NULL, " \t\r\n", &save)) != NULL) {
        char *end;
        double x = strtod(tok, &end);
        if (*end != '\0') { /* the Euler sequence is the only word after the keyword */
            assert_true(c->n == 0 && c->seq[0] == '\0' && strlen(tok) < sizeof c->seq);
            strcpy(c->seq, tok);
            continue;
        }
        assert_true(c->n < MAX_NUMBERS);
        c->v[c->n++] = x;
    }
    return true;
}

/* The error of orientd's answer for one case, in the units of the case (components, radians). */
static double check_case(const ref_case *c)
{
    const double *v = c->v;
    if (strcmp(c->kind, "euler") == 0) {
        quat q;
        assert_true(quat_from_euler(c->seq, v_at(v), &q));
        /* our own angles of scipy's rotation give it back, at and near gimbal lock too, to within
         * what setting the third angle to 0 at the flag may move it (quat.h) */
        vec3 e;
        quat back;
        assert_true(quat_to_euler(c->seq, q_at(v + 3), &e, NULL));
        assert_true(quat_from_euler(c->seq, e, &back));
        assert_true(quat_angle(back, q_at(v + 3)) <= 2.5 * QUAT_GIMBAL_EPS);
        return quat_diff(q, q_at(v + 3));
    }
    if (strcmp(c->kind, "to_euler") == 0) {
        vec3 e;
        bool lock = true;
        assert_true(quat_to_euler(c->seq, q_at(v), &e, &lock));
        assert_false(lock);
        double d[3] = {remainder(e.x - v[4], 2 * PI), e.y - v[5], remainder(e.z - v[6], 2 * PI)};
        double zero[3] = {0, 0, 0};
        return max_abs_diff(d, zero, 3);
    }
    if (strcmp(c->kind, "to_matrix") == 0) {
        mat3 m = quat_to_mat3(q_at(v));
        return max_abs_diff(&m.m[0][0], v + 4, 9);
    }
    if (strcmp(c->kind, "from_matrix") == 0) {
        mat3 m;
        memcpy(m.m, v, sizeof m.m);
        return quat_diff(quat_from_mat3(m), q_at(v + 9));
    }
    if (strcmp(c->kind, "from_rotvec") == 0) {
        return quat_diff(quat_from_rotvec(v_at(v)), q_at(v + 3));
    }
    if (strcmp(c->kind, "to_rotvec") == 0) {
        return vec_diff(quat_to_rotvec(q_at(v)), v_at(v + 4));
    }
    if (strcmp(c->kind, "apply") == 0) {
        double scale = fmax(1.0, vec3_norm(v_at(v + 4))); /* relative for long vectors */
        return vec_diff(quat_rotate(q_at(v), v_at(v + 4)), v_at(v + 7)) / scale;
    }
    if (strcmp(c->kind, "compose") == 0) {
        return quat_diff(quat_mul(q_at(v), q_at(v + 4)), q_at(v + 8));
    }
    if (strcmp(c->kind, "slerp") == 0) {
        return quat_diff(quat_slerp(q_at(v), q_at(v + 4), v[8]), q_at(v + 9));
    }
    if (strcmp(c->kind, "angle") == 0) {
        return fabs(quat_angle(q_at(v), q_at(v + 4)) - v[8]);
    }
    fail_msg("unknown kind %s in %s", c->kind, TABLE);
    return INFINITY;
}

static void every_scipy_reference_case_agrees_to_1e_12(void **state)
{
    (void)state;
    kind_stats kinds[N_KINDS];
    memcpy(kinds, KINDS_TEMPLATE, sizeof kinds);
    FILE *f = fopen(TABLE, "r");
    if (f == NULL) {
        fail_msg("cannot open %s", TABLE);
    }
    char line[LINE_MAX_LEN];
    int lineno = 0, failures = 0;
    while (fgets(line, sizeof line, f) != NULL) {
        lineno++;
        ref_case c;
        if (!parse_line(line, &c)) {
            continue;
        }
        kind_stats *k = NULL;
        for (int i = 0; i < N_KINDS; i++) {
            k = strcmp(kinds[i].kind, c.kind) == 0 ? &kinds[i] : k;
        }
        if (k == NULL || c.n != k->expect_n || k->has_seq != (c.seq[0] != '\0')) {
            fclose(f);
            fail_msg("%s:%d: malformed %s case", TABLE, lineno, c.kind);
        }
        double err = check_case(&c);
        k->count++;
        k->worst = fmax(k->worst, err);
        if (!(err <= TOL)) {
            print_error("%s:%d: %s %s off by %.3g\n", TABLE, lineno, c.kind, c.seq, err);
            failures++;
        }
    }
    fclose(f);
    int total = 0;
    for (int i = 0; i < N_KINDS; i++) {
        print_message("%-12s %4d cases, worst error %.3g\n", kinds[i].kind, kinds[i].count,
                      kinds[i].worst);
        assert_true(kinds[i].count >= 100); /* a truncated table must not pass */
        total += kinds[i].count;
    }
    print_message("%d reference cases checked, %d over %g\n", total, failures, TOL);
    assert_int_equal(failures, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(every_scipy_reference_case_agrees_to_1e_12),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
