/* orient/orient_uv.h: liborient on a libuv loop of yours. A separate header, so that a program
 * without libuv needs only <orient/orient.h>; the functions are in the same library.
 *
 * orient_uv_start watches the client's descriptor (orient_fd) with a uv_poll_t and its
 * deadlines (orient_timeout) with a uv_timer_t, both on your loop, and does the client's work
 * (orient_poll(c, 0)) whenever either fires, so frames are assembled, renewals sent and
 * restarts recovered from while your loop runs, and cb is called for each frame applied. The
 * handles are the library's: they are allocated by orient_uv_start and freed in their close
 * callbacks, which run on your loop after orient_uv_stop.
 *
 * Thread-safety: as orient.h; the client then belongs to the loop's thread. Calls into the
 * client from the loop's callbacks are fine (BLOCKING ones block the loop for their time). */
#ifndef ORIENT_ORIENT_UV_H
#define ORIENT_ORIENT_UV_H

#include <uv.h>

#include "orient.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Registers c on loop: from now on the loop runs c, calling cb (may be NULL; it replaces
 * orient_on_frame's) with data for each frame applied. Returns 0, ORIENT_EALREADY (already
 * started), ORIENT_ENOMEM, or a libuv error from uv_poll_init/uv_timer_init. */
ORIENT_EXTERN int orient_uv_start(orient_client *c, uv_loop_t *loop, orient_frame_cb cb,
                                  void *data);

/* Unregisters c: its handles are closed (freed on the loop's next turn) and c is its own again.
 * Call it before orient_close; orient_close may follow at once. A loop that is never run again
 * keeps the handles' memory (libuv's rule for every handle). No-op if not started. */
ORIENT_EXTERN void orient_uv_stop(orient_client *c);

#ifdef __cplusplus
}
#endif

#endif /* ORIENT_ORIENT_UV_H */
