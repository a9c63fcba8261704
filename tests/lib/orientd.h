/* tests/lib/orientd.h: the real orientd ($ORIENTD) started by a C test on a free loopback port
 * (port 0, read back from its one line on stdout) or on a given one (a restart), and stopped
 * with SIGTERM, its exit status checked. */
#ifndef ORIENT_TESTS_ORIENTD_H
#define ORIENT_TESTS_ORIENTD_H

#include <sys/types.h>

struct orientd {
    pid_t pid;
    char port[8];
};

/* Starts $ORIENTD -p port (NULL: 0) with up to 8 more arguments (NULL-terminated list), and waits
 * for its listening line. Fails the test if it does not come within 5 s. */
void orientd_start(struct orientd *d, const char *port, ...);
/* SIGTERM, and waits: the exit status must be 0. */
void orientd_stop(struct orientd *d);

#endif /* ORIENT_TESTS_ORIENTD_H */
