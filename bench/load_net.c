/* load_net: sockets bound to loopback, the monotonic clock, option parsing, a seeded generator. */
#define _GNU_SOURCE
#include "bench_clock.h"
#include "load_net.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

uint64_t load_now_ns(void)
{
    return bench_now_ns();
}

void load_sleep_until(uint64_t deadline_ns)
{
    struct timespec ts = {.tv_sec = (time_t)(deadline_ns / 1000000000u),
                          .tv_nsec = (long)(deadline_ns % 1000000000u)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
}

int load_parse_addr(const char *text, struct sockaddr_in *out)
{
    char host[64];
    const char *colon = strrchr(text, ':');
    if (colon == NULL || (size_t)(colon - text) >= sizeof host) {
        fprintf(stderr, "orient-load: address must be HOST:PORT, got '%s'\n", text);
        return -1;
    }
    memcpy(host, text, (size_t)(colon - text));
    host[colon - text] = '\0';
    char *end = NULL;
    long port = strtol(colon + 1, &end, 10);
    memset(out, 0, sizeof *out);
    out->sin_family = AF_INET;
    if (*end != '\0' || port < 1 || port > 65535 || inet_pton(AF_INET, host, &out->sin_addr) != 1) {
        fprintf(stderr, "orient-load: bad address '%s'\n", text);
        return -1;
    }
    out->sin_port = htons((uint16_t)port);
    /* Benchmarks load the machine: they must never point that load at another one. */
    if ((ntohl(out->sin_addr.s_addr) >> 24) != 127) {
        fprintf(stderr, "orient-load: refusing non-loopback target '%s'\n", text);
        return -1;
    }
    return 0;
}

int load_udp_socket(int rcvbuf)
{
    int fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) {
        perror("orient-load: socket");
        return -1;
    }
    if (rcvbuf > 0 && setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf) != 0) {
        perror("orient-load: SO_RCVBUF");
        close(fd);
        return -1;
    }
    struct sockaddr_in addr = {.sin_family = AF_INET, .sin_port = 0};
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (bind(fd, (const struct sockaddr *)&addr, sizeof addr) != 0) {
        perror("orient-load: bind");
        close(fd);
        return -1;
    }
    return fd;
}

uint16_t load_local_port(int fd)
{
    struct sockaddr_in addr;
    socklen_t len = sizeof addr;
    if (getsockname(fd, (struct sockaddr *)&addr, &len) != 0) {
        return 0;
    }
    return ntohs(addr.sin_port);
}

long load_arg_long(const char *name, const char *value, long min, long max)
{
    char *end = NULL;
    errno = 0;
    long v = strtol(value, &end, 10);
    if (errno != 0 || end == value || *end != '\0' || v < min || v > max) {
        fprintf(stderr, "orient-load: %s wants an integer in [%ld, %ld], got '%s'\n", name, min,
                max, value);
        exit(2);
    }
    return v;
}

double load_arg_double(const char *name, const char *value, double min, double max)
{
    char *end = NULL;
    double v = strtod(value, &end);
    if (end == value || *end != '\0' || !(v >= min && v <= max)) {
        fprintf(stderr, "orient-load: %s wants a number in [%g, %g], got '%s'\n", name, min, max,
                value);
        exit(2);
    }
    return v;
}

uint64_t load_rng_next(load_rng *rng)
{
    uint64_t x = rng->state;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    rng->state = x;
    return x * 0x2545F4914F6CDD1DULL;
}

double load_rng_unit(load_rng *rng)
{
    return (double)(load_rng_next(rng) >> 11) * (1.0 / 9007199254740992.0);
}
