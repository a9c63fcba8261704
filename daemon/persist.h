/* daemon/persist.h: the state file (--state FILE, docs/STATE.md): loading it at start, writing a
 * snapshot every --snapshot-ms when something changed, and a last one at a clean stop. Owns the
 * snapshot buffer (snapshot.h), its timer and idle handles, and the file requests.
 *
 * Every write is atomic and durable: the snapshot goes to FILE.tmp in the same directory, which
 * is fsynced, renamed over FILE, and the directory fsynced, so a kill -9 or a power cut at any
 * moment leaves either the previous snapshot or the new one.
 *
 * Nothing here stalls the tick: a snapshot is built on the loop a slice of objects at a time
 * (PERSIST_SLICE per loop iteration, through an idle handle, so a tick runs between slices),
 * hashed as it grows, and written with libuv's asynchronous file requests, which run on
 * libuv's worker threads: open, write, fsync and rename can each take milliseconds on a real
 * disk, and none of that runs on the loop. The last snapshot at a clean stop is written
 * synchronously after the loop has ended. */
#ifndef ORIENTD_PERSIST_H
#define ORIENTD_PERSIST_H

#include <stdbool.h>
#include <stdint.h>
#include <uv.h>

#include "snapshot.h"
#include "state.h"

/* Objects one loop iteration adds to a snapshot being built: 2048 take about 0.1 ms here. */
#define PERSIST_SLICE 2048
/* The longest path of a state file (and its .tmp). */
#define PERSIST_PATH_MAX 1024

/* Loads the state file at path into st (empty, just initialized), at daemon time now. A file
 * that does not exist is a first start: 0, nothing loaded, logged. A file that cannot be read
 * or is damaged, malformed or from a newer orientd: UV_EINVAL after logging "PATH: why" at
 * error; with reset, the file is moved aside to PATH.bad-SECONDS instead (logged) and st starts
 * empty: 0. Objects come back with their local poses, targets, modes, parents (attached
 * afterwards, keeping the local poses; a parent that cannot be attached leaves a root, logged),
 * update counts and ages; an interp object comes back settled on its target. */
int persist_load(struct state *st, const char *path, bool reset, double now);

enum persist_phase {
    PERSIST_IDLE = 0,
    PERSIST_BUILDING, /* adding slices of objects on the loop */
    PERSIST_OPENING,  /* file requests in flight, in this order */
    PERSIST_WRITING,
    PERSIST_SYNCING,
    PERSIST_CLOSING,
    PERSIST_RENAMING,
    PERSIST_DIR_OPENING,
    PERSIST_DIR_SYNCING,
    PERSIST_DIR_CLOSING
};

struct persist {
    struct state *st;
    uv_loop_t *loop;
    char path[PERSIST_PATH_MAX + 1], tmp[PERSIST_PATH_MAX + 5], dir[PERSIST_PATH_MAX + 1];
    double interval_s;
    uv_timer_t timer;
    uv_idle_t idle;
    uv_fs_t req;
    uv_file fd, dirfd;
    struct snapshot_writer w;
    enum persist_phase phase;
    uint32_t cursor;     /* the next object slot to add */
    size_t len, written; /* the snapshot's bytes, and how many the file has so far */
    uint64_t changes;    /* the state's change count when the snapshot began */
    uint64_t saved;      /* ...and when the last one that was written began */
    uint64_t begun_ns;   /* uv_hrtime at its beginning, for its durations */
    uint64_t build_ns;   /* uv_hrtime when building ended */
    bool ready, stopping;
    double last_build_ms, last_write_ms; /* also in the state's stats, for the stats reply */
};

/* Sets p up (no file touched yet) for path on loop, writing every interval_s when something
 * changed. 0, or UV_EINVAL for a path too long (logged). Call persist_close either way. */
int persist_init(struct persist *p, uv_loop_t *loop, struct state *st, const char *path,
                 double interval_s);

/* Starts the interval timer. 0 or a libuv error. */
int persist_start(struct persist *p);

/* Changes the interval (SIGHUP's --snapshot-ms): the timer restarts with it. */
void persist_set_interval(struct persist *p, double interval_s);

/* Stops the timer and building (a file request in flight completes as the loop drains; its
 * snapshot is then lost if the stop comes before the rename). Closes p's handles. */
void persist_stop(struct persist *p);

/* After the loop has ended (clean stop): writes the current state synchronously, the same
 * atomic way, if it changed since the last snapshot written. 0 or a negative error (logged). */
int persist_final(struct persist *p);

/* Frees the buffer. Accepts p after a failed init. */
void persist_close(struct persist *p);

/* The state's change count: updates, deletes, expiries and reparents so far. A snapshot is due
 * when it moved since the last one. */
uint64_t persist_changes(const struct state *st);

#endif /* ORIENTD_PERSIST_H */
