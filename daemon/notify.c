/* daemon/notify.c: sd_notify messages for systemd (notify.h). */
#include "notify.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <systemd/sd-daemon.h>
#include <time.h>

/* Sends state (a newline-separated list of VAR=value); a failure is logged the first time. */
static void send_state(struct notify *n, const char *state)
{
    int rc = sd_notify(0, state);
    if (rc < 0 && !n->failed) {
        n->failed = true;
        log_write(n->log, LOG_WARN, "sd_notify: %s (NOTIFY_SOCKET=%s); later failures not logged",
                  strerror(-rc), getenv("NOTIFY_SOCKET") ? getenv("NOTIFY_SOCKET") : "");
    }
}

/* "READY=1\n" or "" before "STATUS=serving 3 objects to 1 subscriber on udp://..". */
static void send_status(struct notify *n, const char *prefix, uint64_t objects,
                        uint64_t subscribers)
{
    char msg[256];
    snprintf(msg, sizeof msg, "%sSTATUS=serving %llu object%s to %llu subscriber%s on %s", prefix,
             (unsigned long long)objects, objects == 1 ? "" : "s", (unsigned long long)subscribers,
             subscribers == 1 ? "" : "s", n->where);
    send_state(n, msg);
    n->objects = objects;
    n->subscribers = subscribers;
}

void notify_init(struct notify *n, struct log *log, const char *where)
{
    memset(n, 0, sizeof *n);
    n->log = log;
    snprintf(n->where, sizeof n->where, "%s", where);
    const char *sock = getenv("NOTIFY_SOCKET");
    n->enabled = sock != NULL && sock[0] != '\0';
    uint64_t usec = 0;
    if (n->enabled && sd_watchdog_enabled(0, &usec) > 0 && usec > 0) {
        n->watchdog_ns = usec * 1000 / 2;
        log_write(log, LOG_INFO, "systemd watchdog: %.3f s, pinged every %.3f s from the tick",
                  (double)usec / 1e6, (double)n->watchdog_ns / 1e9);
    }
}

void notify_ready(struct notify *n, uint64_t now_ns, uint64_t objects, uint64_t subscribers)
{
    if (!n->enabled)
        return;
    send_status(n, n->watchdog_ns ? "READY=1\nWATCHDOG=1\n" : "READY=1\n", objects, subscribers);
    n->next_ping_ns = now_ns + n->watchdog_ns;
    n->next_status_ns = now_ns + NOTIFY_STATUS_INTERVAL_NS;
}

void notify_tick(struct notify *n, uint64_t now_ns, uint64_t objects, uint64_t subscribers)
{
    if (!n->enabled)
        return;
    if (n->watchdog_ns != 0 && now_ns >= n->next_ping_ns) {
        send_state(n, "WATCHDOG=1");
        n->next_ping_ns = now_ns + n->watchdog_ns;
    }
    if (now_ns >= n->next_status_ns && (objects != n->objects || subscribers != n->subscribers)) {
        send_status(n, "", objects, subscribers);
        n->next_status_ns = now_ns + NOTIFY_STATUS_INTERVAL_NS;
    }
}

void notify_reloading(struct notify *n)
{
    if (!n->enabled)
        return;
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    char msg[96];
    snprintf(msg, sizeof msg, "RELOADING=1\nMONOTONIC_USEC=%llu",
             (unsigned long long)ts.tv_sec * 1000000ull + (unsigned long long)ts.tv_nsec / 1000);
    send_state(n, msg);
}

void notify_reloaded(struct notify *n)
{
    if (n->enabled)
        send_state(n, "READY=1");
}

void notify_stopping(struct notify *n)
{
    if (n->enabled)
        send_state(n, "STOPPING=1");
}
