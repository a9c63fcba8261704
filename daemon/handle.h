/* daemon/handle.h: what orientd does with one received datagram. Owns the dispatch table of
 * handle_<op> functions and the reply policy (amplification limit, challenges, error replies).
 *
 * Path: count it; look up its source (token bucket: over the rate, drop and count, with at most
 * one rate_limited error a second); parse it with msg_parse_request (a rejection is counted by
 * code and answered with an error); check its cookie; call the op's handler, which validates
 * against the daemon's state, changes it and replies. Every reply to a source that has not
 * proven its address (no valid cookie in this request) stays within 3 times the request's
 * bytes: a bigger answer, and every subscribe, gets a challenge instead (or nothing, counted as
 * suppressed, when even the challenge would be too big). Never crashes on any input. */
#ifndef ORIENTD_HANDLE_H
#define ORIENTD_HANDLE_H

#include <stddef.h>
#include <sys/socket.h>

struct server;

/* The amplification factor of RFC 9000 section 8. */
#define HANDLE_AMPLIFICATION 3

/* Store entries one list request examines at most. A filter may select few objects, so without a
 * bound one datagram (from any address: the amplification rule is applied to the answer, after
 * the work) would cost a scan of up to --max-objects entries, each through up to 16 globs:
 * measured at 65,536 objects with fnmatch, a 1 to 35 ms round trip (one glob; 16 backtracking
 * ones). 1024 entries make that 0.05 to 1 ms, and still fill a page (about 100 names fit 1200
 * bytes) whenever one object in ten matches. When the bound stops a scan, the reply says
 * "more":true and carries "next", the cursor to continue from (docs/PROTOCOL.md). */
#define HANDLE_LIST_SCAN_MAX 1024

/* Handles one datagram of len bytes from `from` at the current daemon time. */
void handle_datagram(struct server *s, const struct sockaddr *from, const char *buf, size_t len);

#endif /* ORIENTD_HANDLE_H */
