/* load_net: the small socket, clock and argument helpers that every orient-load mode shares.
 * It owns nothing beyond the sockets it returns; every target is a loopback address. */
#ifndef LOAD_NET_H
#define LOAD_NET_H

#include <netinet/in.h>
#include <stddef.h>
#include <stdint.h>

/* The biggest datagram any mode sends or receives: the daemon's frames are at most its payload
 * size (default 1200 bytes), requests at most 4096; 2048 leaves room without wasting cache. */
#define LOAD_DGRAM_MAX 2048
/* Datagrams moved per sendmmsg/recvmmsg call: enough to amortise the syscall, small enough to
 * keep a batch inside L1/L2. */
#define LOAD_BATCH 64

/* Monotonic clock in nanoseconds (CLOCK_MONOTONIC, the clock uv_hrtime uses). */
uint64_t load_now_ns(void);

/* Sleeps until the monotonic time `deadline_ns` (returns at once if it has passed). */
void load_sleep_until(uint64_t deadline_ns);

/* Parses "HOST:PORT" (IPv4 dotted quad) into `out`. Refuses any host outside 127.0.0.0/8 so that
 * no benchmark can send traffic off the machine. Returns 0, or -1 with a message on stderr. */
int load_parse_addr(const char *text, struct sockaddr_in *out);

/* Opens a non-blocking UDP socket bound to 127.0.0.1:0; when rcvbuf > 0 asks for that receive
 * buffer (the kernel caps it at net.core.rmem_max). Returns the descriptor or -1. */
int load_udp_socket(int rcvbuf);

/* The local port a bound socket got, or 0 on error. */
uint16_t load_local_port(int fd);

/* Reads a positive integer option value; exits with status 2 and a message if it is not one. */
long load_arg_long(const char *name, const char *value, long min, long max);

/* Reads a floating-point option value within [min, max]; exits with status 2 if it is not. */
double load_arg_double(const char *name, const char *value, double min, double max);

/* A xorshift64* generator: seeded, so runs are repeatable; never seed it with 0. */
typedef struct {
    uint64_t state;
} load_rng;

uint64_t load_rng_next(load_rng *rng);
/* A uniform double in [0, 1). */
double load_rng_unit(load_rng *rng);

#endif
