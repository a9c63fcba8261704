/* tests/lib/fakeorient.c: the scripted fake orientd (see fakeorient.h). */
#include "fakeorient.h"

#include <arpa/inet.h>
#include <poll.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmocka.h>

#include "msg.h"

static void new_cookie(struct fake *f)
{
    unsigned g = ++f->generation;
    snprintf(f->cookie, sizeof f->cookie, "%08x%08x%08x%08x", 0xc0ffee00u + g, (unsigned)f->port,
             0x12345678u, g * 7919u);
}

static void reply(struct fake *f, const struct sockaddr_in *to, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void reply(struct fake *f, const struct sockaddr_in *to, const char *fmt, ...)
{
    char buf[2048];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    (void)sendto(f->fd, buf, (size_t)n, 0, (const struct sockaddr *)to, sizeof *to);
}

/* The id member to echo, with its comma: ",\"id\":17", or "". */
static void id_member(const struct msg_request *req, char *out, size_t cap)
{
    if (req->id.len)
        snprintf(out, cap, ",\"id\":%s", req->id.text);
    else
        out[0] = '\0';
}

static bool cookie_ok(struct fake *f, const struct msg_request *req, const struct sockaddr_in *to,
                      const char *id)
{
    if (req->cookie_len == strlen(f->cookie) &&
        memcmp(req->cookie, f->cookie, req->cookie_len) == 0)
        return true;
    if (req->cookie_len) {
        f->bad_cookies++;
        reply(f, to, "{\"op\":\"error\",\"code\":\"bad_cookie\",\"detail\":\"fake\"%s}", id);
    } else {
        reply(f, to, "{\"op\":\"challenge\",\"cookie\":\"%s\"%s}", f->cookie, id);
    }
    return false;
}

static void answer(struct fake *f, const char *buf, size_t len, const struct sockaddr_in *from)
{
    struct msg_request req;
    char id[MSG_ID_JSON_MAX + 16];
    if (msg_parse_request(buf, len, MSG_DATAGRAM_MAX, &req, f->items, MSG_BATCH_MAX, NULL) !=
        MSG_OK)
        return;
    id_member(&req, id, sizeof id);
    f->client = *from;
    f->have_client = true;
    if (req.op == MSG_OP_BATCH) {
        f->batches++;
        f->batch_items += (int)req.n_items;
        for (size_t i = 0; i < req.n_items; i++) {
            if (f->items[i].op == MSG_OP_SET || f->items[i].op == MSG_OP_ROTATE) {
                f->updates++;
                f->last = f->items[i];
            }
        }
    } else if (req.op == MSG_OP_SET || req.op == MSG_OP_ROTATE) {
        f->updates++;
        f->last = req.u;
    }
    if (msg_op_may_be_challenged(req.op) && !cookie_ok(f, &req, from, id))
        return;
    if (req.op == MSG_OP_SUBSCRIBE && req.tap) {
        f->subscribes++;
        f->subscribed = true;
        reply(f, from, "{\"op\":\"subscribed\",\"expires\":%g,\"tap\":true,\"rate\":1000%s}",
              f->expires, id);
    } else if (req.op == MSG_OP_SUBSCRIBE) {
        f->subscribes++;
        f->subscribed = true;
        reply(f, from, "{\"op\":\"subscribed\",\"expires\":%g,\"hz\":10,\"every\":1%s}", f->expires,
              id);
    } else if (req.op == MSG_OP_GET && f->object[0]) {
        reply(f, from, "{\"op\":\"object\",%s%s}", f->object, id);
    } else if (req.op == MSG_OP_UNSUBSCRIBE) {
        f->unsubscribes++;
        f->subscribed = false;
        reply(f, from, "{\"op\":\"ack\"%s}", id);
    } else if (req.op == MSG_OP_PING) {
        reply(f, from, "{\"op\":\"pong\",\"t\":1.5%s}", id);
    } else if (req.ack) {
        reply(f, from, "{\"op\":\"ack\"%s}", id);
    }
}

static void *run(void *arg)
{
    struct fake *f = arg;
    for (;;) {
        struct pollfd p = {.fd = f->fd, .events = POLLIN};
        (void)poll(&p, 1, 20);
        pthread_mutex_lock(&f->mu);
        bool stop = f->stop;
        struct sockaddr_in from;
        socklen_t fl = sizeof from;
        ssize_t n = stop ? -1
                         : recvfrom(f->fd, f->buf, sizeof f->buf, MSG_DONTWAIT,
                                    (struct sockaddr *)&from, &fl);
        if (n > 0 && !f->silent)
            answer(f, f->buf, (size_t)n, &from);
        pthread_mutex_unlock(&f->mu);
        if (stop)
            return NULL;
    }
}

void fake_start(struct fake *f, double expires)
{
    memset(f, 0, sizeof *f);
    f->expires = expires;
    f->fd = socket(AF_INET, SOCK_DGRAM, 0);
    assert_true(f->fd >= 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    assert_int_equal(bind(f->fd, (struct sockaddr *)&a, sizeof a), 0);
    socklen_t al = sizeof a;
    assert_int_equal(getsockname(f->fd, (struct sockaddr *)&a, &al), 0);
    f->port = ntohs(a.sin_port);
    snprintf(f->port_text, sizeof f->port_text, "%u", (unsigned)f->port);
    new_cookie(f);
    pthread_mutex_init(&f->mu, NULL);
    assert_int_equal(pthread_create(&f->thread, NULL, run, f), 0);
}

void fake_send(struct fake *f, const char *json)
{
    pthread_mutex_lock(&f->mu);
    assert_true(f->have_client);
    (void)sendto(f->fd, json, strlen(json), 0, (const struct sockaddr *)&f->client,
                 sizeof f->client);
    pthread_mutex_unlock(&f->mu);
}

void fake_sendf(struct fake *f, const char *fmt, ...)
{
    char buf[8192];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    fake_send(f, buf);
}

void fake_restart(struct fake *f)
{
    pthread_mutex_lock(&f->mu);
    new_cookie(f);
    f->subscribed = false;
    pthread_mutex_unlock(&f->mu);
}

void fake_silence(struct fake *f, bool silent)
{
    pthread_mutex_lock(&f->mu);
    f->silent = silent;
    pthread_mutex_unlock(&f->mu);
}

void fake_object(struct fake *f, const char *members)
{
    pthread_mutex_lock(&f->mu);
    snprintf(f->object, sizeof f->object, "%s", members);
    pthread_mutex_unlock(&f->mu);
}

int fake_last(struct fake *f, struct msg_update *out)
{
    pthread_mutex_lock(&f->mu);
    *out = f->last;
    int n = f->updates;
    pthread_mutex_unlock(&f->mu);
    return n;
}

int fake_count(struct fake *f, const int *counter)
{
    pthread_mutex_lock(&f->mu);
    int v = *counter;
    pthread_mutex_unlock(&f->mu);
    return v;
}

void fake_stop(struct fake *f)
{
    pthread_mutex_lock(&f->mu);
    f->stop = true;
    pthread_mutex_unlock(&f->mu);
    pthread_join(f->thread, NULL);
    close(f->fd);
    pthread_mutex_destroy(&f->mu);
}
