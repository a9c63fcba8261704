/* lib/conn.h: a connection to orientd, as liborient and orientctl use it: one UDP socket on
 * its own libuv loop, request/reply with a timeout, and the cookie handshake done for the
 * caller. Internal to liborient (not installed); it prints nothing: what a user may want to
 * see goes to the trace callback.
 *
 * The socket is connected to the daemon's address, so only its datagrams arrive and an ICMP
 * "port unreachable" ends a wait early. Each request is one JSON object in one datagram
 * (msg_encode_request), padded to MSG_PAD_MIN bytes with an ignored "pad" field when it may be
 * challenged and no cookie is known yet (msg_pad: the daemon's answer to an unproven address
 * is at most 3 times the request). Every typed request gets a numeric id; the reply is the
 * next non-frame datagram with that id (or with none: an error for a datagram whose id could
 * not be read). A `challenge` reply is answered by resending the same request with its cookie,
 * and the cookie is kept for later requests; a bad_cookie (an expired one) clears it and
 * resends once. Everything else that arrives (state frames, tap entries, unsolicited errors) goes
 * to the datagram handler. One request is outstanding at a time.
 *
 * Cookies ride only on the requests that need one: those whose answer may be challenged, and
 * every request of a keyed connection. A fire-and-forget update never carries one, so an
 * expired cookie cannot bounce it.
 *
 * Lifecycle: conn_open, then conn_call (blocking: runs the loop until the reply) or
 * conn_start (asynchronous, for commands that run the loop themselves), then conn_close. */
#ifndef ORIENT_LIB_CONN_H
#define ORIENT_LIB_CONN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/socket.h>
#include <uv.h>

#include "auth.h"
#include "msg.h"

/* The largest datagram the client receives: anything UDP can carry. */
#define CONN_DATAGRAM_MAX 65536
/* Challenges answered per request before giving up: one is normal, a second means the cookie
 * window turned over in between; more would be a loop. */
#define CONN_MAX_CHALLENGES 2
/* With a key, the cookie is renewed when it is this old (s): a cookie lives 15 to 30 s, and a
 * signed request needs one, so a long spin or watch fetches a fresh one before the old expires. */
#define CONN_COOKIE_RENEW_S 10.0
/* Receive buffer asked of the kernel, so a burst of multi-part frames is not dropped. */
#define CONN_RCVBUF_BYTES (4 * 1024 * 1024)

/* How a request ended. */
enum conn_result {
    CONN_REPLY = 0, /* a reply arrived (it may be an error reply) */
    CONN_TIMEOUT,   /* nothing within the timeout */
    CONN_FAILED     /* a socket error (e.g. connection refused), see conn->last_error */
};

struct conn;

/* What the trace callback is told: a datagram sent or received (buf/len), a challenge being
 * answered, a datagram dropped as malformed (buf is the parser's static detail). */
enum conn_trace {
    CONN_TRACE_SEND = 0,
    CONN_TRACE_RECV,
    CONN_TRACE_CHALLENGE,
    CONN_TRACE_MALFORMED
};
typedef void (*conn_trace_cb)(void *ctx, enum conn_trace what, enum msg_err err, const char *buf,
                              size_t len);

/* A reply to the pending request: buf/len the datagram (valid during the call), rep its parsed
 * header (arrays not walked: parse buf again with handlers for names, stats or objects). On
 * CONN_TIMEOUT and CONN_FAILED, buf is NULL and rep is zeroed. */
typedef void (*conn_reply_cb)(struct conn *c, enum conn_result result, const char *buf, size_t len,
                              const struct msg_reply *rep, void *ctx);

/* A datagram that is not the reply to a pending request: state frames, late replies, errors
 * sent without a request (rate_limited). rep is its parsed header; bad ones are dropped. */
typedef void (*conn_datagram_cb)(struct conn *c, const char *buf, size_t len,
                                 const struct msg_reply *rep, void *ctx);

struct conn_pending {
    bool active;
    bool raw;               /* conn_start_raw: no id matching, no handshake */
    struct msg_request req; /* typed request, re-encoded with the cookie on a challenge */
    char id_text[16];
    int challenges;
    bool cookie_retry;
    uint64_t sent_ns; /* uv_hrtime of the last send */
    conn_reply_cb cb;
    void *ctx;
};

struct conn {
    uv_loop_t loop;
    uv_udp_t udp;
    uv_timer_t timer; /* the pending request's timeout */
    struct sockaddr_storage peer;
    char host[256];     /* as given, for messages */
    char peer_text[64]; /* the resolved address, e.g. "::1" */
    uint16_t port;
    unsigned timeout_ms;
    conn_trace_cb trace; /* NULL: none */
    void *trace_ctx;
    bool loop_ok; /* uv_loop_init succeeded: conn_close has a loop to close */
    bool open;

    char cookie[MSG_COOKIE_HEX_MAX + 1]; /* the last cookie a challenge gave; "" if none */
    size_t cookie_len;
    uint64_t cookie_ns;      /* uv_hrtime when it came */
    uint64_t renew_asked_ns; /* uv_hrtime of the last renewal asked for; 0 none */

    /* Authentication (conn_set_key): every request is signed (proto/auth.h). */
    bool keyed;
    char key_name[AUTH_NAME_MAX + 1];
    uint8_t secret[AUTH_SECRET_BYTES];
    uint64_t last_ctr; /* counters are microseconds since 1970, strictly increasing */
    uint32_t next_id;
    struct conn_pending pend;
    int last_error;        /* libuv error of the last CONN_FAILED */
    const char *open_err;  /* conn_open's failed step: "loop", "resolve" or "socket" */
    uint64_t rx_datagrams; /* datagrams received since conn_open */

    conn_datagram_cb on_datagram;
    void *datagram_ctx;

    char send_buf[MSG_DATAGRAM_MAX];
    char recv_buf[CONN_DATAGRAM_MAX];
};

/* Resolves host (a name, an IPv4 or IPv6 address, [::1] accepted) with libuv's getaddrinfo
 * (synchronously, in the calling thread), creates the socket on c's own loop and connects it to
 * port. Returns 0, or a libuv error code (host not found, no route) with c->open_err naming the
 * step that failed. c is initialised in place and must not move until conn_close. */
int conn_open(struct conn *c, const char *host, uint16_t port, unsigned timeout_ms);

/* Sets the trace callback (NULL: none); it is called from the loop, for every datagram. */
void conn_set_trace(struct conn *c, conn_trace_cb cb, void *ctx);

/* Signs every request from now on with key `name` and its secret (copied; wiped by conn_close).
 * A signed request needs a cookie, so the first one is challenged and resent, as any other. */
void conn_set_key(struct conn *c, const char *name, const uint8_t secret[AUTH_SECRET_BYTES]);

/* Blocks until the connection holds a fresh cookie (a padded subscribe, always challenged),
 * for a command that signs its own bytes (send). CONN_REPLY with the cookie in c->cookie,
 * CONN_TIMEOUT or CONN_FAILED. */
enum conn_result conn_fetch_cookie(struct conn *c);

/* The next counter for a signed request: microseconds since 1970, above the last one. */
uint64_t conn_next_ctr(struct conn *c);

/* Sets the handler for datagrams that are not replies (NULL: drop them). */
void conn_set_datagram_handler(struct conn *c, conn_datagram_cb cb, void *ctx);

/* Sends req (its id is set by the connection; cookie added when one is known) and calls cb
 * once, from the loop, with the reply, a timeout or a failure. Returns 0, or a libuv error if
 * it could not be sent (cb is then not called), or UV_EBUSY if a request is pending. */
int conn_start(struct conn *c, const struct msg_request *req, conn_reply_cb cb, void *ctx);

/* As conn_start for len raw bytes: no id, no handshake; the first non-frame datagram is the
 * reply. */
int conn_start_raw(struct conn *c, const char *buf, size_t len, conn_reply_cb cb, void *ctx);

/* Sends req without waiting for anything (fire-and-forget updates: spin). Errors the daemon
 * sends back arrive at the datagram handler. Returns 0 or a libuv error. */
int conn_send_only(struct conn *c, const struct msg_request *req);

/* The blocking form: sends req, runs the loop until its reply, and copies the reply into
 * reply/cap (*len its length) and *rep. Returns CONN_REPLY, CONN_TIMEOUT or CONN_FAILED.
 * reply may be NULL when only rep is wanted. Must not be called from a loop callback. */
enum conn_result conn_call(struct conn *c, const struct msg_request *req, char *reply, size_t cap,
                           size_t *len, struct msg_reply *rep);

/* Like conn_call for raw bytes (see conn_start_raw). */
enum conn_result conn_call_raw(struct conn *c, const char *buf, size_t len, char *reply, size_t cap,
                               size_t *reply_len, struct msg_reply *rep);

/* Forgets the pending request, if any: its callback will not be called, a late reply goes to
 * the datagram handler. For a command that ends while a request is in flight. */
void conn_cancel(struct conn *c);

/* Seconds between the last send of the pending (or just answered) request and now. */
double conn_elapsed(const struct conn *c);

/* Closes every handle and the loop. Safe on a conn that failed to open. */
void conn_close(struct conn *c);

#endif /* ORIENT_LIB_CONN_H */
