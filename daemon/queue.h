/* daemon/queue.h: the one intrusive doubly linked list of the daemon, after nginx's ngx_queue.h.
 *
 * A list is a sentinel `struct queue` (the head) and a `struct queue` link inside each element;
 * the list is circular through the sentinel, so insert and remove never test for an end and an
 * element can sit on several lists at once (one link each). A link that is on no list points to
 * itself (queue_init, queue_remove), so queue_linked tells whether an element is listed. Nothing
 * here allocates: the elements' owner owns their memory. A head must not move once initialized
 * (its neighbours point at it).
 *
 *   struct obj { int v; struct queue by_age; };
 *   struct queue ages; queue_init(&ages);
 *   queue_init(&o->by_age); queue_insert_tail(&ages, &o->by_age);
 *   for (struct queue *q = queue_head(&ages); q != &ages; q = queue_next(q))
 *       use(queue_data(q, struct obj, by_age));
 */
#ifndef ORIENTD_QUEUE_H
#define ORIENTD_QUEUE_H

#include <stdbool.h>
#include <stddef.h>

struct queue {
    struct queue *prev, *next;
};

/* An empty list (for a head) or an unlisted link (for an element). */
static inline void queue_init(struct queue *q)
{
    q->prev = q->next = q;
}

/* True if the list at head h has no element. */
static inline bool queue_empty(const struct queue *h)
{
    return h->next == h;
}

/* True if link x is on a list (its neighbours are not itself). */
static inline bool queue_linked(const struct queue *x)
{
    return x->next != x;
}

/* Inserts x first (queue_insert_head) or last (queue_insert_tail) in the list at h; x must not
 * be on a list. */
static inline void queue_insert_head(struct queue *h, struct queue *x)
{
    x->next = h->next;
    x->prev = h;
    h->next->prev = x;
    h->next = x;
}

static inline void queue_insert_tail(struct queue *h, struct queue *x)
{
    x->prev = h->prev;
    x->next = h;
    h->prev->next = x;
    h->prev = x;
}

/* Takes x off its list; x is then unlisted. A no-op for an unlisted link. */
static inline void queue_remove(struct queue *x)
{
    x->next->prev = x->prev;
    x->prev->next = x->next;
    x->prev = x->next = x;
}

/* The first and last link of the list at h (h itself when it is empty), and a link's
 * neighbours: a walk ends when it comes back to h. */
static inline struct queue *queue_head(const struct queue *h)
{
    return h->next;
}

static inline struct queue *queue_last(const struct queue *h)
{
    return h->prev;
}

static inline struct queue *queue_next(const struct queue *x)
{
    return x->next;
}

static inline struct queue *queue_prev(const struct queue *x)
{
    return x->prev;
}

/* The element of `type` whose member `field` is the link q. */
#define queue_data(q, type, field) ((type *)(void *)((char *)(q)-offsetof(type, field)))

#endif /* ORIENTD_QUEUE_H */
