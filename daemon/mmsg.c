/* daemon/mmsg.c: sendmmsg batches that never block (see mmsg.h). */
#define _GNU_SOURCE /* sendmmsg */
#include "mmsg.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

struct mmsg_batch {
    int fd;
    struct stats *st;
    size_t n;
    struct mmsghdr msgs[MMSG_BATCH];
    struct iovec iov[MMSG_BATCH];
};

struct mmsg_batch *mmsg_batch_new(int fd, struct stats *st)
{
    struct mmsg_batch *b = calloc(1, sizeof *b);
    if (b != NULL) {
        b->fd = fd;
        b->st = st;
    }
    return b;
}

void mmsg_batch_free(struct mmsg_batch *b)
{
    free(b);
}

void mmsg_batch_add(struct mmsg_batch *b, const struct sockaddr *to, socklen_t tolen,
                    const char *buf, size_t len)
{
    size_t i = b->n;
    b->iov[i].iov_base = (void *)buf;
    b->iov[i].iov_len = len;
    memset(&b->msgs[i], 0, sizeof b->msgs[i]);
    b->msgs[i].msg_hdr.msg_name = (void *)to;
    b->msgs[i].msg_hdr.msg_namelen = tolen;
    b->msgs[i].msg_hdr.msg_iov = &b->iov[i];
    b->msgs[i].msg_hdr.msg_iovlen = 1;
    if (++b->n == MMSG_BATCH) {
        mmsg_batch_flush(b);
    }
}

void mmsg_batch_flush(struct mmsg_batch *b)
{
    size_t off = 0;
    while (off < b->n) {
        int r = sendmmsg(b->fd, b->msgs + off, (unsigned)(b->n - off), MSG_DONTWAIT);
        if (r > 0) {
            for (int i = 0; i < r; i++) {
                b->st->bytes_out += b->iov[off + (size_t)i].iov_len;
            }
            b->st->datagrams_out += (uint64_t)r;
            off += (size_t)r;
            continue;
        }
        if (r < 0 && errno == EINTR) {
            continue;
        }
        if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
            /* The send buffer is full: everything left in this batch would fail the same way. */
            b->st->send_drops += b->n - off;
            break;
        }
        /* Any other error belongs to this one datagram (an unreachable destination): skip it. */
        b->st->send_drops++;
        off++;
    }
    b->n = 0;
}
