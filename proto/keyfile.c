/* proto/keyfile.c: reading key files and permissions (see keyfile.h). */
#include "keyfile.h"

#include <errno.h>
#include <fcntl.h>
#include <sodium.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

bool keyfile_parse_perm(const char *s, size_t len, struct keyfile_perm *out, const char **why)
{
    memset(out, 0, sizeof *out);
    if (len == 5 && memcmp(s, "admin", 5) == 0) {
        out->kind = KEYFILE_ADMIN;
        return true;
    }
    size_t prefix;
    if (len > 5 && memcmp(s, "read:", 5) == 0) {
        out->kind = KEYFILE_READ;
        prefix = 5;
    } else if (len > 6 && memcmp(s, "write:", 6) == 0) {
        out->kind = KEYFILE_WRITE;
        prefix = 6;
    } else {
        *why = "a permission is read:GLOB, write:GLOB or admin";
        return false;
    }
    if (!msg_glob_valid(s + prefix, len - prefix, why))
        return false;
    memcpy(out->glob, s + prefix, len - prefix);
    out->glob[len - prefix] = '\0';
    return true;
}

static bool is_sep(char c)
{
    return c == ' ' || c == '\t' || c == ',';
}

bool keyfile_parse_perms(const char *s, struct keyfile_perms *perms, char *err, size_t errcap)
{
    for (const char *p = s; *p != '\0';) {
        while (is_sep(*p))
            p++;
        size_t n = 0;
        while (p[n] != '\0' && !is_sep(p[n]))
            n++;
        if (n == 0)
            break;
        const char *why = NULL;
        if (perms->n == KEYFILE_PERMS_MAX) {
            snprintf(err, errcap, "more than %d permissions", KEYFILE_PERMS_MAX);
            return false;
        }
        if (!keyfile_parse_perm(p, n, &perms->p[perms->n], &why)) {
            snprintf(err, errcap, "\"%.*s\": %s", (int)(n > 64 ? 64 : n), p, why);
            return false;
        }
        perms->n++;
        p += n;
    }
    return true;
}

/* The next field of a line (spaces and tabs separate): *s advances past it; length 0 at the end. */
static size_t next_field(const char **s, const char **field)
{
    const char *p = *s;
    while (*p == ' ' || *p == '\t')
        p++;
    size_t n = 0;
    while (p[n] != '\0' && p[n] != ' ' && p[n] != '\t')
        n++;
    *field = p;
    *s = p + n;
    return n;
}

/* Parses one line (NUL-terminated, comment cut) into *e; false with *why if it is malformed. */
static bool parse_line(const char *line, struct keyfile_entry *e, const char **why)
{
    const char *p = line, *f;
    memset(e, 0, sizeof *e);
    size_t n = next_field(&p, &f);
    if (!auth_name_valid(f, n)) {
        *why = "the name must be 1 to 32 of A-Z a-z 0-9 _ . -";
        return false;
    }
    memcpy(e->name, f, n);
    n = next_field(&p, &f);
    if (!auth_secret_from_hex(f, n, e->secret)) {
        *why = "the secret must be 64 hex digits (orientctl keygen prints a key line)";
        return false;
    }
    while ((n = next_field(&p, &f)) > 0) {
        if (e->perms.n == KEYFILE_PERMS_MAX) {
            *why = "more than 16 permissions";
            return false;
        }
        if (!keyfile_parse_perm(f, n, &e->perms.p[e->perms.n], why))
            return false;
        e->perms.n++;
    }
    if (e->perms.n == 0) {
        *why = "a key needs at least one permission (read:GLOB, write:GLOB or admin)";
        return false;
    }
    return true;
}

/* Opens path for reading and refuses it when group or others may read or write it. */
static FILE *open_private(const char *path, char *err, size_t errcap)
{
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        snprintf(err, errcap, "%.200s: %s", path, strerror(errno));
        return NULL;
    }
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        snprintf(err, errcap, "%.200s: not a regular file", path);
        close(fd);
        return NULL;
    }
    if (st.st_mode & (S_IRGRP | S_IWGRP | S_IROTH | S_IWOTH)) {
        snprintf(err, errcap, "%.200s: readable or writable by group or others (chmod 600 it)",
                 path);
        close(fd);
        return NULL;
    }
    FILE *f = fdopen(fd, "r");
    if (f == NULL) {
        snprintf(err, errcap, "%.200s: %s", path, strerror(errno));
        close(fd);
    }
    return f;
}

/* Reads the entries of f into a growing array; -1 with err on the first bad line. */
static int read_entries(FILE *f, const char *path, struct keyfile_entry **out, size_t *count,
                        char *err, size_t errcap)
{
    char line[KEYFILE_LINE_MAX + 2];
    size_t n = 0, cap = 0;
    struct keyfile_entry *v = NULL;
    int rc = 0;
    for (unsigned lineno = 1; rc == 0 && fgets(line, sizeof line, f) != NULL; lineno++) {
        size_t len = strlen(line);
        const char *why = NULL;
        if (len > 0 && line[len - 1] == '\n')
            line[--len] = '\0';
        else if (!feof(f))
            why = "the line is too long";
        char *hash = strchr(line, '#');
        if (hash != NULL)
            *hash = '\0';
        if (why == NULL && line[strspn(line, " \t\r")] == '\0')
            continue; /* blank, or only a comment */
        if (why == NULL && n == KEYFILE_KEYS_MAX)
            why = "too many keys";
        if (why == NULL && n == cap) {
            cap = cap ? 2 * cap : 16;
            struct keyfile_entry *w = realloc(v, cap * sizeof *w);
            if (w == NULL)
                why = "out of memory";
            else
                v = w;
        }
        if (why == NULL && parse_line(line, &v[n], &why)) {
            for (size_t i = 0; i < n && why == NULL; i++) {
                if (strcmp(v[i].name, v[n].name) == 0)
                    why = "a duplicate name";
            }
            if (why == NULL)
                n++;
        }
        if (why != NULL) {
            snprintf(err, errcap, "%.200s:%u: %s", path, lineno, why);
            rc = -1;
        }
    }
    if (rc != 0) {
        keyfile_free(v, cap);
        return rc;
    }
    *out = v;
    *count = n;
    return 0;
}

int keyfile_load(const char *path, struct keyfile_entry **out, size_t *n, char *err, size_t errcap)
{
    *out = NULL;
    *n = 0;
    if (sodium_init() < 0) {
        snprintf(err, errcap, "%.200s: libsodium cannot initialize", path);
        return -1;
    }
    FILE *f = open_private(path, err, errcap);
    if (f == NULL)
        return -1;
    int rc = read_entries(f, path, out, n, err, errcap);
    fclose(f);
    return rc;
}

void keyfile_free(struct keyfile_entry *entries, size_t n)
{
    if (entries == NULL)
        return;
    sodium_memzero(entries, n * sizeof *entries);
    free(entries);
}

size_t keyfile_generate(char *buf, size_t cap, const char *name, const char *perms_text)
{
    struct keyfile_perms perms = {0};
    char err[KEYFILE_ERR_MAX];
    if (sodium_init() < 0 || !auth_name_valid(name, strlen(name)) ||
        !keyfile_parse_perms(perms_text, &perms, err, sizeof err) || perms.n == 0)
        return 0;
    uint8_t secret[AUTH_SECRET_BYTES];
    char hex[2 * AUTH_SECRET_BYTES + 1];
    randombytes_buf(secret, sizeof secret);
    sodium_bin2hex(hex, sizeof hex, secret, sizeof secret);
    sodium_memzero(secret, sizeof secret);
    int m = snprintf(buf, cap, "%s %s", name, hex);
    sodium_memzero(hex, sizeof hex);
    for (size_t i = 0; m > 0 && (size_t)m < cap && i < perms.n; i++) {
        const struct keyfile_perm *p = &perms.p[i];
        m += snprintf(buf + m, cap - (size_t)m, " %s%s",
                      p->kind == KEYFILE_ADMIN  ? "admin"
                      : p->kind == KEYFILE_READ ? "read:"
                                                : "write:",
                      p->glob);
    }
    if (m <= 0 || (size_t)m >= cap) {
        sodium_memzero(buf, cap);
        return 0;
    }
    return (size_t)m;
}
