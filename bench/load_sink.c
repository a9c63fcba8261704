/* load_sink: `orient-load sink`, the bare reference for ingest. One socket, recvmmsg, no parsing:
 * what the machine can take from the sender when nothing is done with the datagrams. */
#define _GNU_SOURCE
#include "load_modes.h"
#include "load_net.h"

#include <errno.h>
#include <getopt.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <unistd.h>

typedef struct {
    long rcvbuf;
    double seconds;
    double idle;
    long expect;
} sink_opts;

static void sink_usage(FILE *out)
{
    fprintf(out,
            "usage: orient-load sink [--rcvbuf BYTES] [--seconds MAX] [--idle S] [--expect N]\n"
            "Prints 'sink listening on udp://127.0.0.1:PORT', then, once N datagrams came,\n"
            "S passed without any, or MAX passed: received=N bytes=B seconds=T\n");
}

static int sink_parse(int argc, char **argv, sink_opts *o)
{
    static const struct option longs[] = {
        {"rcvbuf", required_argument, 0, 'b'}, {"seconds", required_argument, 0, 's'},
        {"idle", required_argument, 0, 'i'},   {"expect", required_argument, 0, 'e'},
        {"help", no_argument, 0, 'h'},         {0, 0, 0, 0}};
    *o = (sink_opts){.seconds = 30, .idle = 0.5, .expect = 0};
    int c;
    while ((c = getopt_long(argc, argv, "", longs, NULL)) != -1) {
        switch (c) {
        case 'b':
            o->rcvbuf = load_arg_long("--rcvbuf", optarg, 0, 1L << 30);
            break;
        case 's':
            o->seconds = load_arg_double("--seconds", optarg, 0.01, 3600);
            break;
        case 'i':
            o->idle = load_arg_double("--idle", optarg, 0.01, 600);
            break;
        case 'e':
            o->expect = load_arg_long("--expect", optarg, 0, 1000000000L);
            break;
        case 'h':
            sink_usage(stdout);
            exit(0);
        default:
            sink_usage(stderr);
            return -1;
        }
    }
    return 0;
}

static int sink_loop(int fd, const sink_opts *o)
{
    static unsigned char buf[LOAD_BATCH][LOAD_DGRAM_MAX];
    struct iovec iov[LOAD_BATCH];
    struct mmsghdr msgs[LOAD_BATCH];
    unsigned long long received = 0, bytes = 0;
    uint64_t start = load_now_ns(), first = 0, last = 0;
    uint64_t give_up = start + (uint64_t)(o->seconds * 1e9), idle = (uint64_t)(o->idle * 1e9);
    for (;;) {
        for (int k = 0; k < LOAD_BATCH; k++) {
            iov[k] = (struct iovec){.iov_base = buf[k], .iov_len = LOAD_DGRAM_MAX};
            msgs[k].msg_hdr = (struct msghdr){.msg_iov = &iov[k], .msg_iovlen = 1};
        }
        int r = recvmmsg(fd, msgs, LOAD_BATCH, MSG_DONTWAIT, NULL);
        uint64_t now = load_now_ns();
        if (r > 0) {
            first = first ? first : now;
            last = now;
            received += (unsigned long long)r;
            for (int k = 0; k < r; k++) {
                bytes += msgs[k].msg_len;
            }
        } else if (r < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
            perror("orient-load sink: recvmmsg");
            return -1;
        } else {
            struct pollfd pfd = {.fd = fd, .events = POLLIN};
            (void)poll(&pfd, 1, 5);
        }
        if ((o->expect > 0 && received >= (unsigned long long)o->expect) || now >= give_up ||
            (first != 0 && now - last > idle)) {
            break;
        }
    }
    printf("received=%llu bytes=%llu seconds=%.6f\n", received, bytes,
           last > first ? (double)(last - first) / 1e9 : 0.0);
    fflush(stdout);
    return 0;
}

int load_sink_main(int argc, char **argv)
{
    sink_opts o;
    if (sink_parse(argc, argv, &o) != 0) {
        return 2;
    }
    int fd = load_udp_socket((int)o.rcvbuf);
    if (fd < 0) {
        return 1;
    }
    int got = 0;
    socklen_t len = sizeof got;
    (void)getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &got, &len);
    printf("sink listening on udp://127.0.0.1:%u rcvbuf=%d\n", (unsigned)load_local_port(fd), got);
    fflush(stdout);
    int rc = sink_loop(fd, &o) == 0 ? 0 : 1;
    close(fd);
    return rc;
}
