/* load_blast: `orient-load blast`, the bare reference for fan-out. It replays the datagrams of one
 * captured frame to every listed socket on a fixed tick, with sendmmsg on one socket and without
 * waiting (a full buffer drops the datagram), as the daemon must: what the machine can deliver
 * when no smoothing, encoding or bookkeeping is done. */
#define _GNU_SOURCE
#include "load_modes.h"
#include "load_net.h"

#include <arpa/inet.h>
#include <errno.h>
#include <getopt.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#define BLAST_MAX_PORTS 10000
#define BLAST_MAX_PARTS 4096

typedef struct {
    const char *ports_file;
    const char *frame_file;
    double hz;
    double seconds;
    bool restart; /* after a late tick wait a whole period (orientd's rule), else go on at once */
} blast_opts;

typedef struct {
    struct sockaddr_in *to;
    size_t n_to;
    unsigned char *bytes;
    struct iovec *parts;
    size_t n_parts;
} blast_plan;

static void blast_usage(FILE *out)
{
    fprintf(out,
            "usage: orient-load blast --ports-file F --frame FILE [--hz 60] [--seconds 2]\n"
            "                         [--overrun restart|continue]\n"
            "  --overrun   after a tick longer than the period: restart the schedule a whole\n"
            "              period later, as orientd does (default), or start the next at once\n"
            "Prints: sent=N drops=D ticks=T overruns=O seconds=S\n");
}

static int blast_parse(int argc, char **argv, blast_opts *o)
{
    static const struct option longs[] = {{"ports-file", required_argument, 0, 'p'},
                                          {"frame", required_argument, 0, 'f'},
                                          {"hz", required_argument, 0, 'z'},
                                          {"seconds", required_argument, 0, 's'},
                                          {"overrun", required_argument, 0, 'o'},
                                          {"help", no_argument, 0, 'h'},
                                          {0, 0, 0, 0}};
    *o = (blast_opts){.hz = 60, .seconds = 2, .restart = true};
    int c;
    while ((c = getopt_long(argc, argv, "", longs, NULL)) != -1) {
        switch (c) {
        case 'p':
            o->ports_file = optarg;
            break;
        case 'f':
            o->frame_file = optarg;
            break;
        case 'z':
            o->hz = load_arg_double("--hz", optarg, 1, 1000);
            break;
        case 's':
            o->seconds = load_arg_double("--seconds", optarg, 0.01, 3600);
            break;
        case 'o':
            if (strcmp(optarg, "restart") != 0 && strcmp(optarg, "continue") != 0) {
                blast_usage(stderr);
                return -1;
            }
            o->restart = strcmp(optarg, "restart") == 0;
            break;
        case 'h':
            blast_usage(stdout);
            exit(0);
        default:
            blast_usage(stderr);
            return -1;
        }
    }
    if (o->ports_file == NULL || o->frame_file == NULL) {
        blast_usage(stderr);
        return -1;
    }
    return 0;
}

static void blast_free(blast_plan *p)
{
    free(p->to);
    free(p->bytes);
    free(p->parts);
}

static int blast_read_ports(blast_plan *p, const char *path)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        perror(path);
        return -1;
    }
    p->to = calloc(BLAST_MAX_PORTS, sizeof *p->to);
    unsigned port;
    while (p->to != NULL && p->n_to < BLAST_MAX_PORTS && fscanf(f, "%u", &port) == 1) {
        if (port == 0 || port > 65535) {
            break;
        }
        struct sockaddr_in *a = &p->to[p->n_to++];
        a->sin_family = AF_INET;
        a->sin_port = htons((uint16_t)port);
        a->sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    }
    fclose(f);
    if (p->n_to == 0) {
        fprintf(stderr, "orient-load blast: no ports in %s\n", path);
        return -1;
    }
    return 0;
}

static int blast_read_frame(blast_plan *p, const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        perror(path);
        return -1;
    }
    size_t cap = 1 << 20;
    p->bytes = malloc(cap);
    size_t len = p->bytes ? fread(p->bytes, 1, cap, f) : 0;
    fclose(f);
    p->parts = calloc(BLAST_MAX_PARTS, sizeof *p->parts);
    if (p->parts == NULL) {
        return -1;
    }
    for (size_t off = 0; off + 2 <= len && p->n_parts < BLAST_MAX_PARTS;) {
        size_t n = (size_t)p->bytes[off] | (size_t)p->bytes[off + 1] << 8;
        if (n == 0 || n > LOAD_DGRAM_MAX || off + 2 + n > len) {
            break;
        }
        p->parts[p->n_parts++] = (struct iovec){.iov_base = p->bytes + off + 2, .iov_len = n};
        off += 2 + n;
    }
    if (p->n_parts == 0) {
        fprintf(stderr, "orient-load blast: no datagrams in %s\n", path);
        return -1;
    }
    return 0;
}

/* One tick: every part to every socket. Returns datagrams sent; drops are added to *drops. */
static long blast_tick(int fd, const blast_plan *p, unsigned long long *drops)
{
    struct mmsghdr msgs[LOAD_BATCH];
    size_t total = p->n_to * p->n_parts, i = 0;
    long sent = 0;
    while (i < total) {
        unsigned n = 0;
        for (size_t j = i; j < total && n < LOAD_BATCH; j++, n++) {
            msgs[n].msg_hdr = (struct msghdr){.msg_name = (void *)&p->to[j / p->n_parts],
                                              .msg_namelen = sizeof(struct sockaddr_in),
                                              .msg_iov = &p->parts[j % p->n_parts],
                                              .msg_iovlen = 1};
        }
        int r = sendmmsg(fd, msgs, n, MSG_DONTWAIT);
        if (r > 0) {
            sent += r;
            i += (size_t)r;
        } else if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS ||
                             errno == ECONNREFUSED)) {
            (*drops)++; /* as the daemon does: drop this datagram, never wait */
            i++;
        } else {
            perror("orient-load blast: sendmmsg");
            return -1;
        }
    }
    return sent;
}

static int blast_run(const blast_opts *o, const blast_plan *p)
{
    int fd = load_udp_socket(0);
    if (fd < 0) {
        return -1;
    }
    uint64_t period = (uint64_t)(1e9 / o->hz);
    uint64_t start = load_now_ns(), end = start + (uint64_t)(o->seconds * 1e9);
    uint64_t next = start;
    unsigned long long sent = 0, drops = 0, ticks = 0, overruns = 0;
    uint64_t now = start;
    while (now < end) {
        long r = blast_tick(fd, p, &drops);
        if (r < 0) {
            close(fd);
            return -1;
        }
        sent += (unsigned long long)r;
        ticks++;
        next += period;
        now = load_now_ns();
        if (now > next) {
            /* Late: never a burst of catch-up ticks. orientd's rule (restart) waits a whole
             * period from now; continue starts the next tick at once. */
            overruns++;
            next = o->restart ? now + period : now;
            if (o->restart) {
                load_sleep_until(next);
                now = load_now_ns();
            }
        } else {
            load_sleep_until(next);
            now = load_now_ns();
        }
    }
    close(fd);
    printf("sent=%llu drops=%llu ticks=%llu overruns=%llu seconds=%.6f parts=%zu\n", sent, drops,
           ticks, overruns, (double)(now - start) / 1e9, p->n_parts);
    fflush(stdout);
    return 0;
}

int load_blast_main(int argc, char **argv)
{
    blast_opts o;
    if (blast_parse(argc, argv, &o) != 0) {
        return 2;
    }
    blast_plan plan = {0};
    int rc = 1;
    if (blast_read_ports(&plan, o.ports_file) == 0 && blast_read_frame(&plan, o.frame_file) == 0 &&
        blast_run(&o, &plan) == 0) {
        rc = 0;
    }
    blast_free(&plan);
    return rc;
}
