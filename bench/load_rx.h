/* load_rx: a set of receiving UDP sockets, read with epoll and recvmmsg, that account for state
 * frames: datagrams, bytes, complete frames, and datagrams lost (estimated from gaps in tick and
 * part numbers). With a daemon address it also plays subscribers: the cookie handshake, renewal
 * and churn. `subscribe` and `listen` both run on it, so the daemon and the bare reference are
 * received by exactly the same code. */
#ifndef LOAD_RX_H
#define LOAD_RX_H

#include "load_net.h"

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

/* A cookie is hex of a keyed hash; 128 bytes is far beyond any sensible MAC. */
#define RX_COOKIE_MAX 128

typedef enum { RX_BARE, RX_NEED_SUB, RX_CHALLENGED, RX_SUBSCRIBED } rx_phase;

typedef struct {
    int fd;
    rx_phase phase;
    char cookie[RX_COOKIE_MAX];
    uint64_t sent_sub_ns; /* when the last subscribe went out (for resend and renewal) */
    /* frame accounting, only inside the counting window */
    bool armed; /* saw the start of a frame inside the window */
    long long tick;
    int part_last, parts_n, seen;
    uint64_t datagrams, bytes, frames, lost;
    /* frames by tick number (daemon only): a gap of more than tick_step between two frames is
     * missed frames; expected is the frames the ticks from the first to the last held */
    bool ticked;
    long long first_tick;
    uint64_t missed, expected;
} rx_sock;

typedef struct {
    rx_sock *socks;
    size_t n;
    int epfd;
    int rcvbuf;
    bool to_daemon;
    struct sockaddr_in daemon;
    char sub_fields[256];  /* extra subscribe fields, e.g. "filter":["obj/x"],"hz":30 */
    int tick_step;         /* ticks between two frames for one subscriber (tick_hz / hz) */
    uint64_t window_start; /* datagrams are counted when they arrive in [start, end) */
    uint64_t window_end;
    uint64_t first_rx, last_rx; /* arrival of the first and last counted datagram */
    uint64_t challenges, subscribed, errors, churned;
    /* capture of one complete frame of socket 0, for the bare loop to replay */
    bool capture, captured;
    unsigned char *cap_buf;
    size_t cap_len, cap_cap;
    int cap_parts;
} rx_set;

/* Opens n sockets bound to 127.0.0.1:0 with the given receive buffer (0: kernel default).
 * With daemon != NULL they will subscribe to it. Returns 0 or -1 (everything closed again). */
int rx_open(rx_set *set, size_t n, int rcvbuf, const struct sockaddr_in *daemon,
            const char *sub_fields, int tick_step);

/* Sends a subscribe (with the socket's cookie once it has one) from socket i. */
void rx_subscribe(rx_set *set, size_t i, uint64_t now);

/* Waits at most timeout_ms for datagrams and handles every one that is ready. Returns the number
 * of datagrams handled, or -1 on a socket error. */
int rx_pump(rx_set *set, int timeout_ms);

/* Number of sockets whose subscription is confirmed. */
size_t rx_count_subscribed(const rx_set *set);

/* Replaces socket i by a fresh one (unsubscribing the old one first) and subscribes it: one
 * subscriber leaving and another arriving. Returns 0 or -1. */
int rx_churn(rx_set *set, size_t i, uint64_t now);

/* Sends unsubscribe from every subscribed socket (best effort) so the daemon stops at once. */
void rx_unsubscribe_all(rx_set *set);

/* Ends the window: a frame still open counts if it is complete (an incomplete one was cut by the
 * window, not lost). Call once, before rx_print_totals. */
void rx_flush(rx_set *set);

/* Totals over every socket, written as key=value pairs, window seconds included. */
void rx_print_totals(const rx_set *set, FILE *out);

/* Writes the captured frame as [u16 length, little-endian][bytes]... Returns 0 or -1. */
int rx_write_capture(const rx_set *set, const char *path);

/* Closes every socket and frees the set; accepts a set that rx_open failed on. */
void rx_close(rx_set *set);

#endif
