/* tests/fuzz/fuzz_request_path.c: the libFuzzer target for the daemon's whole request path:
 * handle_datagram (rate limit, parse, cookie, dispatch, the op's handler, the reply policy) and
 * the tick, through the reply and frame interfaces, on one daemon state that lives across
 * inputs, as orientd's does.
 *
 * An input is a script: its first byte picks the source address (one of 8 ports, so requests
 * from the same peer meet each other's state, or one of 8 WebSocket connections: a connection
 * address through a proven, held sink, as ws.c gives them, that lags in every third tick and
 * closes, as ws.c closes one, at an empty datagram), and the datagrams that follow are separated
 * by the byte 0xFF (never in UTF-8 JSON). Before each datagram the daemon clock moves on by 4 ms;
 * after one of even length, and after the last, the daemon ticks. Beyond "never crashes", it checks
 * the daemon's promises: every reply to an address that has not proven itself is at most 3 times
 * its request, every reply parses, every frame part fits the payload and parses, and the store and
 * the subscribers stay within their limits. A valid cookie for the peer is spliced in wherever the
 * script says "$COOKIE", so the proven paths (list, subscribe, stats, unsubscribe) are reached too.
 *
 * The daemon runs with --keys (FUZZ_KEYS, all with the secret 00 01 .. 1f) and an anonymous role
 * that may do everything, so unsigned scripts reach every handler while signed ones reach the
 * keyring and the roles' refusals. "$CTR" becomes a counter larger than any before it, and a
 * "$SIGN" that ends up as the datagram's tag (..."tag":"$SIGN"}) becomes the right tag for the
 * secret; anything else about those fields (a wrong key name, a literal ctr, a tag elsewhere) is
 * the fuzzer's to vary.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <arpa/inet.h>
#include <netinet/in.h>

#include "auth.h"
#include "handle.h"
#include "msg.h"
#include "state.h"
#include "tick.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define FUZZ_PEERS   8
#define FUZZ_REQ_MAX 4200

/* The keys of the fuzzed daemon: every role's checks, allowed and refused, are a name away. */
static const char FUZZ_KEYS[] =
    "a 000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f admin read:* write:*\n"
    "r 000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f read:arm/* read:p?\n"
    "w 000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f write:arm/*\n";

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
    struct reply_sink sink, conn_sink; /* UDP's, and a WebSocket connection's */
    struct frame_sink frames;
    size_t request_len;
    bool proven; /* the request carried this peer's valid cookie */
    double now;
    uint64_t ctr; /* the last "$CTR" */
    uint8_t secret[AUTH_SECRET_BYTES];
    bool trace; /* $FUZZ_TRACE set: print each request and reply, for writing seeds */
    bool ready;
};

static void on_reply(const struct reply_sink *sink, const struct netaddr *to, size_t len)
{
    struct fuzz *f = sink->ctx;
    (void)to;
    if (f->trace)
        fprintf(stderr, "  <- %.*s\n", (int)len, sink->buf);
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

/* A tap entry: within its bound, and it reads back as the entry it is. */
static void on_tap(void *ctx, const struct netaddr *to, const char *buf, size_t len)
{
    struct fuzz *f = ctx;
    (void)to;
    if (f->trace)
        fprintf(stderr, "  tap %.*s\n", (int)len, buf);
    check(len > 0 && len <= TAP_ENTRY_MAX);
    struct msg_reply r;
    const char *detail;
    check(msg_parse_reply(buf, len, &r, NULL, &detail) == MSG_OK && r.op == MSG_REPLY_TAP);
}

static void on_flush(void *ctx)
{
    (void)ctx;
}

/* Connections lag in every third tick: the tick's keyframes-only path is taken. */
static bool on_lagging(void *ctx, const struct netaddr *to)
{
    const struct fuzz *f = ctx;
    return netaddr_is_conn(to) && f->st.tick % 3 == 0;
}

/* Writes FUZZ_KEYS to a private temporary file (mkstemp's mode 600, as keyfile_load insists) for
 * state_init to load; its name in path. */
static void write_keys(char *path, size_t cap)
{
    const char *dir = getenv("TMPDIR");
    check(snprintf(path, cap, "%s/orient-fuzz-keys-XXXXXX", dir ? dir : "/tmp") < (int)cap);
    int fd = mkstemp(path);
    check(fd >= 0);
    FILE *fp = fdopen(fd, "w");
    check(fp != NULL && fputs(FUZZ_KEYS, fp) >= 0 && fclose(fp) == 0);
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
        write_keys(cfg.keys, sizeof cfg.keys);
        snprintf(cfg.anonymous, sizeof cfg.anonymous, "admin read:* write:*");
        int rc = state_init(&f.st, &cfg, NULL, 0);
        unlink(cfg.keys);
        check(rc == 0);
        check(tick_arena_init(&f.arena, cfg.payload_size) == 0);
        for (unsigned i = 0; i < AUTH_SECRET_BYTES; i++)
            f.secret[i] = (uint8_t)i;
        f.sink = (struct reply_sink){f.reply, sizeof f.reply, false, on_reply, &f, false};
        f.conn_sink = (struct reply_sink){f.reply, sizeof f.reply, true, on_reply, &f, true};
        f.frames = (struct frame_sink){on_frame, on_flush, &f, on_lagging};
        tap_set_sink(&f.st.taps, &(struct tap_sink){on_tap, &f});
        f.now = 1.0;
        f.ctr = 1000000000000000ull;
        f.trace = getenv("FUZZ_TRACE") != NULL;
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
    if (i / FUZZ_PEERS % 2 == 0)
        check(netaddr_set(&a, (const struct sockaddr *)&in) == 0);
    else
        check(netaddr_set_conn(&a, (const struct sockaddr *)&in, i % FUZZ_PEERS) == 0);
    return a;
}

/* Copies the datagram, replacing "$COOKIE" with the peer's cookie, "$CTR" with a fresh counter
 * and "$SIGN" with 32 placeholder digits (their offset in *sign, else SIZE_MAX); its length. */
static size_t splice(struct fuzz *f, const struct netaddr *a, const uint8_t *in, size_t n,
                     char *out, bool *has_cookie, size_t *sign)
{
    char cookie[COOKIE_HEX_LEN + 1];
    size_t cn = cookie_make(&f->st.cookie, a, f->now, cookie);
    size_t len = 0;
    *has_cookie = false;
    *sign = SIZE_MAX;
    for (size_t i = 0; i < n && len < FUZZ_REQ_MAX;) {
        size_t left = n - i, room = FUZZ_REQ_MAX - len;
        if (left >= 7 && memcmp(in + i, "$COOKIE", 7) == 0 && cn < room) {
            memcpy(out + len, cookie, cn);
            len += cn;
            i += 7;
            *has_cookie = true;
        } else if (left >= 4 && memcmp(in + i, "$CTR", 4) == 0 && room > 20) {
            len += (size_t)snprintf(out + len, room, "%llu", (unsigned long long)++f->ctr);
            i += 4;
        } else if (left >= 5 && memcmp(in + i, "$SIGN", 5) == 0 && room > AUTH_TAG_HEX) {
            memset(out + len, '0', AUTH_TAG_HEX);
            *sign = len;
            len += AUTH_TAG_HEX;
            i += 5;
        } else {
            out[len++] = (char)in[i++];
        }
    }
    return len;
}

/* Writes the right tag over the placeholder digits, if they are where the tag belongs. */
static void sign(const struct fuzz *f, char *buf, size_t len, size_t at)
{
    static const char hex[] = "0123456789abcdef";
    struct auth_tagged t;
    if (at == SIZE_MAX || !auth_find_tag(buf, len, &t) || t.hex != at)
        return;
    uint8_t tag[AUTH_TAG_BYTES];
    auth_compute(f->secret, buf, len, at, tag);
    for (unsigned i = 0; i < AUTH_TAG_BYTES; i++) {
        buf[at + 2 * i] = hex[tag[i] >> 4];
        buf[at + 2 * i + 1] = hex[tag[i] & 15];
    }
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
        size_t at;
        size_t n = splice(f, &a, data + start, i - start, req, &has_cookie, &at);
        sign(f, req, n, at);
        if (f->trace)
            fprintf(stderr, "-> %.*s\n", (int)n, req);
        /* A heap copy of exactly the datagram: ASan sees a read past it. */
        char *dgram = malloc(n ? n : 1);
        check(dgram != NULL);
        memcpy(dgram, req, n);
        f->now += 0.004;
        f->request_len = n;
        bool conn = netaddr_is_conn(&a);
        f->proven = has_cookie || conn; /* a spliced cookie is valid: the answer may be bigger */
        if (conn && n == 0)
            state_forget_peer(&f->st, &a); /* as ws.c's close_conn */
        else
            handle_datagram(&f->st, conn ? &f->conn_sink : &f->sink, &a, dgram, n, f->now);
        free(dgram);
        if ((n & 1) == 0 || i == size) { /* a tick after about half of the datagrams */
            f->now += 0.004;
            tick_run(&f->st, &f->arena, &f->frames, f->now, 0.008);
        }
        check(store_count(&f->st.store) <= f->st.cfg.max_objects);
        check(sub_count(&f->st.subs) <= f->st.cfg.max_subscribers);
        check(f->st.taps.n <= TAP_MAX);
        check(source_count(&f->st.sources) <= f->st.cfg.max_sources);
        start = i + 1;
    }
    return 0;
}
