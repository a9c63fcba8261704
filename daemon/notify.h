/* daemon/notify.h: telling the service manager how orientd is doing, through libsystemd's
 * sd_notify: READY=1 once the socket is bound and the state loaded, STATUS= with the objects and
 * subscribers, WATCHDOG=1 from the tick at half of WATCHDOG_USEC (so a stalled loop, which
 * stops ticking, is restarted), RELOADING=1 around a SIGHUP reload, STOPPING=1 on shutdown.
 *
 * Without NOTIFY_SOCKET in the environment every call returns at once and nothing is sent.
 * sd_notify is one datagram on a local socket: only notify_tick runs per tick, and it sends
 * only when a ping or a status change is due (a comparison otherwise). */
#ifndef ORIENTD_NOTIFY_H
#define ORIENTD_NOTIFY_H

#include <stdbool.h>
#include <stdint.h>

#include "log.h"

/* STATUS= is sent at most this often, and only when the counts changed. */
#define NOTIFY_STATUS_INTERVAL_NS 1000000000ull

struct notify {
    bool enabled;                  /* NOTIFY_SOCKET is set */
    bool failed;                   /* a send failed (logged once; later failures are not) */
    uint64_t watchdog_ns;          /* half of WATCHDOG_USEC; 0: no watchdog */
    uint64_t next_ping_ns;         /* when WATCHDOG=1 is next due (uv_hrtime clock) */
    uint64_t next_status_ns;       /* when a changed STATUS= may next be sent */
    uint64_t objects, subscribers; /* as the last STATUS= said */
    char where[80];                /* "udp://127.0.0.1:47800", for STATUS= */
    struct log *log;               /* borrowed */
};

/* Reads NOTIFY_SOCKET and WATCHDOG_USEC (and WATCHDOG_PID, which must be ours) from the
 * environment, leaving them set; logs the watchdog interval. where (copied, cut to fit) names
 * what orientd serves. */
void notify_init(struct notify *n, struct log *log, const char *where);

/* READY=1 with the first STATUS=; call once the socket is bound and the state loaded. */
void notify_ready(struct notify *n, uint64_t now_ns, uint64_t objects, uint64_t subscribers);

/* From each tick: WATCHDOG=1 when due, STATUS= when the counts changed and a second passed. */
void notify_tick(struct notify *n, uint64_t now_ns, uint64_t objects, uint64_t subscribers);

/* RELOADING=1 (with the monotonic time systemd 253 asks for) before a SIGHUP reload, and
 * READY=1 after it. */
void notify_reloading(struct notify *n);
void notify_reloaded(struct notify *n);

/* STOPPING=1: the daemon is shutting down. */
void notify_stopping(struct notify *n);

#endif /* ORIENTD_NOTIFY_H */
