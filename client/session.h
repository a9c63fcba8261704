/* client/session.h: a subscription as watch and monitor use it: subscribe (the cookie
 * handshake is conn's), renew before it expires, deliver state frames, and end cleanly, by
 * unsubscribing, on Ctrl-C (SIGINT), SIGTERM, after --duration seconds, or when the command
 * asks.
 *
 * Everything runs on the connection's libuv loop: timers for renewal and duration, signal
 * handles, the socket. One request is outstanding at a time (conn's rule), so a renewal that
 * finds another request in flight retries shortly after. */
#ifndef ORIENT_CLIENT_SESSION_H
#define ORIENT_CLIENT_SESSION_H

#include <stdbool.h>
#include <stdint.h>
#include <uv.h>

#include "cli.h"
#include "conn.h"

/* Renew when this fraction of the subscription's lifetime is left... */
#define SESSION_RENEW_FRACTION 0.4
/* ...and retry a renewal this often while another request is in flight (ms). */
#define SESSION_RETRY_MS 50
/* The longest wait before a renewal (s): orientd's largest --sub-timeout. A longer expiry from
 * the network, up to infinity (1e999 parses as that), is renewed as if it were this long. */
#define SESSION_RENEW_MAX_S ((double)MSG_SUB_TIMEOUT_MAX_S)

struct session;

/* A state frame: buf/len the datagram (valid during the call), hdr its parsed header. */
typedef void (*session_frame_cb)(struct session *s, const char *buf, size_t len,
                                 const struct msg_reply *hdr, void *ctx);

struct session {
    struct conn *c;
    const struct cli_args *a;
    struct msg_request sub; /* the subscribe request, re-sent to renew */
    uv_timer_t renew, duration;
    uv_signal_t sigint, sigterm;
    double expires; /* seconds, from the last subscribed reply */
    double hz;      /* the rate the daemon granted */
    uint32_t every; /* ticks between frames for this subscriber (>= 1) */
    session_frame_cb on_frame;
    void *ctx;
    int status;
    bool stopping, unsubscribing, done;
};

/* Subscribes to a's GLOBs (positionals) at a->hz, in local space with a->local, with velocities
 * with a->velocity, then runs the loop, calling on_frame for
 * every state frame, until the session ends. Returns the exit status: 0, 1 (the daemon refused,
 * e.g. too_many_subscribers), 3 (no answer to subscribe, renew or unsubscribe). The
 * connection must be open; s is initialised here and must not move while it runs. */
int session_run(struct session *s, struct conn *c, const struct cli_args *a,
                session_frame_cb on_frame, void *ctx);

/* Ends the session with status: frames stop being delivered, the subscription is cancelled
 * and session_run returns once the daemon acknowledged it (or the timeout passed). Safe to call
 * from any callback, more than once (the first status wins). */
void session_stop(struct session *s, int status);

/* A command that sends requests of its own on the connection during the session (monitor's
 * stats) calls this from their reply callback: a stop that came while the request was in flight
 * then goes on to unsubscribe. */
void session_request_finished(struct session *s);

#endif /* ORIENT_CLIENT_SESSION_H */
