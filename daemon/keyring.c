/* daemon/keyring.c: keys, roles and the authenticated-request check (see keyring.h). */
#include "keyring.h"

#include <sodium.h>
#include <stdlib.h>
#include <string.h>
#include <uv.h>

/* ---- Roles ------------------------------------------------------------------------------ */

/* Compiles perms into r (r->perms keeps the text). 0 or UV_ENOMEM. */
static int role_compile(struct keyring_role *r, const struct keyfile_perms *perms)
{
    memset(r, 0, sizeof *r);
    r->perms = *perms;
    const char *reads[KEYFILE_PERMS_MAX], *writes[KEYFILE_PERMS_MAX];
    size_t nr = 0, nw = 0;
    for (size_t i = 0; i < perms->n; i++) {
        const struct keyfile_perm *p = &r->perms.p[i];
        if (p->kind == KEYFILE_ADMIN)
            r->admin = true;
        else if (p->kind == KEYFILE_READ)
            reads[nr++] = p->glob;
        else
            writes[nw++] = p->glob;
    }
    if (nr + nw > 0 && (r->progs = malloc((nr + nw) * sizeof *r->progs)) == NULL)
        return UV_ENOMEM;
    /* The globs were checked when the file was read (msg_glob_valid), so they compile. */
    if (glob_set_compile(&r->read, r->progs, reads, nr) != 0 ||
        glob_set_compile(&r->write, r->progs + nr, writes, nw) != 0)
        return UV_EINVAL;
    /* No glob of a kind is no permission of it, not every name (glob_set's n == 0 is "all"). */
    r->read.all = r->read.all && nr > 0;
    r->write.all = r->write.all && nw > 0;
    return 0;
}

static void role_free(struct keyring_role *r)
{
    free(r->progs);
    r->progs = NULL;
}

static bool role_has(const struct glob_set *s, const char *name, size_t len)
{
    return s->all || (s->n > 0 && glob_set_run(s, name, len));
}

bool keyring_may_read(const struct keyring_role *r, const char *name, size_t len)
{
    return role_has(&r->read, name, len);
}

bool keyring_may_write(const struct keyring_role *r, const char *name, size_t len)
{
    return role_has(&r->write, name, len);
}

bool keyring_is_admin(const struct keyring_role *r)
{
    return r->admin;
}

bool keyring_reads_anything(const struct keyring_role *r)
{
    return r->read.all || r->read.n > 0;
}

size_t keyring_read_globs(const struct keyring_role *r, struct msg_glob *out)
{
    if (r->read.all)
        return 0;
    size_t n = 0;
    for (size_t i = 0; i < r->perms.n; i++) {
        const struct keyfile_perm *p = &r->perms.p[i];
        if (p->kind == KEYFILE_READ) {
            size_t len = strlen(p->glob);
            memcpy(out[n].text, p->glob, len + 1);
            out[n++].len = (uint8_t)len;
        }
    }
    return n;
}

/* ---- Keys ------------------------------------------------------------------------------- */

static bool name_equal(const struct htab_node *n, const void *key)
{
    return strcmp(htab_data(n, struct keyring_key, node)->name, key) == 0;
}

struct keyring_key *keyring_find(const struct keyring *t, const char *name, size_t len)
{
    if (!t->enabled || len == 0 || len > AUTH_NAME_MAX)
        return NULL;
    char key[AUTH_NAME_MAX + 1];
    memcpy(key, name, len);
    key[len] = '\0';
    struct htab_node *n = htab_find(&t->index, htab_hash(&t->index, key, len), name_equal, key);
    return n ? htab_data(n, struct keyring_key, node) : NULL;
}

static void key_free(struct keyring_key *k)
{
    if (k == NULL)
        return;
    role_free(&k->role);
    sodium_memzero(k->secret, sizeof k->secret);
    free(k);
}

/* The keys of entries as a table of their own (index, array), before any of it is used. */
static int build(struct keyring *t, const struct keyfile_entry *e, size_t n)
{
    int rc = htab_init(&t->index, (uint32_t)(n * 2));
    if (rc != 0)
        return rc;
    t->keys = calloc(n ? n : 1, sizeof *t->keys);
    if (t->keys == NULL)
        return UV_ENOMEM;
    for (size_t i = 0; i < n; i++) {
        struct keyring_key *k = calloc(1, sizeof *k);
        if (k == NULL)
            return UV_ENOMEM;
        t->keys[t->n++] = k;
        memcpy(k->name, e[i].name, sizeof k->name);
        memcpy(k->secret, e[i].secret, sizeof k->secret);
        if ((rc = role_compile(&k->role, &e[i].perms)) != 0)
            return rc;
        size_t len = strlen(k->name);
        k->node.hash = htab_hash(&t->index, k->name, len);
        /* A seq identity that no address shares but by a 2^-64 chance: the key's own hash. */
        k->seq_id = htab_hash(&t->index, k->name, len) | 1;
        clock_init(&k->clock);
        k->last_seen = -1;
        htab_insert(&t->index, &k->node);
    }
    return 0;
}

static void drop_keys(struct keyring *t)
{
    for (size_t i = 0; i < t->n; i++)
        key_free(t->keys[i]);
    free(t->keys);
    htab_close(&t->index);
    t->keys = NULL;
    t->n = 0;
}

/* Reads path into a fresh table of keys (t's own keys untouched). */
static int load(struct keyring *fresh, const char *path, struct log *log)
{
    struct keyfile_entry *e;
    size_t n;
    char err[KEYFILE_ERR_MAX];
    memset(fresh, 0, sizeof *fresh);
    if (keyfile_load(path, &e, &n, err, sizeof err) != 0) {
        log_write(log, LOG_ERROR, "--keys %s", err);
        return UV_EINVAL;
    }
    int rc = build(fresh, e, n);
    keyfile_free(e, n);
    if (rc != 0) {
        log_write(log, LOG_ERROR, "--keys %s: %s", path, uv_strerror(rc));
        drop_keys(fresh);
    }
    return rc;
}

int keyring_init(struct keyring *t, const char *path, const char *anonymous, struct log *log)
{
    memset(t, 0, sizeof *t);
    struct keyfile_perms all = {
        .n = 3, .p = {{KEYFILE_READ, "*"}, {KEYFILE_WRITE, "*"}, {KEYFILE_ADMIN, ""}}};
    int rc = role_compile(&t->everyone, &all);
    if (rc != 0 || path == NULL || path[0] == '\0')
        return rc;
    struct keyfile_perms anon = {0};
    char err[KEYFILE_ERR_MAX];
    if (anonymous != NULL && !keyfile_parse_perms(anonymous, &anon, err, sizeof err)) {
        log_write(log, LOG_ERROR, "--anonymous: %s", err);
        return UV_EINVAL;
    }
    if ((rc = role_compile(&t->anonymous, &anon)) != 0)
        return rc;
    struct keyring fresh;
    if ((rc = load(&fresh, path, log)) != 0)
        return rc;
    t->index = fresh.index;
    t->keys = fresh.keys;
    t->n = fresh.n;
    t->enabled = true;
    log_write(log, LOG_INFO, "--keys %s: %zu key(s)", path, t->n);
    return 0;
}

int keyring_reload(struct keyring *t, const char *path, struct log *log)
{
    struct keyring fresh;
    int rc = load(&fresh, path, log);
    if (rc != 0) {
        log_write(log, LOG_WARN, "--keys %s: not reloaded; the %zu key(s) loaded before stay", path,
                  t->n);
        return rc;
    }
    size_t kept = 0;
    for (size_t i = 0; i < fresh.n; i++) {
        struct keyring_key *k = fresh.keys[i];
        /* NOLINTNEXTLINE(clang-analyzer-core.NonNullParamChecker): load() filled keys[0..n) */
        const struct keyring_key *old = keyring_find(t, k->name, strlen(k->name));
        if (old != NULL) { /* the sender goes on where it was */
            k->top = old->top;
            k->window = old->window;
            k->clock = old->clock;
            k->updates = old->updates;
            k->rejects = old->rejects;
            k->last_seen = old->last_seen;
            kept++;
        }
    }
    log_write(log, LOG_INFO, "--keys %s reloaded: %zu key(s), %zu new, %zu gone", path, fresh.n,
              fresh.n - kept, t->n - kept);
    drop_keys(t);
    t->index = fresh.index;
    t->keys = fresh.keys;
    t->n = fresh.n;
    return 0;
}

void keyring_close(struct keyring *t)
{
    drop_keys(t);
    role_free(&t->anonymous);
    role_free(&t->everyone);
    t->enabled = false;
}

int keyring_set_anonymous(struct keyring *t, const char *text, struct log *log)
{
    struct keyfile_perms perms = {0};
    char err[KEYFILE_ERR_MAX];
    if (text != NULL && !keyfile_parse_perms(text, &perms, err, sizeof err)) {
        log_write(log, LOG_ERROR, "--anonymous: %s; the previous permissions stay", err);
        return UV_EINVAL;
    }
    struct keyring_role fresh;
    int rc = role_compile(&fresh, &perms);
    if (rc != 0)
        return rc;
    role_free(&t->anonymous);
    t->anonymous = fresh;
    return 0;
}

const struct keyring_role *keyring_anonymous(const struct keyring *t)
{
    return t->enabled ? &t->anonymous : &t->everyone;
}

/* ---- The check -------------------------------------------------------------------------- */

/* RFC 4303 3.4.3: fresh if above the highest, or within the window and not seen. */
static bool fresh(const struct keyring_key *k, uint64_t ctr)
{
    if (ctr > k->top)
        return true;
    uint64_t behind = k->top - ctr;
    return behind < KEYRING_WINDOW && !((k->window >> behind) & 1);
}

static void record(struct keyring_key *k, uint64_t ctr)
{
    if (ctr > k->top) {
        uint64_t shift = ctr - k->top;
        k->window = shift >= KEYRING_WINDOW ? 0 : k->window << shift;
        k->window |= 1;
        k->top = ctr;
    } else {
        k->window |= UINT64_C(1) << (k->top - ctr);
    }
}

enum keyring_result keyring_check(struct keyring_key *k, uint64_t ctr, const char *buf, size_t len,
                                  double now)
{
    struct auth_tagged tag;
    if (k == NULL)
        return KEYRING_BAD;
    if (!fresh(k, ctr))
        return KEYRING_REPLAYED;
    if (!auth_find_tag(buf, len, &tag) || !auth_verify(k->secret, buf, len, &tag))
        return KEYRING_BAD;
    record(k, ctr);
    k->last_seen = now;
    return KEYRING_OK;
}
