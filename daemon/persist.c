/* daemon/persist.c: loading and writing the state file (see persist.h and docs/STATE.md).
 *
 * The background write is a chain of libuv file requests, one at a time, each started from the
 * previous one's callback (the phase says which): open FILE.tmp, write it all, fsync, close,
 * rename over FILE, open the directory, fsync it, close it. Any failure ends the chain (logged,
 * counted, the temporary file removed) and the next interval tries again. */
#include "persist.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

uint64_t persist_changes(const struct state *st)
{
    const struct stats *s = &st->stats;
    return s->updates_set + s->updates_rotate + s->deletes + s->expired + s->reparents;
}

static uint64_t wall_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

/* ---- Building ------------------------------------------------------------------------- */

static struct snapshot_object record_of(const struct store_object *o, double now)
{
    double age = now - o->updated;
    struct msg_smoothing own;
    smooth_own_settings(o, &own);
    return (struct snapshot_object){
        .name = o->name,
        .name_len = o->name_len,
        .parent = o->parent != NULL ? o->parent->name : NULL,
        .parent_len = o->parent != NULL ? o->parent->name_len : 0,
        .mode = o->mode,
        .has_p = o->has_p,
        .updates = o->updates,
        .age = age > 0 ? age : 0,
        .shown = o->shown,
        .target = o->target,
        .shown_p = o->shown_p,
        .target_p = o->target_p,
        .own = own,
    };
}

/* Adds the objects of slots [p->cursor, p->cursor + n) to the snapshot; true once every slot
 * is in. Slots are stable across removals (store.h), so a slice never skips a live object that
 * was there when the snapshot began, nor writes one twice. */
static bool add_slice(struct persist *p, uint32_t n, double now)
{
    const struct store *s = &p->st->store;
    uint32_t end = store_slot_count(s);
    for (uint32_t i = 0; i < n && p->cursor < end; i++, p->cursor++) {
        const struct store_object *o = store_at_slot(s, p->cursor);
        if (o != NULL) {
            struct snapshot_object r = record_of(o, now);
            (void)snapshot_add(&p->w, &r); /* a failed growth shows in snapshot_end */
        }
    }
    return p->cursor >= end;
}

static double daemon_now(const struct persist *p)
{
    return state_clock(p->st, uv_hrtime());
}

/* ---- Writing in the background ------------------------------------------------------- */

static void on_fs(uv_fs_t *req);

static void fail(struct persist *p, const char *what, ssize_t err)
{
    log_write(&p->st->log, LOG_WARN, "--state %s: %s: %s; the previous snapshot stays", p->path,
              what, uv_strerror((int)err));
    p->st->stats.snapshot_errors++;
    if (p->fd >= 0) {
        uv_fs_t r;
        uv_fs_close(p->loop, &r, p->fd, NULL); /* a close is quick; nothing to wait for */
        uv_fs_req_cleanup(&r);
        p->fd = -1;
    }
    if (p->dirfd >= 0) {
        uv_fs_t r;
        uv_fs_close(p->loop, &r, p->dirfd, NULL);
        uv_fs_req_cleanup(&r);
        p->dirfd = -1;
    }
    if (p->phase < PERSIST_RENAMING)
        (void)unlink(p->tmp);
    p->phase = PERSIST_IDLE;
}

static void write_more(struct persist *p)
{
    uv_buf_t b = uv_buf_init((char *)p->w.buf + p->written, (unsigned)(p->len - p->written));
    int rc = uv_fs_write(p->loop, &p->req, p->fd, &b, 1, (int64_t)p->written, on_fs);
    if (rc < 0)
        fail(p, "write", rc);
}

/* Starts the next request of the chain; its errors end the chain at once. */
static void next_request(struct persist *p)
{
    int rc = 0;
    switch (p->phase) {
    case PERSIST_OPENING:
        rc = uv_fs_open(p->loop, &p->req, p->tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600,
                        on_fs);
        break;
    case PERSIST_WRITING:
        write_more(p);
        return;
    case PERSIST_SYNCING:
        rc = uv_fs_fsync(p->loop, &p->req, p->fd, on_fs);
        break;
    case PERSIST_CLOSING:
        rc = uv_fs_close(p->loop, &p->req, p->fd, on_fs);
        break;
    case PERSIST_RENAMING:
        rc = uv_fs_rename(p->loop, &p->req, p->tmp, p->path, on_fs);
        break;
    case PERSIST_DIR_OPENING:
        rc = uv_fs_open(p->loop, &p->req, p->dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC, 0, on_fs);
        break;
    case PERSIST_DIR_SYNCING:
        rc = uv_fs_fsync(p->loop, &p->req, p->dirfd, on_fs);
        break;
    case PERSIST_DIR_CLOSING:
        rc = uv_fs_close(p->loop, &p->req, p->dirfd, on_fs);
        break;
    case PERSIST_IDLE:
    case PERSIST_BUILDING:
        return;
    }
    if (rc < 0)
        fail(p, "request", rc);
}

static void done(struct persist *p)
{
    struct stats *s = &p->st->stats;
    p->saved = p->changes;
    p->last_write_ms = (double)(uv_hrtime() - p->build_ns) / 1e6;
    p->phase = PERSIST_IDLE;
    s->snapshots++;
    s->snapshot_bytes = p->len;
    s->snapshot_build_ms = p->last_build_ms;
    s->snapshot_write_ms = p->last_write_ms;
    log_write(&p->st->log, LOG_DEBUG,
              "--state %s: %u object(s), %zu bytes (built in %.2f ms, "
              "written in %.2f ms)",
              p->path, (unsigned)p->w.count, p->len, p->last_build_ms, p->last_write_ms);
}

static void on_fs(uv_fs_t *req)
{
    struct persist *p = req->data;
    ssize_t r = req->result;
    uv_fs_req_cleanup(req);
    if (r < 0) {
        fail(p, p->phase == PERSIST_WRITING ? "write" : "file request", r);
        return;
    }
    switch (p->phase) {
    case PERSIST_OPENING:
        p->fd = (uv_file)r;
        p->phase = PERSIST_WRITING;
        break;
    case PERSIST_WRITING:
        p->written += (size_t)r;
        if (p->written < p->len) {
            write_more(p);
            return;
        }
        p->phase = PERSIST_SYNCING;
        break;
    case PERSIST_SYNCING:
        p->phase = PERSIST_CLOSING;
        break;
    case PERSIST_CLOSING:
        p->fd = -1;
        p->phase = PERSIST_RENAMING;
        break;
    case PERSIST_RENAMING:
        p->phase = PERSIST_DIR_OPENING;
        break;
    case PERSIST_DIR_OPENING:
        p->dirfd = (uv_file)r;
        p->phase = PERSIST_DIR_SYNCING;
        break;
    case PERSIST_DIR_SYNCING:
        p->phase = PERSIST_DIR_CLOSING;
        break;
    case PERSIST_DIR_CLOSING:
        p->dirfd = -1;
        done(p);
        return;
    case PERSIST_IDLE:
    case PERSIST_BUILDING:
        return;
    }
    next_request(p);
}

static void on_idle(uv_idle_t *h)
{
    struct persist *p = h->data;
    if (!add_slice(p, PERSIST_SLICE, daemon_now(p)))
        return; /* more next iteration: a tick can run in between */
    uv_idle_stop(&p->idle);
    p->len = snapshot_end(&p->w);
    p->build_ns = uv_hrtime();
    p->last_build_ms = (double)(p->build_ns - p->begun_ns) / 1e6;
    if (p->len == 0) {
        fail(p, "building", UV_ENOMEM);
        return;
    }
    p->written = 0;
    p->phase = PERSIST_OPENING;
    next_request(p);
}

static void begin(struct persist *p)
{
    p->changes = persist_changes(p->st);
    p->begun_ns = uv_hrtime();
    p->cursor = 0;
    snapshot_begin(&p->w, wall_ns());
    p->phase = PERSIST_BUILDING;
    uv_idle_start(&p->idle, on_idle);
}

static void on_timer(uv_timer_t *t)
{
    struct persist *p = t->data;
    if (p->phase == PERSIST_IDLE && !p->stopping && persist_changes(p->st) != p->saved)
        begin(p);
}

/* ---- Lifecycle ------------------------------------------------------------------------ */

int persist_init(struct persist *p, uv_loop_t *loop, struct state *st, const char *path,
                 double interval_s)
{
    memset(p, 0, sizeof *p);
    p->st = st;
    p->loop = loop;
    p->fd = p->dirfd = -1;
    p->interval_s = interval_s;
    snapshot_writer_init(&p->w);
    size_t n = strlen(path);
    if (n == 0 || n > PERSIST_PATH_MAX) {
        log_write(&st->log, LOG_ERROR, "--state: a path of 1 to %d bytes", PERSIST_PATH_MAX);
        return UV_EINVAL;
    }
    memcpy(p->path, path, n + 1);
    snprintf(p->tmp, sizeof p->tmp, "%s.tmp", path);
    const char *slash = strrchr(path, '/');
    if (slash == NULL) {
        strcpy(p->dir, ".");
    } else {
        size_t d = slash == path ? 1 : (size_t)(slash - path);
        memcpy(p->dir, path, d);
        p->dir[d] = '\0';
    }
    p->saved = persist_changes(st); /* what was loaded is what the file holds */
    uv_timer_init(loop, &p->timer);
    uv_idle_init(loop, &p->idle);
    p->timer.data = p->idle.data = p->req.data = p;
    p->ready = true;
    return 0;
}

int persist_start(struct persist *p)
{
    uint64_t ms = (uint64_t)(p->interval_s * 1000.0);
    return uv_timer_start(&p->timer, on_timer, ms ? ms : 1, ms ? ms : 1);
}

void persist_set_interval(struct persist *p, double interval_s)
{
    p->interval_s = interval_s;
    if (p->ready && !p->stopping && uv_is_active((uv_handle_t *)&p->timer))
        (void)persist_start(p);
}

void persist_stop(struct persist *p)
{
    if (!p->ready || p->stopping)
        return;
    p->stopping = true;
    uv_timer_stop(&p->timer);
    uv_idle_stop(&p->idle);
    if (p->phase == PERSIST_BUILDING)
        p->phase = PERSIST_IDLE; /* the final snapshot replaces it */
    uv_close((uv_handle_t *)&p->timer, NULL);
    uv_close((uv_handle_t *)&p->idle, NULL);
}

/* Writes len bytes at buf to p->path the atomic way, blocking. 0 or -errno. */
static int write_file_sync(const struct persist *p, const unsigned char *buf, size_t len)
{
    int fd = open(p->tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd < 0)
        return -errno;
    for (size_t off = 0; off < len;) {
        ssize_t w = write(fd, buf + off, len - off);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0) {
            int e = w < 0 ? -errno : -EIO;
            close(fd);
            unlink(p->tmp);
            return e;
        }
        off += (size_t)w;
    }
    if (fsync(fd) != 0 || close(fd) != 0 || rename(p->tmp, p->path) != 0) {
        int e = -errno;
        unlink(p->tmp);
        return e;
    }
    int dfd = open(p->dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd < 0)
        return -errno;
    int rc = fsync(dfd) == 0 ? 0 : -errno;
    close(dfd);
    return rc;
}

int persist_final(struct persist *p)
{
    if (!p->ready || persist_changes(p->st) == p->saved)
        return 0;
    uint64_t t0 = uv_hrtime();
    snapshot_begin(&p->w, wall_ns());
    p->cursor = 0;
    (void)add_slice(p, UINT32_MAX, daemon_now(p));
    size_t len = snapshot_end(&p->w);
    int rc = len == 0 ? UV_ENOMEM : write_file_sync(p, p->w.buf, len);
    if (rc != 0) {
        log_write(&p->st->log, LOG_ERROR, "--state %s: last snapshot not written: %s", p->path,
                  uv_strerror(rc));
        return rc;
    }
    log_write(&p->st->log, LOG_INFO, "--state %s: %u object(s) saved (%zu bytes, %.1f ms)", p->path,
              (unsigned)p->w.count, len, (double)(uv_hrtime() - t0) / 1e6);
    p->saved = persist_changes(p->st);
    return 0;
}

void persist_close(struct persist *p)
{
    snapshot_writer_free(&p->w);
    p->ready = false;
}

/* ---- Loading -------------------------------------------------------------------------- */

struct loaded {
    struct snapshot_object *v;
    size_t n, cap;
};

static bool collect(void *ctx, const struct snapshot_object *o)
{
    struct loaded *l = ctx;
    if (l->n == l->cap) {
        size_t cap = l->cap ? l->cap * 2 : 1024;
        struct snapshot_object *v = realloc(l->v, cap * sizeof *v);
        if (v == NULL)
            return false;
        l->v = v;
        l->cap = cap;
    }
    l->v[l->n++] = *o;
    return true;
}

/* Oldest first, so that the LRU order (TTL) is the order of the ages. */
static int by_age(const void *a, const void *b)
{
    double x = ((const struct snapshot_object *)a)->age,
           y = ((const struct snapshot_object *)b)->age;
    return x > y ? -1 : x < y;
}

static bool same_pose(const struct store_object *o)
{
    return o->shown.w == o->target.w && o->shown.x == o->target.x && o->shown.y == o->target.y &&
           o->shown.z == o->target.z && o->shown_p.x == o->target_p.x &&
           o->shown_p.y == o->target_p.y && o->shown_p.z == o->target_p.z;
}

/* Creates one object from its record. 0 or a negative error (the store's). */
static int restore(struct state *st, const struct snapshot_object *r, double now)
{
    struct store_object *o;
    bool created;
    int rc = state_get_or_create(st, r->name, r->name_len, now, &o, &created);
    if (rc != 0)
        return rc;
    o->mode = r->mode;
    o->has_p = r->has_p;
    o->target = r->target;
    o->target_p = r->target_p;
    /* an interp object has lost its samples: it settles on its target */
    o->shown = r->mode == MSG_MODE_INTERP ? r->target : r->shown;
    o->shown_p = r->mode == MSG_MODE_INTERP ? r->target_p : r->shown_p;
    o->updates = r->updates > 0 ? r->updates : 1;
    o->updated = now - r->age;
    if ((rc = smooth_set_own(&st->store, o, &r->own)) != 0)
        return rc;
    store_set_moving(&st->store, o, r->mode == MSG_MODE_FOLLOW && !same_pose(o));
    store_mark_changed(&st->store, o, st->tick + 1);
    return 0;
}

/* Attaches every loaded object to its parent, keeping the local poses; one that cannot be
 * attached (a parent that is missing, or a cycle from a snapshot taken across a reparenting)
 * stays a root. Returns how many could not. */
static size_t attach_parents(struct state *st, const struct loaded *l)
{
    size_t refused = 0;
    for (size_t i = 0; i < l->n; i++) {
        const struct snapshot_object *r = &l->v[i];
        if (r->parent == NULL)
            continue;
        struct store_object *o = store_find(&st->store, r->name, r->name_len);
        struct store_object *parent = store_find(&st->store, r->parent, r->parent_len);
        if (o == NULL || parent == NULL ||
            tree_set_parent(&st->store, o, parent, false, st->tick + 1, NULL) != 0) {
            log_write(&st->log, LOG_WARN,
                      "--state: %.*s stays a root: its parent %.*s cannot be attached",
                      (int)r->name_len, r->name, (int)r->parent_len, r->parent);
            refused++;
        }
    }
    return refused;
}

/* Reads path whole into *buf (malloc'd); 0, or -errno (-ENOENT: no file). */
static int read_file(const char *path, unsigned char **buf, size_t *len)
{
    *buf = NULL;
    *len = 0;
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return -errno;
    struct stat sb;
    if (fstat(fd, &sb) != 0) {
        int e = -errno;
        close(fd);
        return e;
    }
    size_t n = (size_t)sb.st_size;
    unsigned char *b = malloc(n ? n : 1);
    if (b == NULL) {
        close(fd);
        return -ENOMEM;
    }
    size_t got = 0;
    while (got < n) {
        ssize_t r = read(fd, b + got, n - got);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            break;
        got += (size_t)r;
    }
    close(fd);
    *buf = b;
    *len = got;
    return 0;
}

/* The file is bad: either stop (reset false) or move it aside and start empty. */
static int refuse_file(struct state *st, const char *path, const char *why, bool reset)
{
    if (!reset) {
        log_write(&st->log, LOG_ERROR,
                  "--state %s: %s; fix or remove it, or start with --state-reset", path, why);
        return UV_EINVAL;
    }
    char aside[PERSIST_PATH_MAX + 32];
    snprintf(aside, sizeof aside, "%s.bad-%lld", path, (long long)time(NULL));
    if (rename(path, aside) != 0) {
        log_write(&st->log, LOG_ERROR, "--state %s: %s, and it cannot be moved aside: %s", path,
                  why, strerror(errno));
        return UV_EINVAL;
    }
    log_write(&st->log, LOG_WARN, "--state %s: %s; moved aside to %s, starting empty", path, why,
              aside);
    return 0;
}

int persist_load(struct state *st, const char *path, bool reset, double now)
{
    unsigned char *buf;
    size_t len;
    int rc = read_file(path, &buf, &len);
    if (rc == -ENOENT) {
        log_write(&st->log, LOG_INFO, "--state %s: no snapshot yet; starting empty", path);
        return 0;
    }
    if (rc != 0)
        return refuse_file(st, path, strerror(-rc), reset);
    struct loaded l = {0};
    uint32_t version = 0, bad = 0;
    uint64_t written = 0;
    enum snapshot_error e = snapshot_read(buf, len, collect, &l, &version, &written, &bad);
    char why[160];
    if (e == SNAPSHOT_MALFORMED) {
        snprintf(why, sizeof why, "%s (record %u)", snapshot_error_text(e), (unsigned)bad);
    } else if (e == SNAPSHOT_FUTURE) {
        snprintf(why, sizeof why, "%s: version %u, this one reads %d", snapshot_error_text(e),
                 (unsigned)version, SNAPSHOT_VERSION);
    } else {
        snprintf(why, sizeof why, "%s", snapshot_error_text(e));
    }
    if (e != SNAPSHOT_OK) {
        free(l.v);
        free(buf);
        return refuse_file(st, path, why, reset);
    }
    qsort(l.v, l.n, sizeof *l.v, by_age);
    size_t loaded = 0;
    for (size_t i = 0; i < l.n && rc == 0; i++) {
        rc = restore(st, &l.v[i], now);
        loaded += rc == 0;
    }
    size_t roots = rc == 0 ? attach_parents(st, &l) : 0;
    st->stats.state_loaded = loaded;
    double age_s = (double)((int64_t)(wall_ns() - written)) / 1e9;
    if (rc == 0)
        log_write(&st->log, LOG_INFO,
                  "--state %s: %zu object(s) loaded, from a snapshot %.1f s old"
                  "%s",
                  path, loaded, age_s, roots ? " (some parents not attached)" : "");
    else
        log_write(&st->log, LOG_ERROR, "--state %s: %zu of %zu object(s) loaded: %s", path, loaded,
                  l.n, uv_strerror(rc));
    free(l.v);
    free(buf);
    return rc == 0 ? 0 : UV_EINVAL;
}
