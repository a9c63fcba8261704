/* load_sub: `orient-load subscribe` (many subscribers of orientd in one process) and
 * `orient-load listen` (the same sockets and receive loop with no daemon, for the bare sendmmsg
 * reference). Both count datagrams, bytes and complete frames inside a timed window. */
#define _GNU_SOURCE
#include "load_modes.h"
#include "load_rx.h"

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A subscriber without a confirmation after this long sends its subscribe again. */
#define SUB_RESEND_NS 1000000000ull
/* How often the renewal and resend scan over all sockets runs. */
#define SUB_SCAN_NS 100000000ull

typedef struct {
    const char *to;
    long subs;
    long rcvbuf;
    const char *filter;
    long hz;
    long tick_step;
    double warmup;
    double seconds;
    double renew;
    double churn; /* subscribers replaced per second */
    const char *dump;
    const char *ports_file;
    double handshake;
    double idle;
} sub_opts;

static void sub_usage(FILE *out, const char *mode)
{
    fprintf(out,
            "usage: orient-load %s [options]\n"
            "  --subs N           sockets (subscribers) in this process (default 1)\n"
            "  --rcvbuf BYTES     receive buffer of each socket (default: kernel default)\n"
            "  --seconds S        counting window (default 2)\n"
            "subscribe only:\n"
            "  --to HOST:PORT     the daemon (required)\n"
            "  --filter GLOB      subscribe filter (default: none, all objects)\n"
            "  --hz H             subscribe rate (default: the daemon's tick rate)\n"
            "  --tick-step K      ticks between two frames, tick_hz/hz (default 1)\n"
            "  --warmup S         time between the last confirmation and the window (default 0.5)\n"
            "  --renew S          repeat subscribe this often (default 3)\n"
            "  --churn R          replace R subscribers per second (default 0)\n"
            "  --handshake S      give up waiting for confirmations after S (default 10)\n"
            "  --dump FILE        write one complete frame of the first subscriber to FILE\n"
            "listen only:\n"
            "  --ports-file FILE  write the sockets' ports there, one a line\n"
            "  --idle S           end the window early after S without datagrams (default 0.5)\n"
            "Prints: sockets= subscribed= datagrams= bytes= frames= lost= seconds= ...\n"
            "  (subscribe also expected_frames= missed_frames=, by tick number)\n",
            mode);
}

static int sub_parse(int argc, char **argv, sub_opts *o)
{
    static const struct option longs[] = {{"to", required_argument, 0, 't'},
                                          {"subs", required_argument, 0, 'n'},
                                          {"rcvbuf", required_argument, 0, 'b'},
                                          {"filter", required_argument, 0, 'f'},
                                          {"hz", required_argument, 0, 'z'},
                                          {"tick-step", required_argument, 0, 'k'},
                                          {"warmup", required_argument, 0, 'w'},
                                          {"seconds", required_argument, 0, 's'},
                                          {"renew", required_argument, 0, 'r'},
                                          {"churn", required_argument, 0, 'c'},
                                          {"dump", required_argument, 0, 'd'},
                                          {"ports-file", required_argument, 0, 'p'},
                                          {"handshake", required_argument, 0, 'H'},
                                          {"idle", required_argument, 0, 'i'},
                                          {"help", no_argument, 0, 'h'},
                                          {0, 0, 0, 0}};
    *o = (sub_opts){.subs = 1,
                    .tick_step = 1,
                    .warmup = 0.5,
                    .seconds = 2,
                    .renew = 3,
                    .handshake = 10,
                    .idle = 0.5};
    int c;
    while ((c = getopt_long(argc, argv, "", longs, NULL)) != -1) {
        switch (c) {
        case 't':
            o->to = optarg;
            break;
        case 'n':
            o->subs = load_arg_long("--subs", optarg, 1, 10000);
            break;
        case 'b':
            o->rcvbuf = load_arg_long("--rcvbuf", optarg, 0, 1L << 30);
            break;
        case 'f':
            o->filter = optarg;
            break;
        case 'z':
            o->hz = load_arg_long("--hz", optarg, 1, 1000);
            break;
        case 'k':
            o->tick_step = load_arg_long("--tick-step", optarg, 1, 1000);
            break;
        case 'w':
            o->warmup = load_arg_double("--warmup", optarg, 0, 60);
            break;
        case 's':
            o->seconds = load_arg_double("--seconds", optarg, 0.01, 3600);
            break;
        case 'r':
            o->renew = load_arg_double("--renew", optarg, 0.05, 3600);
            break;
        case 'c':
            o->churn = load_arg_double("--churn", optarg, 0, 10000);
            break;
        case 'd':
            o->dump = optarg;
            break;
        case 'p':
            o->ports_file = optarg;
            break;
        case 'H':
            o->handshake = load_arg_double("--handshake", optarg, 0.01, 600);
            break;
        case 'i':
            o->idle = load_arg_double("--idle", optarg, 0.01, 600);
            break;
        case 'h':
            sub_usage(stdout, argv[0]);
            exit(0);
        default:
            sub_usage(stderr, argv[0]);
            return -1;
        }
    }
    return 0;
}

/* Resends unconfirmed subscribes and renews confirmed ones that are due. */
static void sub_scan(rx_set *set, uint64_t now, uint64_t renew_ns)
{
    for (size_t i = 0; i < set->n; i++) {
        rx_sock *s = &set->socks[i];
        uint64_t due = s->phase == RX_SUBSCRIBED ? renew_ns : SUB_RESEND_NS;
        if (now - s->sent_sub_ns >= due) {
            rx_subscribe(set, i, now);
        }
    }
}

static int sub_handshake(rx_set *set, const sub_opts *o)
{
    uint64_t start = load_now_ns();
    for (size_t i = 0; i < set->n; i++) {
        rx_subscribe(set, i, start);
    }
    uint64_t deadline = start + (uint64_t)(o->handshake * 1e9);
    uint64_t now = start;
    while (rx_count_subscribed(set) < set->n && now < deadline) {
        if (rx_pump(set, 10) < 0) {
            return -1;
        }
        now = load_now_ns();
        sub_scan(set, now, UINT64_MAX);
    }
    printf("ready subscribed=%zu of %zu in %.1f ms\n", rx_count_subscribed(set), set->n,
           (double)(now - start) / 1e6);
    fflush(stdout);
    return 0;
}

static int sub_window(rx_set *set, const sub_opts *o)
{
    uint64_t now = load_now_ns();
    set->window_start = now + (uint64_t)(o->warmup * 1e9);
    set->window_end = set->window_start + (uint64_t)(o->seconds * 1e9);
    uint64_t renew_ns = (uint64_t)(o->renew * 1e9);
    uint64_t next_scan = now + SUB_SCAN_NS;
    uint64_t churn_ns = o->churn > 0 ? (uint64_t)(1e9 / o->churn) : 0;
    uint64_t next_churn = churn_ns ? now + churn_ns : UINT64_MAX;
    size_t churn_next = 0;
    while (now < set->window_end) {
        if (rx_pump(set, 5) < 0) {
            return -1;
        }
        now = load_now_ns();
        if (now >= next_scan) {
            sub_scan(set, now, renew_ns);
            next_scan = now + SUB_SCAN_NS;
        }
        while (now >= next_churn) {
            if (rx_churn(set, churn_next++ % set->n, now) != 0) {
                return -1;
            }
            next_churn += churn_ns;
        }
    }
    return 0;
}

int load_sub_main(int argc, char **argv)
{
    sub_opts o;
    struct sockaddr_in to;
    if (sub_parse(argc, argv, &o) != 0) {
        return 2;
    }
    if (o.to == NULL || load_parse_addr(o.to, &to) != 0) {
        sub_usage(stderr, "subscribe");
        return 2;
    }
    char fields[256] = "";
    int len = 0;
    if (o.filter != NULL) {
        len = snprintf(fields, sizeof fields, "\"filter\":[\"%s\"]", o.filter);
    }
    if (len >= 0 && o.hz > 0 && (size_t)len < sizeof fields) {
        len += snprintf(fields + len, sizeof fields - (size_t)len, "%s\"hz\":%ld",
                        len > 0 ? "," : "", o.hz);
    }
    if (len < 0 || (size_t)len >= sizeof fields) {
        fprintf(stderr, "orient-load subscribe: --filter too long\n");
        return 2;
    }
    rx_set set;
    if (rx_open(&set, (size_t)o.subs, (int)o.rcvbuf, &to, fields, (int)o.tick_step) != 0) {
        return 1;
    }
    set.capture = o.dump != NULL;
    int rc = 0;
    if (sub_handshake(&set, &o) != 0 || sub_window(&set, &o) != 0) {
        rc = 1;
    }
    rx_unsubscribe_all(&set);
    rx_flush(&set);
    rx_print_totals(&set, stdout);
    if (rc == 0 && o.dump != NULL && rx_write_capture(&set, o.dump) != 0) {
        rc = 1;
    }
    rx_close(&set);
    return rc;
}

static int listen_ports(const rx_set *set, const char *path)
{
    char tmp[4096];
    int n = snprintf(tmp, sizeof tmp, "%s.tmp", path);
    if (n < 0 || (size_t)n >= sizeof tmp) {
        return -1;
    }
    FILE *f = fopen(tmp, "w");
    if (f == NULL) {
        perror(tmp);
        return -1;
    }
    for (size_t i = 0; i < set->n; i++) {
        fprintf(f, "%u\n", (unsigned)load_local_port(set->socks[i].fd));
    }
    /* Written under a temporary name and renamed, so a reader never sees half a list. */
    if (fclose(f) != 0 || rename(tmp, path) != 0) {
        perror(path);
        return -1;
    }
    return 0;
}

int load_listen_main(int argc, char **argv)
{
    sub_opts o;
    if (sub_parse(argc, argv, &o) != 0) {
        return 2;
    }
    rx_set set;
    if (rx_open(&set, (size_t)o.subs, (int)o.rcvbuf, NULL, NULL, 1) != 0) {
        return 1;
    }
    int rc = 0;
    if (o.ports_file != NULL && listen_ports(&set, o.ports_file) != 0) {
        rc = 1;
    }
    printf("ready listening=%zu\n", set.n);
    fflush(stdout);
    /* Nothing arriving at all within this bound ends the run too: every loop is bounded. */
    uint64_t give_up = load_now_ns() + (uint64_t)((o.seconds + 10.0) * 1e9);
    uint64_t idle_ns = (uint64_t)(o.idle * 1e9);
    while (rc == 0) {
        if (rx_pump(&set, 5) < 0) {
            rc = 1;
            break;
        }
        uint64_t now = load_now_ns();
        if (set.first_rx != 0 && set.window_end == UINT64_MAX) {
            set.window_end = set.first_rx + (uint64_t)(o.seconds * 1e9);
        }
        if (now >= set.window_end || now >= give_up ||
            (set.first_rx != 0 && now - set.last_rx > idle_ns)) {
            break;
        }
    }
    rx_flush(&set);
    rx_print_totals(&set, stdout);
    rx_close(&set);
    return rc;
}
