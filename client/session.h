/* client/session.h: a subscription as watch, monitor and tree use it: the stream (lib/stream.h:
 * subscribe, renew, unsubscribe) run until the command ends it, by unsubscribing, on Ctrl-C
 * (SIGINT), SIGTERM, after --duration seconds, or when the command asks; with orientctl's exit
 * statuses and messages. A renewal that fails ends the session (exit status 3 or 1).
 *
 * Everything runs on the connection's libuv loop: the stream's timer, the duration timer,
 * signal handles, the socket. */
#ifndef ORIENT_CLIENT_SESSION_H
#define ORIENT_CLIENT_SESSION_H

#include <stdbool.h>
#include <stdint.h>
#include <uv.h>

#include "cli.h"
#include "conn.h"
#include "stream.h"

struct session;

/* A state frame: buf/len the datagram (valid during the call), hdr its parsed header. */
typedef void (*session_frame_cb)(struct session *s, const char *buf, size_t len,
                                 const struct msg_reply *hdr, void *ctx);

struct session {
    struct conn *c;
    const struct cli_args *a;
    struct stream st; /* expires, hz and every: what the daemon granted */
    uv_timer_t duration;
    uv_signal_t sigint, sigterm;
    session_frame_cb on_frame;
    void *ctx;
    int status;
    bool answered; /* the first subscribe was answered */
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
