/* daemon/ws.h: the HTTP and WebSocket transport (--http-port): libwebsockets on the server's own
 * libuv loop (a foreign loop: lws adds its handles to it and never runs a loop of its own).
 * Owns the lws context, one slot per connection (at most --max-ws) with its send queue and its
 * buffer for a message that arrives in fragments, and the reply sink of the connections.
 *
 * HTTP: GET serves --http-root at / (the viewer, index.html by default) and Debian's three.js at
 * /three/; nothing else. WebSocket: an upgrade at /ws opens a connection that speaks the UDP
 * protocol, one request per text message and one reply, frame part or tap entry per text
 * message, through the same request path (handle.h) with a sink that is proven (a TCP peer has
 * proven its address: no cookie) and held (its subscriptions and taps last until it closes).
 * A connection's address is a connection address (netaddr.h) whose number is its slot and a
 * generation, so a frame finds its connection in O(1). Must not move after ws_init (lws holds
 * pointers into it).
 *
 * Limits, each ending in a documented close code (docs/PROTOCOL.md, "WebSocket"): a browser
 * Origin not allowed by --http-origin (1008) and a connection past --max-ws (1013) are closed
 * as soon as they open, before any message is read; a binary message (1003), a message over
 * --max-request (1009), bad UTF-8 (1007, by lws), nothing received for --ws-idle seconds
 * (4002). The send queue holds at most --ws-queue bytes: past half of it the peer lags (only
 * keyframes, tick.h), and a message that would overflow it closes the connection (4001). The
 * rate limit is the request path's, per connection. */
#ifndef ORIENTD_WS_H
#define ORIENTD_WS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <uv.h>

#include "handle.h"
#include "netaddr.h"
#include "state.h"

/* The close codes (RFC 6455 section 7.4, and the private range 4000-4999). */
#define WS_CLOSE_UNSUPPORTED  1003 /* a binary message */
#define WS_CLOSE_POLICY       1008 /* the Origin is not allowed */
#define WS_CLOSE_TOO_BIG      1009 /* a message over --max-request */
#define WS_CLOSE_TRY_LATER    1013 /* --max-ws connections are open */
#define WS_CLOSE_TOO_SLOW     4001 /* the send queue overflowed */
#define WS_CLOSE_IDLE         4002 /* nothing received for --ws-idle seconds */
#define WS_CLOSE_SHUTTING_OFF 1001 /* the daemon stops */

/* Where Debian's libjs-three puts three.js (served at /three/). */
#ifndef ORIENT_THREE_DIR
#define ORIENT_THREE_DIR "/usr/share/javascript/three"
#endif

struct lws_context;
struct lws_http_mount;
struct ws_conn;

struct ws_server {
    struct lws_context *ctx;       /* NULL: off, or stopped */
    struct state *st;              /* borrowed: the server's */
    struct ws_conn *conns;         /* --max-ws slots */
    struct ws_conn *free;          /* the slots not in use */
    uint32_t n_conns;              /* connections open (in a slot) */
    uint16_t port;                 /* the bound port */
    char *reply;                   /* MSG_DATAGRAM_MAX: the sink's buffer */
    struct lws_http_mount *mounts; /* / and /three/, for the life of ctx */
    uv_timer_t idle;               /* the sweep for --ws-idle, once a second; then the stop's */
    bool idle_ready, stopping;
    struct reply_sink sink; /* replies to connections: proven and held */
};

/* Listens on st->cfg's --bind and --http-port on loop (borrowed; it must outlive ws_stop's
 * callbacks). Does nothing (0, ctx NULL) when --http-port is off. 0, or -1 after logging why
 * (call ws_close either way). */
int ws_init(struct ws_server *w, uv_loop_t *loop, struct state *st);

/* Closes every connection with 1001 (its close frame sent as soon as the peer's socket takes
 * it, at most 200 ms later), then lws's handles; the loop's run ends once they have closed, as
 * for the server's other handles. Safe to call more than once. */
void ws_stop(struct ws_server *w);

/* Frees the slots and buffers. Call after the loop has run ws_stop's closes. */
void ws_close(struct ws_server *w);

/* Queues one text message (buf, len bytes: a frame part or a tap entry) for the connection at
 * `to`, a connection address of w's; nothing for one that has closed. Never blocks: a message
 * that would overflow the queue closes the connection (4001) and is counted. */
void ws_send(struct ws_server *w, const struct netaddr *to, const char *buf, size_t len);

/* True while the connection at `to` has more than half of --ws-queue waiting: it is sent
 * keyframes only (tick.h's frame sink). */
bool ws_lagging(const struct ws_server *w, const struct netaddr *to);

#endif /* ORIENTD_WS_H */
