/* lib/stream.h: a subscription's life on a connection (conn.h): subscribe, renew before it
 * expires, route the state frames and the errors nobody asked for, unsubscribe. What to do when
 * a renewal fails is the owner's choice (orientctl stops with exit status 3, liborient tries
 * again), so the stream reports it as an event and never prints.
 *
 * Everything runs on the connection's libuv loop: one timer for the renewal, the socket. One
 * request is outstanding at a time (conn's rule): a renewal that finds another request in
 * flight retries STREAM_RETRY_MS later. Internal to liborient (not installed). */
#ifndef ORIENT_LIB_STREAM_H
#define ORIENT_LIB_STREAM_H

#include <stdbool.h>
#include <stdint.h>
#include <uv.h>

#include "conn.h"

/* Renew when this fraction of the subscription's lifetime is left... */
#define STREAM_RENEW_FRACTION 0.4
/* ...and retry a renewal this often while another request is in flight (ms). */
#define STREAM_RETRY_MS 50
/* The longest wait before a renewal (s): orientd's largest --sub-timeout. A longer expiry from
 * the network, up to infinity (1e999 parses as that), is renewed as if it were this long. */
#define STREAM_RENEW_MAX_S ((double)MSG_SUB_TIMEOUT_MAX_S)

struct stream;

/* What the owner is told. For the answers (SUBSCRIBED, RENEWED, RENEW_FAILED, UNSUBSCRIBED) r
 * and rep are the request's end as conn gives it; for ERROR (an error datagram that answered
 * nothing, e.g. rate_limited) r is CONN_REPLY and rep the error. */
enum stream_event {
    STREAM_SUBSCRIBED = 0, /* the first subscribe was answered (rep->op may be an error) */
    STREAM_RENEWED,        /* a renewal was granted (rep->op is subscribed) */
    STREAM_RENEW_FAILED,   /* a renewal got no answer, or an answer other than subscribed */
    STREAM_UNSUBSCRIBED,   /* the unsubscribe was answered, or timed out */
    STREAM_ERROR
};

/* A state frame, or a tap entry for a tap subscription (hdr->op says which): buf/len the
 * datagram (valid during the call), hdr its parsed header. */
typedef void (*stream_frame_cb)(struct stream *s, const char *buf, size_t len,
                                const struct msg_reply *hdr, void *ctx);
typedef void (*stream_event_cb)(struct stream *s, enum stream_event ev, enum conn_result r,
                                const struct msg_reply *rep, void *ctx);

struct stream {
    struct conn *c;
    struct msg_request sub; /* the subscribe request, re-sent to renew */
    uv_timer_t renew;
    double expires;    /* seconds, from the last subscribed reply */
    double hz;         /* the rate the daemon granted */
    uint32_t every;    /* ticks between frames for this subscriber (>= 1) */
    bool new_cookie;   /* the last answer needed a fresh cookie (a challenge or bad_cookie) */
    uint64_t renewals; /* renewals sent */
    stream_frame_cb on_frame;
    stream_event_cb on_event;
    void *ctx;
    bool timer_open;
};

/* Prepares s on c's loop for the subscribe request sub (copied; its op must be SUBSCRIBE) and
 * takes c's datagram handler. Sends nothing. s must not move until stream_close. */
void stream_init(struct stream *s, struct conn *c, const struct msg_request *sub,
                 stream_frame_cb on_frame, stream_event_cb on_event, void *ctx);

/* Sends the subscribe; its answer comes as STREAM_SUBSCRIBED, and a granted one schedules the
 * renewals. 0, or a libuv error (UV_EBUSY: a request is pending). */
int stream_subscribe(struct stream *s);

/* Renews after after_s seconds (clamped to [1 ms, STREAM_RENEW_MAX_S]; NaN is 1 ms). */
void stream_renew_after(struct stream *s, double after_s);

/* Stops renewing (a session that is ending). */
void stream_stop_renewing(struct stream *s);

/* Sends the unsubscribe; its end comes as STREAM_UNSUBSCRIBED. 0 or a libuv error. */
int stream_unsubscribe(struct stream *s);

/* Stops the timer, gives c's datagram handler back (NULL) and closes the timer handle (its close
 * completes on the next turn of the loop: run it before freeing s, or close the loop). */
void stream_close(struct stream *s);

#endif /* ORIENT_LIB_STREAM_H */
