/* proto/keyfile.h: the key file of authenticated clients, read by orientd (--keys) and by
 * orientctl (--key-file) alike, and the permissions it grants.
 *
 * One key per line: NAME SECRET PERMISSION..., separated by spaces or tabs; '#' starts a comment
 * (to the end of the line) and blank lines are skipped. NAME is 1..32 of [A-Za-z0-9_.-]; SECRET
 * is 64 hex digits (32 bytes); a PERMISSION is read:GLOB (subscribe, get, list of the names the
 * glob matches), write:GLOB (set, rotate, delete of them) or admin (stats, and whatever the
 * daemon gives operators). The same permission syntax serves orientd's --anonymous.
 *
 * A file that anyone but its owner may read or write is refused: its secrets are not secret.
 * Every error names the file and the line. Memory: keyfile_load allocates the entries (the
 * caller frees them with keyfile_free); nothing else allocates. */
#ifndef ORIENT_KEYFILE_H
#define ORIENT_KEYFILE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "auth.h"
#include "msg.h"

/* Permissions per key (and for --anonymous): a handful of globs covers any real role. */
#define KEYFILE_PERMS_MAX 16
/* Keys per file: a cell has dozens of machines, a game server a few roles. */
#define KEYFILE_KEYS_MAX 4096
/* The longest line read: a name, a secret and 16 permissions of 128-byte globs. */
#define KEYFILE_LINE_MAX 2400
/* Room for an error message: the file's path (truncated), its line and why. */
#define KEYFILE_ERR_MAX 320

enum keyfile_perm_kind { KEYFILE_READ = 0, KEYFILE_WRITE, KEYFILE_ADMIN };

struct keyfile_perm {
    enum keyfile_perm_kind kind;
    char glob[MSG_GLOB_MAX + 1]; /* read and write; "" for admin */
};

/* What a key, or an anonymous request, may do. */
struct keyfile_perms {
    size_t n;
    struct keyfile_perm p[KEYFILE_PERMS_MAX];
};

struct keyfile_entry {
    char name[AUTH_NAME_MAX + 1];
    uint8_t secret[AUTH_SECRET_BYTES];
    struct keyfile_perms perms;
};

/* Parses one permission ("read:arm/...", "write:...", "admin") of len bytes into *out. False, with
 * a static reason in *why, for an unknown kind or a glob that is not valid (msg_glob_valid). */
bool keyfile_parse_perm(const char *s, size_t len, struct keyfile_perm *out, const char **why);

/* Parses a list of permissions separated by spaces, tabs or commas (orientd --anonymous) and
 * appends them to *perms. False, with err filled, if one is bad or there are too many. */
bool keyfile_parse_perms(const char *s, struct keyfile_perms *perms, char *err, size_t errcap);

/* Reads the key file at path: *out gets an array of *n entries (free with keyfile_free). 0, or -1
 * with err (KEYFILE_ERR_MAX bytes) saying "PATH:LINE: why" or "PATH: why": the file cannot be
 * opened, is readable or writable by group or others, has a malformed line (a bad name, a secret
 * that is not 64 hex digits, a bad permission, no permission at all), a duplicate name, or more
 * than KEYFILE_KEYS_MAX keys. Nothing to free after an error. */
int keyfile_load(const char *path, struct keyfile_entry **out, size_t *n, char *err, size_t errcap);

/* Frees what keyfile_load returned, wiping the secrets. Accepts NULL. */
void keyfile_free(struct keyfile_entry *entries, size_t n);

/* Writes a fresh key line for name with permissions text (as given, e.g. "read:ALL write:GLOB",
 * with globs) and a random secret (libsodium randombytes) into buf, NUL-terminated: what orientctl
 * keygen prints. Returns its length, or 0 if name is not valid, text does not parse, or cap is
 * short. */
size_t keyfile_generate(char *buf, size_t cap, const char *name, const char *perms_text);

#endif /* ORIENT_KEYFILE_H */
