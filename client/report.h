/* client/report.h: what orientctl tells its user about the connection (lib/conn.h prints
 * nothing): no answer (exit status 3), a daemon's error reply, a connection that could not be
 * opened, and -v -v's trace of every datagram. Everything goes to stderr. */
#ifndef ORIENT_CLIENT_REPORT_H
#define ORIENT_CLIENT_REPORT_H

#include "conn.h"

/* Prints the message for exit status 3 (no answer, or a socket failure) to stderr: it names
 * host and port and suggests checking that orientd runs. */
void report_no_reply(const struct conn *c, enum conn_result result, const char *what);

/* Prints a daemon error reply ("orientctl: orientd error unknown_name: detail") to stderr. */
void report_error(const struct msg_reply *rep);

/* The exit status of a request that wants an ack: CLI_OK for an ack; else what was wrong is
 * printed (as report_no_reply or report_error; what names the request) and the status is
 * CLI_ENOREPLY or CLI_EDAEMON. */
int report_ack(struct conn *c, enum conn_result r, const struct msg_reply *rep, const char *what);

/* Prints why conn_open(c, host, port) failed with rc (c->open_err names the step). */
void report_open_failed(const struct conn *c, const char *host, uint16_t port, int rc);

/* Makes c's trace print to stderr at the verbosity *verbose (borrowed for c's life: the parsed
 * arguments'): -v the malformed datagrams dropped, -v -v also every datagram and each challenge
 * answered (and the resolved address, at once). */
void report_trace(struct conn *c, const int *verbose);

#endif /* ORIENT_CLIENT_REPORT_H */
