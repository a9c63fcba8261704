/* daemon/mmsg.h: batches of outgoing datagrams for one UDP socket, sent with sendmmsg and never
 * blocking. Owns struct mmsg_batch (opaque: it holds struct mmsghdr, a GNU type kept out of this
 * header); the ticker creates one for its frames and frees it.
 *
 * A datagram the socket will not take now (full send buffer) is dropped and counted in
 * stats.send_drops: the tick never waits and never retries later (the next keyframe heals the
 * loss). */
#ifndef ORIENTD_MMSG_H
#define ORIENTD_MMSG_H

#include <stddef.h>
#include <sys/socket.h>

#include "stats.h"

/* Datagrams per sendmmsg call: the kernel caps a call at UIO_MAXIOV (1024); 64 amortizes the
 * syscall well (the per-datagram cost dominates beyond) and keeps the batch at 4 KiB. */
#define MMSG_BATCH 64

struct mmsg_batch;

/* A new batch sending on fd (the socket's descriptor, uv_fileno) and counting into st
 * (borrowed); NULL if malloc fails. */
struct mmsg_batch *mmsg_batch_new(int fd, struct stats *st);
/* Frees b (queued datagrams are discarded). Accepts NULL. */
void mmsg_batch_free(struct mmsg_batch *b);
/* Queues one datagram; buf and to are borrowed until the batch is flushed (at most MMSG_BATCH
 * later, or by mmsg_batch_flush). */
void mmsg_batch_add(struct mmsg_batch *b, const struct sockaddr *to, socklen_t tolen,
                    const char *buf, size_t len);
/* Sends every queued datagram: what the socket refuses without blocking is dropped, counted. */
void mmsg_batch_flush(struct mmsg_batch *b);

#endif /* ORIENTD_MMSG_H */
