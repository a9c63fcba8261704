/* lib/uv.c: a client driven by the caller's libuv loop (see orient/orient_uv.h). */
#include "client.h"
#include "orient/orient_uv.h"

#include <stdlib.h>

/* One allocation holding both handles: freed when the second close callback has run. */
struct orient_uv_handles {
    uv_poll_t poll;
    uv_timer_t timer;
    orient_client *c; /* NULL once stopped */
    int open;         /* handles not closed yet */
};

static void rearm(struct orient_uv_handles *h);

static void work(struct orient_uv_handles *h)
{
    if (!h->c)
        return;
    (void)orient_poll(h->c, 0); /* a refused renewal is retried by the client itself */
    rearm(h);
}

static void on_readable(uv_poll_t *p, int status, int events)
{
    (void)status, (void)events;
    work(p->data);
}

static void on_timer(uv_timer_t *t)
{
    work(t->data);
}

static void rearm(struct orient_uv_handles *h)
{
    int ms = orient_timeout(h->c);
    uv_timer_stop(&h->timer);
    if (ms >= 0)
        uv_timer_start(&h->timer, on_timer, (uint64_t)ms, 0);
}

static void on_closed(uv_handle_t *handle)
{
    struct orient_uv_handles *h = handle->data;
    if (--h->open == 0)
        free(h);
}

ORIENT_EXTERN int orient_uv_start(orient_client *c, uv_loop_t *loop, orient_frame_cb cb, void *data)
{
    if (c->uv)
        return ORIENT_EALREADY;
    struct orient_uv_handles *h = calloc(1, sizeof *h);
    if (!h)
        return ORIENT_ENOMEM;
    int rc = uv_poll_init(loop, &h->poll, orient_fd(c));
    if (rc != 0) {
        free(h);
        return rc;
    }
    h->open = 1;
    h->poll.data = h->timer.data = h;
    rc = uv_timer_init(loop, &h->timer);
    if (rc == 0)
        h->open = 2;
    if (rc == 0)
        rc = uv_poll_start(&h->poll, UV_READABLE, on_readable);
    h->c = c;
    c->uv = h;
    if (rc != 0) {
        orient_uv_stop(c);
        return rc;
    }
    orient_on_frame(c, cb, data);
    rearm(h);
    return 0;
}

ORIENT_EXTERN void orient_uv_stop(orient_client *c)
{
    struct orient_uv_handles *h = c->uv;
    if (!h)
        return;
    c->uv = NULL;
    h->c = NULL;
    if (h->open == 2)
        uv_close((uv_handle_t *)&h->timer, on_closed);
    uv_close((uv_handle_t *)&h->poll, on_closed);
}
