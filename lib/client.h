/* lib/client.h: struct orient_client, the one object of liborient's public API, and the
 * functions its files share. Internal (not installed): users see an opaque orient_client.
 *
 * A client owns, in one allocation: the connection (conn.h: the socket on the client's own
 * libuv loop, which is never the caller's; orient_fd is that loop's backend descriptor), the
 * subscription's stream (stream.h), the world (world.h) and its assembly (assembly.h), the
 * open batch, and the libuv integration's handles when started (orient_uv.h). */
#ifndef ORIENT_LIB_CLIENT_H
#define ORIENT_LIB_CLIENT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "assembly.h"
#include "conn.h"
#include "msg.h"
#include "orient/orient.h"
#include "stream.h"
#include "world.h"

/* Bytes a batch datagram needs beyond its items: the envelope with an id and ack, a 64-digit
 * cookie, and a signature (key, ctr, tag). */
#define CLIENT_BATCH_OVERHEAD 320
/* Renew at once after this long without any datagram (at least; 3 frame intervals otherwise):
 * frames come every 1/hz seconds even when nothing changes, so silence means a lost
 * subscription (a daemon restart) or a lost path (s). */
#define CLIENT_SILENCE_MIN_S 0.5
/* After a renewal failed, try again this much later (s): a refusal is not repeated at once,
 * and a daemon that is down is not flooded. */
#define CLIENT_RENEW_RETRY_S 1.0

struct client_batch {
    bool open;
    unsigned flags;           /* ORIENT_UPDATE_ACK */
    struct msg_update *items; /* grown to the largest batch, reused */
    size_t n, cap;
    size_t bytes;    /* the items' encoded bytes, with their commas */
    int first_error; /* of the datagrams sent so far (ack) */
    size_t sent;     /* items sent by this batch */
};

struct orient_uv_handles; /* uv.c */

struct orient_client {
    struct conn conn;
    struct stream stream;
    struct world world;
    struct assembly assembly;
    bool subscribed;      /* a subscription is wanted: renew it, recover it */
    bool tapping;         /* ...and it is a tap: entries, no frames, no world */
    uint64_t tap_entries; /* tap entries delivered */
    int renew_error;      /* a renewal's refusal, returned once by orient_poll */
    double silence_s;
    uint64_t last_rx_ns;    /* uv_hrtime of the last datagram from the daemon */
    uint64_t last_renew_ns; /* ...of the last renewal sent */
    uint64_t rx_seen;       /* conn.rx_datagrams when last looked at */
    struct client_batch batch;
    size_t batch_bytes;
    uint64_t errors;
    char detail[MSG_DETAIL_MAX + 1];
    char parent[MSG_NAME_MAX + 1]; /* orient_get's out->parent */
    orient_frame_cb on_frame;
    void *frame_data;
    orient_change_cb on_change;
    void *change_data;
    orient_tap_cb on_tap;
    void *tap_data;
    struct orient_uv_handles *uv;
    char scratch[MSG_DATAGRAM_MAX]; /* one item's encoding, to measure it */
};

/* The library's error for a daemon code (MSG_OK: 0; an unknown one: ORIENT_EINTERNAL). */
int client_err(enum msg_err code);

/* Keeps the detail of an error reply and returns its code as a library error. */
int client_reply_err(orient_client *c, const struct msg_reply *rep);

/* The end of a BLOCKING request: 0 when rep's op is `want`, else the error. */
int client_result(orient_client *c, enum conn_result r, const struct msg_reply *rep,
                  enum msg_reply_op want);

/* Runs the client's loop once without waiting, then its upkeep (silence, give-ups). */
void client_turn(orient_client *c);

/* Waits until no request is in flight on the connection (a renewal), up to its timeout. */
void client_wait_idle(orient_client *c);

#endif /* ORIENT_LIB_CLIENT_H */
