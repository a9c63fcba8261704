/* daemon/handle.h: what orientd does with one received request, whatever carried it. Owns the
 * dispatch table of handle_<op> functions and the reply policy (amplification limit, challenges,
 * error replies); defines the reply interface that a transport gives it.
 *
 * Path: count it; look up its source (token bucket: over the rate, drop and count, with at most
 * one rate_limited error a second); parse it with msg_parse_request (a rejection is counted by
 * code and answered with an error); check its cookie; call the op's handler, which validates
 * against the state, changes it and replies. Every reply to a source that has not proven its
 * address (no valid cookie in this request, and a transport that does not prove it) stays
 * within MSG_AMPLIFICATION times the request's bytes: a bigger answer, and every subscribe, gets
 * a challenge instead (or nothing, counted as suppressed, when even the challenge would be too
 * big). Never crashes on any input; allocates only the parser's cJSON tree, freed before it
 * returns. */
#ifndef ORIENTD_HANDLE_H
#define ORIENTD_HANDLE_H

#include <stdbool.h>
#include <stddef.h>

#include "netaddr.h"
#include "state.h"

/* Store entries one list request examines at most. A filter may select few objects, so without a
 * bound one datagram (from any address: the amplification rule is applied to the answer, after
 * the work) would cost a scan of up to --max-objects entries, each through up to 16 globs of at
 * most MSG_GLOB_MAX x MSG_NAME_MAX steps each (glob.h). 1024 entries keep that under a
 * millisecond, and still fill a page (about 100 names fit 1200 bytes) whenever one object in ten
 * matches. When the bound stops a scan, the reply says "more":true and carries "next", the
 * cursor to continue from (docs/PROTOCOL.md). */
#define HANDLE_LIST_SCAN_MAX 1024

/* Moving an object that has children to another parent walks its subtree (its height, for the
 * depth limit; tree.h). An address that has not proven itself may move at most this many
 * objects in one update, the same bound as a list's scan; a proven one is bounded by its work
 * budget (source.h), at HANDLE_TREE_STEPS glob steps per object visited, about what a visit
 * costs next to a glob step. Beyond either, the update is rate_limited. */
#define HANDLE_MOVE_UNPROVEN_MAX 1024
#define HANDLE_TREE_STEPS        4

/* The reply interface: where a handler's answer goes. A transport (UDP today; a stream later;
 * a buffer in a unit test) provides one, and the request path never touches a socket. */
struct reply_sink {
    char *buf;   /* the transport's buffer: the handler encodes one reply here */
    size_t cap;  /* its size; MSG_DATAGRAM_MAX holds any reply */
    bool proven; /* the transport has proven the peer's address itself (a TCP connection): no
                    cookie is needed and the amplification budget does not apply */
    /* Sends the first len bytes of buf to `to`, without blocking: what the transport cannot take
     * now is dropped, and counted by it. */
    void (*send)(const struct reply_sink *sink, const struct netaddr *to, size_t len);
    void *ctx; /* the transport's */
    bool held; /* a connection holds the peer's subscriptions and taps: they never expire (the
                  transport ends them when the connection closes), and `expires` says 0 */
};

/* Handles one request of len bytes from `from`, received at daemon time now (state_clock), and
 * answers through out (borrowed for the call). */
void handle_datagram(struct state *st, const struct reply_sink *out, const struct netaddr *from,
                     const char *buf, size_t len, double now);

#endif /* ORIENTD_HANDLE_H */
