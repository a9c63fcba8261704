/* daemon/out.h: outgoing datagrams that never block. Owns the sendmmsg batch used for frames.
 *
 * Replies go out one at a time with uv_udp_try_send; frames, many datagrams a tick, are batched
 * into sendmmsg(MSG_DONTWAIT) calls on the socket's descriptor. Either way a datagram the
 * socket will not take now (full send buffer) is dropped and counted in stats.send_drops: the
 * tick never waits and never retries later (the next keyframe heals the loss). */
#ifndef ORIENTD_OUT_H
#define ORIENTD_OUT_H

#include <stddef.h>
#include <sys/socket.h>
#include <uv.h>

#include "stats.h"

/* Datagrams per sendmmsg call: the kernel caps a call at UIO_MAXIOV (1024); 64 amortizes the
 * syscall well (the per-datagram cost dominates beyond) and keeps the batch at 4 KiB. */
#define OUT_BATCH 64

/* Opaque (it holds struct mmsghdr, a GNU type kept out of this header). */
struct out_batch;

/* Sends one reply of len bytes to `to` without blocking; counts it or its drop in st. Returns 0
 * or a negative libuv error (UV_EAGAIN: dropped). */
int out_reply(uv_udp_t *udp, struct stats *st, const struct sockaddr *to, const char *buf,
              size_t len);

/* A new batch sending on fd (the socket's descriptor, uv_fileno) and counting into st
 * (borrowed); NULL if malloc fails. */
struct out_batch *out_batch_new(int fd, struct stats *st);
/* Frees b (queued datagrams are discarded). Accepts NULL. */
void out_batch_free(struct out_batch *b);
/* Queues one datagram; buf and to are borrowed until the batch is flushed (at most OUT_BATCH
 * later, or by out_batch_flush). */
void out_batch_add(struct out_batch *b, const struct sockaddr *to, socklen_t tolen, const char *buf,
                   size_t len);
/* Sends every queued datagram: what the socket refuses without blocking is dropped, counted. */
void out_batch_flush(struct out_batch *b);

#endif /* ORIENTD_OUT_H */
