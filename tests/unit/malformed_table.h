/* tests/unit/malformed_table.h: the reader of the protocol's malformed-datagram table
 * (tests/fuzz/malformed.txt), for every test that replays it: the codec's (test_msg_malformed.c)
 * and the request path's (daemon/test_handle.c). Header-only; the including test defines
 * MALFORMED_TABLE (its path) and includes cmocka first. */
#ifndef ORIENT_MALFORMED_TABLE_H
#define ORIENT_MALFORMED_TABLE_H

#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef MALFORMED_TABLE
#error "MALFORMED_TABLE must name tests/fuzz/malformed.txt"
#endif

/* The request size limit the table is written for (its too_large cases): the daemon's replays
 * run with --max-request 4096, the codec's parse with it. */
#define MALFORMED_MAX_REQUEST 4096

#define TABLE_LINE_MAX 20000
#define DATAGRAM_MAX   200000

struct table_case {
    char code[32];
    char label[128];
    char *bytes;
    size_t len;
};

/* Decodes the datagram column: \xHH, \\ and \{N}c (see the table's header). Returns false for
 * a malformed escape. */
static bool decode(const char *s, char *out, size_t cap, size_t *len)
{
    size_t n = 0;
    while (*s) {
        if (*s != '\\') {
            if (n == cap)
                return false;
            out[n++] = *s++;
            continue;
        }
        s++;
        if (*s == '\\') {
            if (n == cap)
                return false;
            out[n++] = '\\';
            s++;
        } else if (*s == 'x' && s[1] && s[2]) {
            char hex[3] = {s[1], s[2], 0};
            char *end;
            long v = strtol(hex, &end, 16);
            if (*end != '\0' || n == cap)
                return false;
            out[n++] = (char)v;
            s += 3;
        } else if (*s == '{') {
            char *end;
            long count = strtol(s + 1, &end, 10);
            if (*end != '}' || end[1] == '\0' || count < 0 || (size_t)count > cap - n)
                return false;
            memset(out + n, end[1], (size_t)count);
            n += (size_t)count;
            s = end + 2;
        } else {
            return false;
        }
    }
    *len = n;
    return true;
}

/* Reads every case; returns the count (cases[] grows as needed, caller frees). */
static size_t load_table(struct table_case **cases)
{
    FILE *f = fopen(MALFORMED_TABLE, "r");
    assert_non_null(f);
    char *line = malloc(TABLE_LINE_MAX);
    char *buf = malloc(DATAGRAM_MAX);
    assert_non_null(line);
    assert_non_null(buf);
    size_t n = 0, cap = 0;
    *cases = NULL;
    while (fgets(line, TABLE_LINE_MAX, f)) {
        size_t l = strlen(line);
        assert_true(l > 0 && line[l - 1] == '\n'); /* no line longer than the buffer */
        line[--l] = '\0';
        if (l == 0 || line[0] == '#')
            continue;
        char *t1 = strchr(line, '\t');
        assert_non_null(t1);
        char *t2 = strchr(t1 + 1, '\t');
        assert_non_null(t2);
        *t1 = *t2 = '\0';
        if (n == cap) {
            cap = cap ? 2 * cap : 64;
            *cases = realloc(*cases, cap * sizeof **cases);
            assert_non_null(*cases);
        }
        struct table_case *c = &(*cases)[n++];
        snprintf(c->code, sizeof c->code, "%s", line);
        snprintf(c->label, sizeof c->label, "%s", t1 + 1);
        assert_true(decode(t2 + 1, buf, DATAGRAM_MAX, &c->len));
        c->bytes = malloc(c->len ? c->len : 1);
        assert_non_null(c->bytes);
        memcpy(c->bytes, buf, c->len);
    }
    fclose(f);
    free(line);
    free(buf);
    return n;
}

static void free_table(struct table_case *cases, size_t n)
{
    for (size_t i = 0; i < n; i++)
        free(cases[i].bytes);
    free(cases);
}

#endif /* ORIENT_MALFORMED_TABLE_H */
