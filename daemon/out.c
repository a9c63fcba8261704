/* daemon/out.c: non-blocking reply sends and sendmmsg batches (see out.h). */
#define _GNU_SOURCE /* sendmmsg */
#include "out.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

struct out_batch {
    int fd;
    struct stats *st;
    size_t n;
    struct mmsghdr msgs[OUT_BATCH];
    struct iovec iov[OUT_BATCH];
};

int out_reply(uv_udp_t *udp, struct stats *st, const struct sockaddr *to, const char *buf,
              size_t len)
{
    uv_buf_t b = uv_buf_init((char *)buf, (unsigned)len);
    int rc = uv_udp_try_send(udp, &b, 1, to);
    if (rc >= 0) {
        st->datagrams_out++;
        st->bytes_out += len;
        return 0;
    }
    st->send_drops++;
    return rc;
}

struct out_batch *out_batch_new(int fd, struct stats *st)
{
    struct out_batch *b = calloc(1, sizeof *b);
    if (b != NULL) {
        b->fd = fd;
        b->st = st;
    }
    return b;
}

void out_batch_free(struct out_batch *b)
{
    free(b);
}

void out_batch_add(struct out_batch *b, const struct sockaddr *to, socklen_t tolen, const char *buf,
                   size_t len)
{
    size_t i = b->n;
    b->iov[i].iov_base = (void *)buf;
    b->iov[i].iov_len = len;
    memset(&b->msgs[i], 0, sizeof b->msgs[i]);
    b->msgs[i].msg_hdr.msg_name = (void *)to;
    b->msgs[i].msg_hdr.msg_namelen = tolen;
    b->msgs[i].msg_hdr.msg_iov = &b->iov[i];
    b->msgs[i].msg_hdr.msg_iovlen = 1;
    if (++b->n == OUT_BATCH) {
        out_batch_flush(b);
    }
}

void out_batch_flush(struct out_batch *b)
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
