/* load_send: `orient-load send`, one process playing many senders. It builds a pool of set or
 * rotate datagrams up front (so the timed loop only calls sendmmsg), then sends them round-robin
 * from several source sockets, as fast as it can or at a given rate, bounded by count and time.
 * With --batch K each datagram is a batch of K set items, a game server's tick. */
#define _GNU_SOURCE
#include "load_modes.h"
#include "load_net.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

/* Sockets a sender may open: "many senders" without running out of descriptors. */
#define SEND_MAX_SOCKETS 256
/* Pool entries at least, so that even one name cycles through many distinct orientations. */
#define SEND_MIN_POOL  4096
#define SEND_MAX_NAMES 1000000
/* Items of one batch at most (--batch): 400 set items of ~150 bytes fill a UDP datagram. */
#define SEND_MAX_BATCH 400
/* Bytes of one item at most, and of a whole batch's envelope. */
#define SEND_ITEM_MAX    320
#define SEND_BATCH_EXTRA 64

typedef enum { SEND_SET, SEND_ROTATE, SEND_MIXED } send_op;

typedef struct {
    const char *to;
    long names;
    send_op op;
    long count;
    double seconds;
    double rate; /* datagrams per second; 0: as fast as possible */
    long sockets;
    double malformed_pct;
    const char *prefix;
    const char *extra; /* appended inside every valid datagram, e.g. ,"mode":"snap" */
    int digits;        /* significant digits of every number (17: exact doubles) */
    long batch;        /* set items per datagram; 0: plain requests */
    uint64_t seed;
} send_opts;

typedef struct {
    char *bytes; /* one allocation holding every datagram */
    struct iovec *iov;
    unsigned char *bad; /* 1 where the entry is deliberately malformed */
    size_t n;
} send_pool;

/* Datagrams the daemon must reject, one per error path worth keeping warm during a soak. */
static const char *const send_malformed[] = {
    "not json at all",
    "{\"op\":\"set\",\"name\":\"obj/bad\",\"q\":[1,2,3]}",
    "{\"op\":\"warp\",\"name\":\"obj/bad\"}",
    "[1,2,3]",
    "{\"op\":\"set\",\"name\":\"bad name\",\"q\":[1,0,0,0]}",
    "{\"op\":\"set\",\"name\":\"obj/bad\",\"q\":[1e999,0,0,0]}",
    "{\"op\":\"set\",\"name\":\"obj/bad\",\"q\":[0,0,0,0]}",
    "{\"op\":\"set\",\"name\":\"obj/bad\",\"q\":[1,0,",
    "{\"op\":\"set\",\"name\":\"obj/bad\",\"name\":\"obj/b\",\"q\":[1,0,0,0]}",
    "{\"op\":\"rotate\",\"name\":\"obj/bad\",\"axis\":[0,0,0],\"angle\":1}",
};
#define SEND_N_MALFORMED (sizeof send_malformed / sizeof send_malformed[0])

static void send_usage(FILE *out)
{
    fprintf(out,
            "usage: orient-load send --to HOST:PORT [options]\n"
            "  --names N          distinct object names (default 100)\n"
            "  --op set|rotate|mixed   (default set)\n"
            "  --count N          datagrams to send at most (default 1000000)\n"
            "  --seconds S        time to send at most (default 1)\n"
            "  --rate R           datagrams per second, 0 = as fast as possible (default 0)\n"
            "  --sockets K        source sockets, used round-robin per batch (default 4)\n"
            "  --malformed-pct P  share of deliberately invalid datagrams (default 0)\n"
            "  --prefix P         name prefix (default obj/)\n"
            "  --extra JSON       text added to every valid request, e.g. ',\"mode\":\"snap\"'\n"
            "  --seed N           generator seed (default 1)\n"
            "  --digits D         significant digits per number, 1..17 (default 17)\n"
            "  --batch K          send batches of K set items with a position (default 0: plain)\n"
            "Prints: sent=N malformed=M seconds=T rate=R (datagrams; items=I with --batch)\n");
}

static int send_parse(int argc, char **argv, send_opts *o)
{
    static const struct option longs[] = {{"to", required_argument, 0, 't'},
                                          {"names", required_argument, 0, 'n'},
                                          {"op", required_argument, 0, 'o'},
                                          {"count", required_argument, 0, 'c'},
                                          {"seconds", required_argument, 0, 's'},
                                          {"rate", required_argument, 0, 'r'},
                                          {"sockets", required_argument, 0, 'k'},
                                          {"malformed-pct", required_argument, 0, 'm'},
                                          {"prefix", required_argument, 0, 'p'},
                                          {"extra", required_argument, 0, 'e'},
                                          {"seed", required_argument, 0, 'S'},
                                          {"digits", required_argument, 0, 'd'},
                                          {"batch", required_argument, 0, 'b'},
                                          {"help", no_argument, 0, 'h'},
                                          {0, 0, 0, 0}};
    *o = (send_opts){.names = 100,
                     .op = SEND_SET,
                     .count = 1000000,
                     .seconds = 1.0,
                     .sockets = 4,
                     .prefix = "obj/",
                     .extra = "",
                     .seed = 1,
                     .digits = 17};
    int c;
    while ((c = getopt_long(argc, argv, "", longs, NULL)) != -1) {
        switch (c) {
        case 't':
            o->to = optarg;
            break;
        case 'n':
            o->names = load_arg_long("--names", optarg, 1, SEND_MAX_NAMES);
            break;
        case 'o':
            if (strcmp(optarg, "set") == 0) {
                o->op = SEND_SET;
            } else if (strcmp(optarg, "rotate") == 0) {
                o->op = SEND_ROTATE;
            } else if (strcmp(optarg, "mixed") == 0) {
                o->op = SEND_MIXED;
            } else {
                fprintf(stderr, "orient-load send: --op is set, rotate or mixed\n");
                return -1;
            }
            break;
        case 'c':
            o->count = load_arg_long("--count", optarg, 1, 1000000000L);
            break;
        case 's':
            o->seconds = load_arg_double("--seconds", optarg, 0.001, 3600);
            break;
        case 'r':
            o->rate = load_arg_double("--rate", optarg, 0, 1e8);
            break;
        case 'k':
            o->sockets = load_arg_long("--sockets", optarg, 1, SEND_MAX_SOCKETS);
            break;
        case 'm':
            o->malformed_pct = load_arg_double("--malformed-pct", optarg, 0, 100);
            break;
        case 'p':
            o->prefix = optarg;
            break;
        case 'e':
            o->extra = optarg;
            break;
        case 'S':
            o->seed = (uint64_t)load_arg_long("--seed", optarg, 1, 1L << 62);
            break;
        case 'd':
            o->digits = (int)load_arg_long("--digits", optarg, 1, 17);
            break;
        case 'b':
            o->batch = load_arg_long("--batch", optarg, 0, SEND_MAX_BATCH);
            break;
        case 'h':
            send_usage(stdout);
            exit(0);
        default:
            send_usage(stderr);
            return -1;
        }
    }
    if (o->to == NULL) {
        send_usage(stderr);
        return -1;
    }
    return 0;
}

/* A uniformly random unit quaternion (Shoemake's method), scalar first. */
static void send_random_quat(load_rng *rng, double q[4])
{
    double u1 = load_rng_unit(rng), u2 = load_rng_unit(rng), u3 = load_rng_unit(rng);
    double a = sqrt(1.0 - u1), b = sqrt(u1), tau = 6.283185307179586;
    q[0] = a * sin(tau * u2);
    q[1] = a * cos(tau * u2);
    q[2] = b * sin(tau * u3);
    q[3] = b * cos(tau * u3);
}

static int send_format(const send_opts *o, load_rng *rng, size_t i, char *buf, size_t cap)
{
    long name = (long)(i % (size_t)o->names);
    send_op op = o->op;
    if (op == SEND_MIXED) {
        op = (load_rng_next(rng) & 1) ? SEND_SET : SEND_ROTATE;
    }
    if (op == SEND_SET) {
        double q[4];
        send_random_quat(rng, q);
        int d = o->digits;
        return snprintf(buf, cap,
                        "{\"op\":\"set\",\"name\":\"%s%06ld\",\"q\":[%.*g,%.*g,%.*g,%.*g]%s}",
                        o->prefix, name, d, q[0], d, q[1], d, q[2], d, q[3], o->extra);
    }
    double axis[4];
    send_random_quat(rng, axis); /* its vector part is a random direction, not yet unit */
    double len = sqrt(axis[1] * axis[1] + axis[2] * axis[2] + axis[3] * axis[3]);
    if (len < 1e-6) {
        axis[1] = len = 1.0;
    }
    double angle = (load_rng_unit(rng) - 0.5) * 0.2;
    int d = o->digits;
    return snprintf(buf, cap,
                    "{\"op\":\"rotate\",\"name\":\"%s%06ld\",\"axis\":[%.*g,%.*g,%.*g],"
                    "\"angle\":%.*g%s}",
                    o->prefix, name, d, axis[1] / len, d, axis[2] / len, d, axis[3] / len, d, angle,
                    o->extra);
}

/* A batch of o->batch set items, names cycling from i * batch, each with a position: the shape
 * of a game server's tick. */
static int send_format_batch(const send_opts *o, load_rng *rng, size_t i, char *buf, size_t cap)
{
    size_t n = (size_t)snprintf(buf, cap, "{\"op\":\"batch\",\"items\":[");
    for (long k = 0; k < o->batch && n < cap; k++) {
        double q[4];
        send_random_quat(rng, q);
        long name = (long)((i * (size_t)o->batch + (size_t)k) % (size_t)o->names);
        int d = o->digits;
        int m = snprintf(buf + n, cap - n,
                         "%s{\"op\":\"set\",\"name\":\"%s%06ld\",\"q\":[%.*g,%.*g,%.*g,%.*g],"
                         "\"p\":[%.6g,%.6g,%.6g]%s}",
                         k ? "," : "", o->prefix, name, d, q[0], d, q[1], d, q[2], d, q[3],
                         100 * load_rng_unit(rng), 100 * load_rng_unit(rng), 2 * load_rng_unit(rng),
                         o->extra);
        if (m < 0)
            return -1;
        n += (size_t)m;
    }
    if (n + 3 > cap)
        return (int)cap; /* does not fit: the caller reports it */
    memcpy(buf + n, "]}", 3);
    return (int)n + 2;
}

static void send_pool_free(send_pool *p)
{
    free(p->bytes);
    free(p->iov);
    free(p->bad);
}

static int send_pool_build(const send_opts *o, send_pool *p)
{
    size_t n = (size_t)(o->names > SEND_MIN_POOL ? o->names : SEND_MIN_POOL);
    size_t stride = SEND_ITEM_MAX; /* longest valid request: prefix up to ~150 bytes plus extra */
    if (o->batch > 0) { /* enough batches to cycle every name a few times, at most 64 MiB */
        stride = (size_t)o->batch * SEND_ITEM_MAX + SEND_BATCH_EXTRA;
        n = (size_t)o->names / (size_t)o->batch * 4 + 16;
        if (n * stride > (64u << 20))
            n = (64u << 20) / stride;
    }
    if (strlen(o->prefix) > 100 || strlen(o->extra) > 100) {
        fprintf(stderr, "orient-load send: --prefix and --extra are at most 100 bytes\n");
        return -1;
    }
    *p = (send_pool){
        .bytes = malloc(n * stride), .iov = calloc(n, sizeof *p->iov), .bad = calloc(n, 1), .n = n};
    if (p->bytes == NULL || p->iov == NULL || p->bad == NULL) {
        send_pool_free(p);
        fprintf(stderr, "orient-load send: out of memory for %zu datagrams\n", n);
        return -1;
    }
    load_rng rng = {.state = o->seed * 0x9E3779B97F4A7C15ULL | 1};
    for (size_t i = 0; i < n; i++) {
        char *buf = p->bytes + i * stride;
        int len;
        if (o->malformed_pct > 0 && load_rng_unit(&rng) * 100.0 < o->malformed_pct) {
            const char *bad = send_malformed[load_rng_next(&rng) % SEND_N_MALFORMED];
            len = snprintf(buf, stride, "%s", bad);
            p->bad[i] = 1;
        } else if (o->batch > 0) {
            len = send_format_batch(o, &rng, i, buf, stride);
        } else {
            len = send_format(o, &rng, i, buf, stride);
        }
        if (len < 0 || (size_t)len >= stride) {
            send_pool_free(p);
            fprintf(stderr, "orient-load send: datagram %zu does not fit\n", i);
            return -1;
        }
        p->iov[i] = (struct iovec){.iov_base = buf, .iov_len = (size_t)len};
    }
    return 0;
}

/* Sends msgs[0..n) on fd, waiting for room when the socket buffer is full. Returns 0 or -1. */
static int send_all(int fd, struct mmsghdr *msgs, unsigned n)
{
    unsigned done = 0;
    while (done < n) {
        int r = sendmmsg(fd, msgs + done, n - done, 0);
        if (r > 0) {
            done += (unsigned)r;
            continue;
        }
        if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
            struct pollfd pfd = {.fd = fd, .events = POLLOUT};
            (void)poll(&pfd, 1, 10);
            continue;
        }
        if (r < 0 && errno == ECONNREFUSED) {
            continue; /* an ICMP error from an earlier datagram: the target is not up (yet) */
        }
        perror("orient-load send: sendmmsg");
        return -1;
    }
    return 0;
}

static int send_loop(const send_opts *o, const send_pool *p, const int *fds)
{
    struct mmsghdr msgs[LOAD_BATCH];
    memset(msgs, 0, sizeof msgs);
    unsigned batch = LOAD_BATCH;
    if (o->rate > 0 && o->rate < LOAD_BATCH * 1000.0) {
        /* Paced: keep batches at 1 kHz or more so the rate is smooth, not bursty. */
        batch = (unsigned)(o->rate / 1000.0) + 1;
    }
    long sent = 0, malformed = 0;
    size_t next = 0;
    uint64_t start = load_now_ns();
    uint64_t stop = start + (uint64_t)(o->seconds * 1e9);
    uint64_t now = start;
    for (long b = 0; sent < o->count && now < stop; b++) {
        unsigned n = batch;
        if ((long)n > o->count - sent) {
            n = (unsigned)(o->count - sent);
        }
        for (unsigned i = 0; i < n; i++) {
            msgs[i].msg_hdr.msg_iov = &p->iov[next];
            msgs[i].msg_hdr.msg_iovlen = 1;
            malformed += p->bad[next];
            next = next + 1 == p->n ? 0 : next + 1;
        }
        if (send_all(fds[b % o->sockets], msgs, n) != 0) {
            return -1;
        }
        sent += n;
        if (o->rate > 0) {
            load_sleep_until(start + (uint64_t)((double)sent / o->rate * 1e9));
        }
        now = load_now_ns();
    }
    double secs = (double)(now - start) / 1e9;
    printf("sent=%ld malformed=%ld seconds=%.6f rate=%.0f items=%ld\n", sent, malformed, secs,
           secs > 0 ? (double)sent / secs : 0.0, o->batch > 0 ? sent * o->batch : sent);
    fflush(stdout);
    return 0;
}

int load_send_main(int argc, char **argv)
{
    send_opts o;
    struct sockaddr_in to;
    if (send_parse(argc, argv, &o) != 0 || load_parse_addr(o.to, &to) != 0) {
        return 2;
    }
    send_pool pool;
    if (send_pool_build(&o, &pool) != 0) {
        return 1;
    }
    int fds[SEND_MAX_SOCKETS];
    int rc = 0;
    long opened = 0;
    for (; opened < o.sockets; opened++) {
        fds[opened] = load_udp_socket(0);
        if (fds[opened] < 0 || connect(fds[opened], (const struct sockaddr *)&to, sizeof to) != 0) {
            if (fds[opened] >= 0) {
                perror("orient-load send: connect");
                close(fds[opened]);
            }
            rc = 1;
            break;
        }
    }
    if (rc == 0 && send_loop(&o, &pool, fds) != 0) {
        rc = 1;
    }
    for (long i = 0; i < opened; i++) {
        close(fds[i]);
    }
    send_pool_free(&pool);
    return rc;
}
