/* daemon/server.h: a running orientd: the libuv loop (its own, uv_loop_init, never the default
 * loop), the UDP socket and its receive buffers, the signal handles, one struct state and one
 * ticker. Callbacks reach the server through handle->data; there is no global state. Nothing
 * below the server includes this header: the request path (handle.h) and the tick (tick.h) know
 * only the state and the interfaces they are given.
 *
 * The UDP transport lives here: received datagrams go to handle_datagram with a reply sink that
 * sends through uv_udp_try_send (never blocking; a full buffer drops and counts), and the
 * ticker's frames go out on the same socket with sendmmsg.
 *
 * Lifecycle: server_init (loads --state, binds; nothing printed), server_run (prints the
 * listening line, tells systemd READY=1, runs until a signal or server_stop), server_close
 * (frees everything; also after a failed init). */
#ifndef ORIENTD_SERVER_H
#define ORIENTD_SERVER_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <uv.h>

#include "config.h"
#include "fed.h"
#include "handle.h"
#include "notify.h"
#include "persist.h"
#include "state.h"
#include "ticker.h"
#include "ws.h"

/* Datagrams one receive call may take (libuv's recvmmsg width is at most 20), each in a chunk of
 * 64 KiB so that any UDP datagram arrives whole and too_large is exact. */
#define SERVER_RECV_CHUNKS 20
#define SERVER_RECV_CHUNK  65536

/* The signals the loop handles (server.c's table says what each does; README's "Signals" lists
 * them): every one whose default would end the daemon without a word. */
#define SERVER_SIGNALS 12

struct server {
    uv_loop_t loop;
    uv_udp_t udp;
    uv_signal_t signals[SERVER_SIGNALS];
    bool loop_ready, stopping;

    struct state st;
    struct ticker ticker;
    struct persist persist; /* --state: ready only with it */
    struct notify notify;   /* systemd: sends nothing without NOTIFY_SOCKET */
    struct ws_server ws;    /* --http-port: HTTP and WebSocket (off: ws.ctx NULL) */
    struct fed fed;         /* --nats: the federation; ready only with it */
    bool state_ready, ticker_ready, persist_ready, ws_ready, fed_ready;
    bool start_failed; /* serving could not start after the federation's first resync */

    /* The command line, for SIGHUP to read --config again with the flags over it (NULL: only
     * the key file is read again). Borrowed from main. */
    int argc;
    char **argv;

    /* The bound address, for the listening line and logs: "127.0.0.1" or "[::1]". */
    char host[64];
    uint16_t port;
    int fd;
    uint32_t sndbuf; /* what the kernel gave (bytes); the receive side is st.rcvbuf */

    char *rbuf; /* SERVER_RECV_CHUNKS chunks, handed to libuv on every read */
    char *reply;
    struct reply_sink sink; /* replies: reply buffer, uv_udp_try_send */
};

/* Sets up s from cfg (copied): the state, the loop, the socket bound to cfg->bind:cfg->port
 * with SO_RCVBUF raised (the size obtained is logged), the ticker and the signal handles. Logs
 * to log_out (borrowed; stderr in the daemon). 0, or -1 after logging why (call server_close). */
int server_init(struct server *s, const struct config *cfg, FILE *log_out);

/* Keeps argc/argv (borrowed, for the life of s) so that SIGHUP parses them again: the --config
 * file read afresh and the flags over it, applied as state_apply_config says. Without this call
 * SIGHUP only reads the key file again. */
void server_set_command_line(struct server *s, int argc, char **argv);

/* Prints `orientd listening on udp://HOST:PORT` to stdout (with --http-port, then
 * `orientd serving http://HOST:PORT/`; both flushed), starts receiving and
 * ticking, and runs the loop until SIGINT, SIGTERM or server_stop. With --nats all of that waits
 * until the state holds the federation's bucket (fed.h): the listening line and READY=1 mean
 * the daemon has every object. 0 on a clean stop, -1 if the loop could not start (logged). */
int server_run(struct server *s);

/* Stops: ends the tick, closes every handle; the loop returns once their callbacks ran (within
 * the current loop iteration, i.e. within one tick). Safe to call more than once. */
void server_stop(struct server *s);

/* Frees everything s owns; closes what is still open. Accepts a server whose init failed. */
void server_close(struct server *s);

#endif /* ORIENTD_SERVER_H */
