/* daemon/keyring.h: who may do what. Owns the keys orientd loaded from --keys (each with its
 * secret, its compiled permissions, its replay window, its own seq identity and sender clock, and
 * its counters), the anonymous role (--anonymous), and the check of an authenticated request.
 *
 * Without --keys there is no table: every request may do everything, as on a trusted network.
 * With it, a request carrying key, ctr and tag (proto/auth.h) is checked in this order, each
 * step refusing with a code that says nothing about the later ones: the key must be known
 * (bad_auth), its counter fresh for the key's replay window (replayed: an RFC 4303 window of
 * KEYRING_WINDOW counters), its tag right (bad_auth: one BLAKE2b over the datagram, compared in
 * constant time); only then does the window move. A request without a key has the anonymous
 * role. The caller has already required a proven address (the cookie, which is inside the
 * tagged bytes, so a datagram recorded from elsewhere, before a restart or over 30 s ago cannot
 * be replayed).
 *
 * Roles: read:GLOB lets a request see the names the glob matches (get, list, subscribe: frames
 * carry only them), write:GLOB change them (set, rotate, delete), admin see the daemon (stats).
 * Globs are compiled once, when the file is loaded. Errors follow state.h. */
#ifndef ORIENTD_KEYRING_H
#define ORIENTD_KEYRING_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "auth.h" /* proto/: the tag */
#include "clock.h"
#include "glob.h"
#include "htab.h"
#include "keyfile.h"
#include "log.h"

/* Counters a key's replay window remembers below its highest (RFC 4303 section 3.4.3). */
#define KEYRING_WINDOW 64

/* What a key, or the anonymous sender, may do: its permissions compiled. */
struct keyring_role {
    struct keyfile_perms perms; /* as written (the read globs also key subscriber groups) */
    struct glob_set read, write;
    struct glob_prog *progs; /* storage of both sets (owned) */
    bool admin;
};

struct keyring_key {
    struct htab_node node; /* in the table, by name */
    char name[AUTH_NAME_MAX + 1];
    uint8_t secret[AUTH_SECRET_BYTES];
    struct keyring_role role;
    uint64_t top;    /* the highest counter accepted; 0 none yet */
    uint64_t window; /* bit i: counter top - i has been seen */
    uint64_t seq_id; /* its identity for per-object seq records (store.h), never 0 */
    struct clock_offset clock;
    uint64_t updates, rejects; /* applied updates; requests refused after it was named */
    double last_seen;          /* daemon clock of its last accepted request; -1 never */
};

/* The keys and the anonymous role. Fields are private but for enabled. */
struct keyring {
    bool enabled; /* --keys was given */
    struct htab index;
    struct keyring_key **keys; /* n of them, in file order */
    size_t n;
    struct keyring_role anonymous;
    struct keyring_role everyone; /* without --keys: read, write and admin on every name */
};

/* Without keys (path NULL): everyone may do everything. With them: loads path (keyfile.h rules)
 * and the anonymous permissions (text as for --anonymous; NULL or "" for none). 0, or a negative
 * error after logging "PATH:LINE: why". Call keyring_close either way. */
int keyring_init(struct keyring *t, const char *path, const char *anonymous, struct log *log);

/* Reads path again: on success the new keys replace the old, keeping each surviving key's
 * window, clock and counters (so a reload neither reopens old counters nor forgets a sender);
 * on failure the old keys stay and why is logged. 0 or a negative error. */
int keyring_reload(struct keyring *t, const char *path, struct log *log);

/* Replaces the anonymous role with the permissions of text (as for --anonymous; "" for none),
 * SIGHUP's. 0; UV_EINVAL (logged, the old role stays) for bad text; UV_ENOMEM. A subscription
 * keeps the permission it was made with until its next renewal. */
int keyring_set_anonymous(struct keyring *t, const char *text, struct log *log);

/* Frees the keys, wiping their secrets. Accepts a table whose init failed. */
void keyring_close(struct keyring *t);

/* The role of a request without a key: the anonymous one with --keys, everyone's without. */
const struct keyring_role *keyring_anonymous(const struct keyring *t);

/* The key named by len bytes, or NULL. */
struct keyring_key *keyring_find(const struct keyring *t, const char *name, size_t len);

/* The outcome of keyring_check. */
enum keyring_result { KEYRING_OK = 0, KEYRING_BAD, KEYRING_REPLAYED };

/* Checks an authenticated request of len bytes at buf naming key k (NULL: unknown) with counter
 * ctr, at now: the order and codes above; on KEYRING_OK the window has moved and last_seen is now.
 * Costs at most one hash. */
enum keyring_result keyring_check(struct keyring_key *k, uint64_t ctr, const char *buf, size_t len,
                                  double now);

/* Whether role may see, or change, the object named by len bytes; whether it is an admin; and
 * whether it may see anything at all (a subscribe or list without read is forbidden). */
bool keyring_may_read(const struct keyring_role *r, const char *name, size_t len);
bool keyring_may_write(const struct keyring_role *r, const char *name, size_t len);
bool keyring_is_admin(const struct keyring_role *r);
bool keyring_reads_anything(const struct keyring_role *r);
/* The role's read globs as filter globs (n of them, 0 when it reads every name): what a
 * subscriber's frames are restricted to. Returns n; out has room for KEYFILE_PERMS_MAX. */
size_t keyring_read_globs(const struct keyring_role *r, struct msg_glob *out);

#endif /* ORIENTD_KEYRING_H */
