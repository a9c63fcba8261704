/* load_rx: receiving sockets, the subscriber handshake and frame accounting (see load_rx.h).
 * Datagrams are recognised by scanning for a few keys of the daemon's compact JSON rather than
 * parsing it, so the receiver stays cheaper than the sender it measures. */
#define _GNU_SOURCE
#include "load_rx.h"
#include "msg.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <unistd.h>

/* Events taken from one epoll_wait: with 1,000 subscribers many are ready at once. */
#define RX_EVENTS 256
/* recvmmsg batches read from one ready socket before moving on, so no socket starves others. */
#define RX_BATCHES_PER_SOCKET 4

/* Padding of a first subscribe (an unknown field, which the daemon ignores). */

/* Receive buffers, shared by the whole process: a set is used by one thread. */
typedef struct {
    unsigned char buf[LOAD_BATCH][LOAD_DGRAM_MAX + 1];
    struct iovec iov[LOAD_BATCH];
    struct mmsghdr msgs[LOAD_BATCH];
} rx_batch;

/* Returns the value that follows "key": in a NUL-terminated JSON text, or NULL. */
static const char *rx_value(const char *text, const char *key)
{
    char pattern[40];
    int n = snprintf(pattern, sizeof pattern, "\"%s\"", key);
    if (n < 0 || (size_t)n >= sizeof pattern) {
        return NULL;
    }
    const char *p = strstr(text, pattern);
    if (p == NULL) {
        return NULL;
    }
    p += n;
    while (*p == ' ' || *p == ':' || *p == '\t') {
        p++;
    }
    return p;
}

/* True when "op" has the string value op. */
static bool rx_op_is(const char *text, const char *op)
{
    const char *v = rx_value(text, "op");
    size_t n = strlen(op);
    return v != NULL && v[0] == '"' && strncmp(v + 1, op, n) == 0 && v[1 + n] == '"';
}

static int rx_add(rx_set *set, size_t i)
{
    struct epoll_event ev = {.events = EPOLLIN, .data.u64 = i};
    if (epoll_ctl(set->epfd, EPOLL_CTL_ADD, set->socks[i].fd, &ev) != 0) {
        perror("orient-load: epoll_ctl");
        return -1;
    }
    return 0;
}

static int rx_open_one(rx_set *set, size_t i)
{
    rx_sock *s = &set->socks[i];
    memset(s, 0, sizeof *s);
    s->fd = load_udp_socket(set->rcvbuf);
    if (s->fd < 0) {
        return -1;
    }
    s->phase = set->to_daemon ? RX_NEED_SUB : RX_BARE;
    return rx_add(set, i);
}

int rx_open(rx_set *set, size_t n, int rcvbuf, const struct sockaddr_in *daemon,
            const char *sub_fields, int tick_step)
{
    memset(set, 0, sizeof *set);
    set->epfd = epoll_create1(EPOLL_CLOEXEC);
    set->socks = calloc(n, sizeof *set->socks);
    set->rcvbuf = rcvbuf;
    set->tick_step = tick_step > 0 ? tick_step : 1;
    set->window_end = UINT64_MAX;
    if (set->epfd < 0 || set->socks == NULL) {
        perror("orient-load: rx_open");
        rx_close(set);
        return -1;
    }
    for (size_t i = 0; i < n; i++) {
        set->socks[i].fd = -1;
    }
    set->n = n;
    if (daemon != NULL) {
        set->to_daemon = true;
        set->daemon = *daemon;
        int len = snprintf(set->sub_fields, sizeof set->sub_fields, "%s",
                           sub_fields != NULL ? sub_fields : "");
        if (len < 0 || (size_t)len >= sizeof set->sub_fields) {
            fprintf(stderr, "orient-load: subscribe fields too long\n");
            rx_close(set);
            return -1;
        }
    }
    for (size_t i = 0; i < n; i++) {
        if (rx_open_one(set, i) != 0) {
            rx_close(set);
            return -1;
        }
    }
    return 0;
}

static void rx_send(const rx_set *set, const rx_sock *s, const char *text, int len)
{
    /* Best effort, as any UDP client: a lost subscribe is resent by the caller's loop. */
    (void)sendto(s->fd, text, (size_t)len, MSG_DONTWAIT, (const struct sockaddr *)&set->daemon,
                 sizeof set->daemon);
}

void rx_subscribe(rx_set *set, size_t i, uint64_t now)
{
    rx_sock *s = &set->socks[i];
    char text[512];
    const char *sep = set->sub_fields[0] != '\0' ? "," : "";
    int len;
    if (s->cookie[0] != '\0') {
        len = snprintf(text, sizeof text, "{\"op\":\"subscribe\"%s%s,\"cookie\":\"%s\"}", sep,
                       set->sub_fields, s->cookie);
    } else {
        /* The first subscribe is padded (msg_pad): the daemon answers an unproven address with at
         * most 3x the request's bytes (PROTOCOL.md), and its answer is a challenge. */
        len = snprintf(text, sizeof text, "{\"op\":\"subscribe\"%s%s}", sep, set->sub_fields);
        if (len > 0 && (size_t)len < sizeof text) {
            len = (int)msg_pad(text, (size_t)len, sizeof text, MSG_PAD_MIN);
        }
    }
    if (len > 0 && (size_t)len < sizeof text) {
        rx_send(set, s, text, len);
    }
    s->sent_sub_ns = now;
}

static void rx_take_cookie(rx_sock *s, const char *text)
{
    const char *v = rx_value(text, "cookie");
    if (v == NULL || *v != '"') {
        return;
    }
    v++;
    size_t n = 0;
    while (v[n] != '"' && v[n] != '\0' && n + 1 < RX_COOKIE_MAX) {
        n++;
    }
    memcpy(s->cookie, v, n);
    s->cookie[n] = '\0';
}

static void rx_capture(rx_set *set, const unsigned char *data, size_t len, int part, int parts)
{
    if (part == 0) {
        set->cap_len = 0;
        set->cap_parts = 0;
    } else if (set->cap_parts != part) {
        set->cap_len = 0; /* a part is missing: wait for the next frame */
        set->cap_parts = 0;
        return;
    }
    if (set->cap_len + len + 2 > set->cap_cap) {
        size_t cap = (set->cap_cap + len + 2) * 2;
        unsigned char *grown = realloc(set->cap_buf, cap);
        if (grown == NULL) {
            set->capture = false;
            return;
        }
        set->cap_buf = grown;
        set->cap_cap = cap;
    }
    set->cap_buf[set->cap_len] = (unsigned char)(len & 0xff);
    set->cap_buf[set->cap_len + 1] = (unsigned char)(len >> 8);
    memcpy(set->cap_buf + set->cap_len + 2, data, len);
    set->cap_len += len + 2;
    set->cap_parts++;
    if (set->cap_parts == parts) {
        set->captured = true;
    }
}

static void rx_finish_frame(rx_sock *s)
{
    if (s->seen == s->parts_n) {
        s->frames++;
    } else if (s->seen < s->parts_n) {
        s->lost += (uint64_t)(s->parts_n - s->seen);
    }
}

/* Accounts one state datagram of socket i. A new frame starts when the tick changes or the part
 * number does not grow (the bare loop replays one tick over and over). */
static void rx_frame(rx_set *set, size_t i, const char *text, size_t len)
{
    rx_sock *s = &set->socks[i];
    const char *v = rx_value(text, "tick");
    long long tick = v != NULL ? strtoll(v, NULL, 10) : 0;
    int part = 0, parts = 1;
    v = rx_value(text, "part");
    if (v != NULL && *v == '[') {
        char *end = NULL;
        part = (int)strtol(v + 1, &end, 10);
        if (end != NULL && *end == ',') {
            parts = (int)strtol(end + 1, NULL, 10);
        }
        if (parts < 1 || part < 0 || part >= parts) {
            part = 0;
            parts = 1;
        }
    }
    if (!s->armed) {
        if (part != 0) {
            return; /* joined in the middle of a frame: start with the next */
        }
        s->armed = true;
        if (!s->ticked) {
            s->ticked = true;
            s->first_tick = tick;
        }
    } else if (tick != s->tick || part <= s->part_last) {
        rx_finish_frame(s);
        long long step = set->tick_step;
        if (set->to_daemon && tick > s->tick + step) {
            s->lost += (uint64_t)((tick - s->tick) / step - 1) * (uint64_t)s->parts_n;
            s->missed += (uint64_t)((tick - s->tick) / step - 1);
        }
        s->seen = 0;
    }
    s->tick = tick;
    s->part_last = part;
    s->parts_n = parts;
    s->seen++;
    if (i == 0 && set->capture && !set->captured) {
        rx_capture(set, (const unsigned char *)text, len, part, parts);
    }
}

static void rx_datagram(rx_set *set, size_t i, unsigned char *data, size_t len, uint64_t now)
{
    rx_sock *s = &set->socks[i];
    data[len] = '\0';
    const char *text = (const char *)data;
    bool in_window = now >= set->window_start && now < set->window_end;
    if (s->phase == RX_BARE || rx_op_is(text, "state")) {
        if (!in_window) {
            return;
        }
        if (set->first_rx == 0) {
            set->first_rx = now;
        }
        set->last_rx = now;
        s->datagrams++;
        s->bytes += len;
        rx_frame(set, i, text, len);
    } else if (rx_op_is(text, "challenge")) {
        set->challenges++;
        rx_take_cookie(s, text);
        s->phase = RX_CHALLENGED;
        rx_subscribe(set, i, now);
    } else if (rx_op_is(text, "subscribed")) {
        if (s->phase != RX_SUBSCRIBED) {
            set->subscribed++;
        }
        s->phase = RX_SUBSCRIBED;
    } else if (rx_op_is(text, "error")) {
        if (set->errors++ < 3) {
            fprintf(stderr, "orient-load: daemon error: %.200s\n", text);
        }
    }
}

static int rx_drain(rx_set *set, size_t i, rx_batch *b)
{
    int total = 0;
    for (int round = 0; round < RX_BATCHES_PER_SOCKET; round++) {
        for (int k = 0; k < LOAD_BATCH; k++) {
            b->iov[k] = (struct iovec){.iov_base = b->buf[k], .iov_len = LOAD_DGRAM_MAX};
            b->msgs[k].msg_hdr = (struct msghdr){.msg_iov = &b->iov[k], .msg_iovlen = 1};
        }
        int r = recvmmsg(set->socks[i].fd, b->msgs, LOAD_BATCH, MSG_DONTWAIT, NULL);
        if (r < 0) {
            if (errno == EAGAIN || errno == EWOULDBLOCK || errno == ECONNREFUSED) {
                return total;
            }
            perror("orient-load: recvmmsg");
            return -1;
        }
        uint64_t now = load_now_ns();
        for (int k = 0; k < r; k++) {
            rx_datagram(set, i, b->buf[k], b->msgs[k].msg_len, now);
        }
        total += r;
        if (r < LOAD_BATCH) {
            break;
        }
    }
    return total;
}

int rx_pump(rx_set *set, int timeout_ms)
{
    static _Thread_local rx_batch batch;
    struct epoll_event events[RX_EVENTS];
    int n = epoll_wait(set->epfd, events, RX_EVENTS, timeout_ms);
    if (n < 0) {
        if (errno == EINTR) {
            return 0;
        }
        perror("orient-load: epoll_wait");
        return -1;
    }
    int total = 0;
    for (int e = 0; e < n; e++) {
        int r = rx_drain(set, (size_t)events[e].data.u64, &batch);
        if (r < 0) {
            return -1;
        }
        total += r;
    }
    return total;
}

size_t rx_count_subscribed(const rx_set *set)
{
    size_t n = 0;
    for (size_t i = 0; i < set->n; i++) {
        n += set->socks[i].phase == RX_SUBSCRIBED;
    }
    return n;
}

/* An unsubscribe takes effect only with the socket's cookie (a proven address); without one
 * there is nothing to end. */
static void rx_unsubscribe(rx_set *set, size_t i)
{
    rx_sock *s = &set->socks[i];
    char text[160];
    if (s->cookie[0] == '\0') {
        return;
    }
    int len = snprintf(text, sizeof text, "{\"op\":\"unsubscribe\",\"cookie\":\"%s\"}", s->cookie);
    if (len > 0 && (size_t)len < sizeof text) {
        rx_send(set, s, text, len);
    }
}

int rx_churn(rx_set *set, size_t i, uint64_t now)
{
    rx_unsubscribe(set, i);
    close(set->socks[i].fd);
    set->socks[i].fd = -1;
    if (set->socks[i].phase == RX_SUBSCRIBED && set->subscribed > 0) {
        set->subscribed--;
    }
    if (rx_open_one(set, i) != 0) {
        return -1;
    }
    set->churned++;
    rx_subscribe(set, i, now);
    return 0;
}

void rx_unsubscribe_all(rx_set *set)
{
    for (size_t i = 0; i < set->n; i++) {
        if (set->socks[i].fd >= 0 && set->socks[i].phase != RX_BARE) {
            rx_unsubscribe(set, i);
        }
    }
}

void rx_flush(rx_set *set)
{
    for (size_t i = 0; i < set->n; i++) {
        rx_sock *s = &set->socks[i];
        bool complete = s->armed && s->seen == s->parts_n;
        if (complete) {
            s->frames++;
        }
        if (s->ticked && set->tick_step > 0) {
            /* a last frame cut by the window is not expected, as it is not counted */
            s->expected = (uint64_t)((s->tick - s->first_tick) / set->tick_step) + complete;
        }
        s->armed = false;
    }
}

void rx_print_totals(const rx_set *set, FILE *out)
{
    uint64_t d = 0, b = 0, f = 0, l = 0, m = 0, e = 0;
    for (size_t i = 0; i < set->n; i++) {
        d += set->socks[i].datagrams;
        b += set->socks[i].bytes;
        f += set->socks[i].frames;
        l += set->socks[i].lost;
        m += set->socks[i].missed;
        e += set->socks[i].expected;
    }
    double secs = set->last_rx > set->first_rx ? (double)(set->last_rx - set->first_rx) / 1e9 : 0;
    fprintf(out,
            "sockets=%zu subscribed=%zu datagrams=%llu bytes=%llu frames=%llu lost=%llu "
            "seconds=%.6f challenges=%llu errors=%llu churned=%llu",
            set->n, rx_count_subscribed(set), (unsigned long long)d, (unsigned long long)b,
            (unsigned long long)f, (unsigned long long)l, secs, (unsigned long long)set->challenges,
            (unsigned long long)set->errors, (unsigned long long)set->churned);
    if (set->to_daemon) {
        /* by tick number: frames the window's ticks held, and those whose tick never came */
        fprintf(out, " expected_frames=%llu missed_frames=%llu", (unsigned long long)e,
                (unsigned long long)m);
    }
    fprintf(out, "\n");
    fflush(out);
}

int rx_write_capture(const rx_set *set, const char *path)
{
    if (!set->captured) {
        fprintf(stderr, "orient-load: no complete frame was captured\n");
        return -1;
    }
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        perror(path);
        return -1;
    }
    size_t w = fwrite(set->cap_buf, 1, set->cap_len, f);
    int rc = fclose(f);
    if (w != set->cap_len || rc != 0) {
        perror(path);
        return -1;
    }
    return 0;
}

void rx_close(rx_set *set)
{
    if (set->socks != NULL) {
        for (size_t i = 0; i < set->n; i++) {
            if (set->socks[i].fd >= 0) {
                close(set->socks[i].fd);
            }
        }
    }
    if (set->epfd >= 0) {
        close(set->epfd);
    }
    free(set->socks);
    free(set->cap_buf);
    memset(set, 0, sizeof *set);
    set->epfd = -1;
}
