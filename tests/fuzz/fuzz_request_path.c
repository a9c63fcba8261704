/* tests/fuzz/fuzz_request_path.c: the libFuzzer target for the daemon's whole request path:
 * handle_datagram (rate limit, parse, cookie, dispatch, the op's handler, the reply policy) and
 * the tick, through the reply and frame interfaces, on one daemon state that lives across
 * inputs, as orientd's does.
 *
 * An input is a script: its first byte picks the source address (one of 8 ports, so requests
 * from the same peer meet each other's state), and the datagrams that follow are separated by
 * the byte 0xFF (never in UTF-8 JSON). Before each datagram the daemon clock moves on by 4 ms;
 * after one of even length, and after the last, the daemon ticks. Beyond "never crashes", it checks
 * the daemon's promises: every reply to an address that has not proven itself is at most 3 times
 * its request, every reply parses, every frame part fits the payload and parses, and the store and
 * the subscribers stay within their limits. A valid cookie for the peer is spliced in wherever the
 * script says "$COOKIE", so the proven paths (list, subscribe, stats, unsubscribe) are reached too.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <arpa/inet.h>
#include <netinet/in.h>

#include "handle.h"
#include "msg.h"
#include "state.h"
#include "tick.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define FUZZ_PEERS   8
#define FUZZ_REQ_MAX 4200

static void check(bool ok)
{
    if (!ok)
        abort();
}

/* What the sinks check against: the request being answered. */
struct fuzz {
    struct state st;
    struct tick_arena arena;
    char reply[MSG_DATAGRAM_MAX];
    struct reply_sink sink;
    struct frame_sink frames;
    size_t request_len;
    bool proven; /* the request carried this peer's valid cookie */
    double now;
    bool ready;
};

static void on_reply(const struct reply_sink *sink, const struct netaddr *to, size_t len)
{
    struct fuzz *f = sink->ctx;
    (void)to;
    if (!f->proven)
        check(len <= MSG_AMPLIFICATION * f->request_len);
    struct msg_reply r;
    const char *detail;
    check(msg_parse_reply(sink->buf, len, &r, NULL, &detail) == MSG_OK);
}

static void on_frame(void *ctx, const struct netaddr *to, const char *buf, size_t len)
{
    struct fuzz *f = ctx;
    (void)to;
    check(len <= f->st.cfg.payload_size);
    struct msg_reply r;
    const char *detail;
    check(msg_parse_reply(buf, len, &r, NULL, &detail) == MSG_OK && r.op == MSG_REPLY_STATE);
}

static void on_flush(void *ctx)
{
    (void)ctx;
}

static struct fuzz *daemon_once(void)
{
    static struct fuzz f;
    if (!f.ready) {
        struct config cfg;
        config_defaults(&cfg);
        cfg.max_objects = 64; /* small limits, so the fuzzer reaches them */
        cfg.max_subscribers = 4;
        cfg.max_sources = 16;
        cfg.rate_limit = 1000;
        cfg.object_ttl_s = 5;
        cfg.payload_size = MSG_PAYLOAD_MIN;
        cfg.log_level = LOG_ERROR;
        check(state_init(&f.st, &cfg, NULL, 0) == 0);
        check(tick_arena_init(&f.arena, cfg.payload_size) == 0);
        f.sink = (struct reply_sink){f.reply, sizeof f.reply, false, on_reply, &f};
        f.frames = (struct frame_sink){on_frame, on_flush, &f};
        f.now = 1.0;
        f.ready = true;
    }
    return &f;
}

static struct netaddr peer(unsigned i)
{
    struct sockaddr_in in;
    memset(&in, 0, sizeof in);
    in.sin_family = AF_INET;
    in.sin_port = htons((uint16_t)(40000 + i % FUZZ_PEERS));
    in.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    struct netaddr a;
    check(netaddr_set(&a, (const struct sockaddr *)&in) == 0);
    return a;
}

/* Copies the datagram, replacing "$COOKIE" with the peer's cookie; returns its length. */
static size_t splice_cookie(struct fuzz *f, const struct netaddr *a, const uint8_t *in, size_t n,
                            char *out, bool *has_cookie)
{
    char cookie[COOKIE_HEX_LEN + 1];
    size_t cn = cookie_make(&f->st.cookie, a, f->now, cookie);
    size_t len = 0;
    *has_cookie = false;
    for (size_t i = 0; i < n && len < FUZZ_REQ_MAX;) {
        if (n - i >= 7 && memcmp(in + i, "$COOKIE", 7) == 0 && len + cn < FUZZ_REQ_MAX) {
            memcpy(out + len, cookie, cn);
            len += cn;
            i += 7;
            *has_cookie = true;
        } else {
            out[len++] = (char)in[i++];
        }
    }
    return len;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct fuzz *f = daemon_once();
    if (size == 0)
        return 0;
    struct netaddr a = peer(data[0]);
    static char req[FUZZ_REQ_MAX + COOKIE_HEX_LEN];
    size_t start = 1;
    for (size_t i = 1; i <= size; i++) {
        if (i < size && data[i] != 0xFF)
            continue;
        bool has_cookie;
        size_t n = splice_cookie(f, &a, data + start, i - start, req, &has_cookie);
        /* A heap copy of exactly the datagram: ASan sees a read past it. */
        char *dgram = malloc(n ? n : 1);
        check(dgram != NULL);
        memcpy(dgram, req, n);
        f->now += 0.004;
        f->request_len = n;
        f->proven = has_cookie; /* a spliced cookie is valid: the answer may be bigger */
        handle_datagram(&f->st, &f->sink, &a, dgram, n, f->now);
        free(dgram);
        if ((n & 1) == 0 || i == size) { /* a tick after about half of the datagrams */
            f->now += 0.004;
            tick_run(&f->st, &f->arena, &f->frames, f->now, 0.008);
        }
        check(store_count(&f->st.store) <= f->st.cfg.max_objects);
        check(sub_count(&f->st.subs) <= f->st.cfg.max_subscribers);
        check(source_count(&f->st.sources) <= f->st.cfg.max_sources);
        start = i + 1;
    }
    return 0;
}
