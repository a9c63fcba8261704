/* daemon/ws.c: HTTP and WebSocket on libwebsockets, on the server's loop (see ws.h).
 *
 * lws calls one function, ws_callback, for everything on its connections: HTTP requests (served
 * by its file mounts through lws_callback_http_dummy), the upgrade's filter, established,
 * received, writeable and closed. A connection's slot is found from its session data; a
 * frame's, from the number in its address. Idle connections are found by one sweep of the slots
 * a second, on a timer of our own.
 *
 * The send queue is one buffer per connection, grown by doubling up to --ws-queue and reused:
 * messages are stored back to back, each as its length, LWS_PRE bytes of room that lws_write
 * needs for the frame header, and the text, and sent from the head whenever lws says the socket
 * takes more. No allocation per message after warm-up. */
#include "ws.h"

#include <libwebsockets.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* A queued message: its length, then (at an offset of WS_HDR) the LWS_PRE bytes and the text. */
#define WS_HDR         8
#define WS_QUEUE_START 16384
#define WS_SLOT_BITS   16
#define WS_SLOT_MASK   ((1u << WS_SLOT_BITS) - 1)
#define WS_ORIGIN_MAX  256
#define WS_URI_MAX     16
/* How long a stop waits for the connections' close frames to go out. */
#define WS_STOP_GRACE_MS 200
/* How long a connection the daemon closes may take to take its close frame (s). */
#define WS_CLOSE_GRACE_S 1

struct ws_conn {
    struct lws *wsi; /* NULL: the slot is free */
    uint32_t id;     /* slot | generation << 16: the number in addr */
    struct netaddr addr;
    char *q; /* the send queue: q_cap bytes, messages from q_head to q_tail */
    size_t q_cap, q_head, q_tail;
    char *rx; /* a message that arrives in fragments, up to --max-request bytes */
    size_t rx_len;
    int closing;    /* a close code to send at the next writeable, or 0 */
    double last_rx; /* daemon clock of the last message received (or of the open) */
    struct ws_conn *next_free;
};

/* lws's per-connection data: the slot, or NULL for a connection refused at open. */
struct ws_session {
    struct ws_conn *conn;
    int refuse; /* the close code of a refused connection */
};

static size_t queued(const struct ws_conn *c)
{
    return c->q_tail - c->q_head;
}

static size_t entry_size(size_t len)
{
    return (WS_HDR + LWS_PRE + len + 7) & ~(size_t)7;
}

/* Asks lws to close c with code as soon as it may write (a close from outside its callback). */
static void close_soon(struct ws_conn *c, int code)
{
    if (c->closing == 0) {
        c->closing = code;
    }
    lws_callback_on_writable(c->wsi);
    /* A peer that reads nothing never makes its socket writable, so the close frame may never
     * go: lws drops the connection after WS_CLOSE_GRACE_S either way. */
    lws_set_timeout(c->wsi, PENDING_TIMEOUT_CLOSE_SEND, WS_CLOSE_GRACE_S);
}

/* Makes room for need more bytes at the tail: compacts, then grows up to limit. */
static bool make_room(struct ws_conn *c, size_t need, size_t limit)
{
    if (c->q_tail + need <= c->q_cap) {
        return true;
    }
    if (c->q_head > 0) {
        memmove(c->q, c->q + c->q_head, queued(c));
        c->q_tail -= c->q_head;
        c->q_head = 0;
    }
    if (c->q_tail + need <= c->q_cap) {
        return true;
    }
    if (c->q_tail + need > limit) {
        return false;
    }
    size_t cap = c->q_cap ? c->q_cap : WS_QUEUE_START;
    while (cap < c->q_tail + need) {
        cap *= 2;
    }
    cap = cap < limit ? cap : limit;
    char *q = realloc(c->q, cap);
    if (q == NULL) {
        return false;
    }
    c->q = q;
    c->q_cap = cap;
    return true;
}

/* Queues one text message for c, or closes c (4001) when its queue is full. */
static void enqueue(struct ws_server *w, struct ws_conn *c, const char *buf, size_t len)
{
    if (c->closing != 0) {
        return;
    }
    size_t need = entry_size(len);
    if (!make_room(c, need, w->st->cfg.ws_queue)) {
        /* A tick queues a whole frame before lws may write any of it: a queue smaller than one
         * full frame closes even a peer that reads, which only a larger --ws-queue mends. */
        w->st->stats.ws.slow++;
        char who[NETADDR_TEXT_MAX];
        netaddr_format(&c->addr, who, sizeof who);
        log_write(&w->st->log, LOG_WARN,
                  "websocket %s: closed, %zu bytes waiting and %zu more do not fit --ws-queue "
                  "%lu (a full frame needs about 100 bytes an object: raise it if this peer "
                  "reads)",
                  who, queued(c), len, (unsigned long)w->st->cfg.ws_queue);
        close_soon(c, WS_CLOSE_TOO_SLOW);
        return;
    }
    bool was_empty = queued(c) == 0;
    char *e = c->q + c->q_tail;
    uint64_t n = len;
    memcpy(e, &n, sizeof n);
    memcpy(e + WS_HDR + LWS_PRE, buf, len);
    c->q_tail += need;
    if (was_empty) { /* else a writeable is asked for already: drain asks again while any is left */
        lws_callback_on_writable(c->wsi);
    }
}

/* Sends from the head of c's queue while the socket takes it. -1: the connection failed. */
static int drain(struct ws_server *w, struct ws_conn *c)
{
    while (queued(c) > 0) {
        char *e = c->q + c->q_head;
        uint64_t n;
        memcpy(&n, e, sizeof n);
        unsigned char *text = (unsigned char *)e + WS_HDR + LWS_PRE;
        if (lws_write(c->wsi, text, (size_t)n, LWS_WRITE_TEXT) < (int)n) {
            return -1;
        }
        w->st->stats.ws.messages_out++;
        w->st->stats.ws.bytes_out += n;
        c->q_head += entry_size((size_t)n);
        if (lws_send_pipe_choked(c->wsi)) {
            break;
        }
    }
    if (queued(c) == 0) {
        c->q_head = c->q_tail = 0;
    } else {
        lws_callback_on_writable(c->wsi);
    }
    return 0;
}

static struct ws_conn *conn_of(const struct ws_server *w, const struct netaddr *to)
{
    if (w->conns == NULL || !netaddr_is_conn(to)) {
        return NULL;
    }
    uint32_t id = netaddr_conn(to);
    if ((id & WS_SLOT_MASK) >= w->st->cfg.max_ws) {
        return NULL;
    }
    struct ws_conn *c = &w->conns[id & WS_SLOT_MASK];
    return c->wsi != NULL && c->id == id ? c : NULL;
}

void ws_send(struct ws_server *w, const struct netaddr *to, const char *buf, size_t len)
{
    struct ws_conn *c = conn_of(w, to);
    if (c != NULL) {
        enqueue(w, c, buf, len);
    }
}

bool ws_lagging(const struct ws_server *w, const struct netaddr *to)
{
    const struct ws_conn *c = conn_of(w, to);
    return c != NULL && queued(c) > w->st->cfg.ws_queue / 2;
}

/* The reply sink's send. */
static void ws_reply(const struct reply_sink *sink, const struct netaddr *to, size_t len)
{
    ws_send(sink->ctx, to, sink->buf, len);
}

/* ---- Opening and closing ---------------------------------------------------------------- */

/* True if a browser's Origin may open /ws: none given (not a browser), any with "*", one listed
 * in --http-origin, or by default one whose host[:port] is the request's Host. */
static bool origin_allowed(struct lws *wsi, const char *allowed)
{
    char origin[WS_ORIGIN_MAX], host[WS_ORIGIN_MAX];
    if (lws_hdr_copy(wsi, origin, sizeof origin, WSI_TOKEN_ORIGIN) <= 0) {
        return true;
    }
    if (strcmp(allowed, "*") == 0) {
        return true;
    }
    if (allowed[0] == '\0') {
        const char *sep = strstr(origin, "://");
        return sep != NULL && lws_hdr_copy(wsi, host, sizeof host, WSI_TOKEN_HOST) > 0 &&
               strcmp(sep + 3, host) == 0;
    }
    size_t n = strlen(origin);
    for (const char *p = allowed; *p != '\0';) {
        size_t len = strcspn(p, ",");
        if (len == n && memcmp(p, origin, n) == 0) {
            return true;
        }
        p += len + (p[len] == ',');
    }
    return false;
}

/* A new connection at /ws: a slot and its address, or a refusal to send once it is open. */
/* Whether a new connection may have the next free slot: 0 with its address in *addr (the
 * slot's number with the next generation), or the close code that refuses it. */
static int admit(const struct ws_server *w, struct lws *wsi, struct netaddr *addr)
{
    if (!origin_allowed(wsi, w->st->cfg.http_origin)) {
        return WS_CLOSE_POLICY;
    }
    union {
        struct sockaddr sa;
        struct sockaddr_storage ss;
    } peer;
    socklen_t plen = sizeof peer;
    const struct ws_conn *c = w->free;
    if (c == NULL || getpeername(lws_get_socket_fd(wsi), &peer.sa, &plen) != 0) {
        return WS_CLOSE_TRY_LATER; /* no slot, or a peer gone already */
    }
    uint32_t slot = (uint32_t)(c - w->conns);
    uint32_t gen = ((c->id >> WS_SLOT_BITS) + 1) & WS_SLOT_MASK;
    return netaddr_set_conn(addr, &peer.sa, slot | gen << WS_SLOT_BITS) == 0 ? 0
                                                                             : WS_CLOSE_TRY_LATER;
}

static void open_conn(struct ws_server *w, struct lws *wsi, struct ws_session *ss)
{
    struct netaddr addr;
    *ss = (struct ws_session){NULL, admit(w, wsi, &addr)};
    if (ss->refuse != 0) {
        w->st->stats.ws.refused++;
        return;
    }
    struct ws_conn *c = w->free;
    w->free = c->next_free;
    c->addr = addr;
    c->id = netaddr_conn(&addr);
    c->wsi = wsi;
    c->q_head = c->q_tail = c->rx_len = 0;
    c->closing = 0;
    ss->conn = c;
    w->n_conns++;
    w->st->stats.ws.open = w->n_conns;
    w->st->stats.ws.accepted++;
    c->last_rx = state_clock(w->st, uv_hrtime());
    char who[NETADDR_TEXT_MAX];
    netaddr_format(&c->addr, who, sizeof who);
    log_write(&w->st->log, LOG_INFO, "websocket %s open; %u connection(s)", who,
              (unsigned)w->n_conns);
}

static void finish_stop(uv_timer_t *timer);

/* The connection closed: its subscription and tap end, its slot is free again (its buffers are
 * freed: a slow peer's queue may have grown large). */
static void close_conn(struct ws_server *w, struct ws_session *ss)
{
    struct ws_conn *c = ss->conn;
    if (c == NULL) {
        return;
    }
    struct state *st = w->st;
    state_forget_peer(st, &c->addr);
    char who[NETADDR_TEXT_MAX];
    netaddr_format(&c->addr, who, sizeof who);
    log_write(&st->log, LOG_INFO, "websocket %s closed; %u connection(s)", who,
              (unsigned)(w->n_conns - 1));
    free(c->q);
    free(c->rx);
    c->q = c->rx = NULL;
    c->q_cap = 0;
    c->wsi = NULL;
    c->next_free = w->free;
    w->free = c;
    w->n_conns--;
    st->stats.ws.open = w->n_conns;
    if (w->stopping && w->n_conns == 0) {
        uv_timer_start(&w->idle, finish_stop, 0, 0); /* the last one: finish now */
    }
    ss->conn = NULL;
}

/* ---- Receiving ---------------------------------------------------------------------------- */

/* One complete text message: a request, through the same path as a datagram. */
static void request(struct ws_server *w, struct ws_conn *c, const char *msg, size_t len)
{
    struct state *st = w->st;
    st->stats.ws.messages_in++;
    st->stats.ws.bytes_in += len;
    handle_datagram(st, &w->sink, &c->addr, msg, len, state_clock(st, uv_hrtime()));
}

/* A piece of a message: handled at once when it is all of it, else gathered in c->rx. A binary
 * message or one over --max-request closes the connection. */
static void receive(struct ws_server *w, struct lws *wsi, struct ws_conn *c, const char *in,
                    size_t len)
{
    uint32_t max = w->st->cfg.max_request;
    c->last_rx = state_clock(w->st, uv_hrtime());
    if (c->closing != 0) {
        return;
    }
    if (lws_frame_is_binary(wsi)) {
        w->st->stats.ws.bad++;
        close_soon(c, WS_CLOSE_UNSUPPORTED);
        return;
    }
    if (c->rx_len + len > max) {
        w->st->stats.ws.bad++;
        close_soon(c, WS_CLOSE_TOO_BIG);
        return;
    }
    bool last = lws_is_final_fragment(wsi) && lws_remaining_packet_payload(wsi) == 0;
    if (c->rx_len == 0 && last) { /* the usual message, whole in one piece: no copy */
        request(w, c, in, len);
        return;
    }
    if (c->rx == NULL && (c->rx = malloc(max)) == NULL) {
        close_soon(c, WS_CLOSE_TRY_LATER);
        return;
    }
    memcpy(c->rx + c->rx_len, in, len);
    c->rx_len += len;
    if (last) {
        request(w, c, c->rx, c->rx_len);
        c->rx_len = 0;
    }
}

/* lws's own opcode for a close frame, the value lws-write.h reserves for it. lws 4.1 sends the
 * frame of lws_close_reason only for a close decided while receiving; one decided in the
 * writeable callback (a full queue, idleness, a refusal at open) would drop the TCP connection
 * without a close frame, and the peer would see 1006 instead of the reason. */
#define WS_WRITE_CLOSE ((enum lws_write_protocol)4)

/* Sends a close frame (the code, big-endian, and its reason); lws closes the connection on -1. */
static int send_close(struct lws *wsi, int code)
{
    const char *why = code == WS_CLOSE_POLICY        ? "origin not allowed"
                      : code == WS_CLOSE_TRY_LATER   ? "too many connections"
                      : code == WS_CLOSE_UNSUPPORTED ? "text messages only"
                      : code == WS_CLOSE_TOO_BIG     ? "message too big"
                      : code == WS_CLOSE_TOO_SLOW    ? "too slow"
                      : code == WS_CLOSE_IDLE        ? "idle"
                                                     : "closing";
    unsigned char frame[LWS_PRE + 2 + 32];
    size_t n = strlen(why);
    frame[LWS_PRE] = (unsigned char)(code >> 8);
    frame[LWS_PRE + 1] = (unsigned char)(code & 0xff);
    memcpy(frame + LWS_PRE + 2, why, n);
    (void)lws_write(wsi, frame + LWS_PRE, 2 + n, WS_WRITE_CLOSE); /* closing either way */
    return -1;
}

static int ws_callback(struct lws *wsi, enum lws_callback_reasons reason, void *user, void *in,
                       size_t len)
{
    struct lws_context *ctx = lws_get_context(wsi);
    struct ws_server *w = ctx != NULL ? lws_context_user(ctx) : NULL;
    struct ws_session *ss = user;
    if (w == NULL) { /* lws's own connections, before our context is there: none of ours */
        return lws_callback_http_dummy(wsi, reason, user, in, len);
    }
    switch (reason) {
    case LWS_CALLBACK_FILTER_HTTP_CONNECTION:
        /* GET (and HEAD) only: the mounts would answer a POST with the file too */
        if (lws_hdr_total_length(wsi, WSI_TOKEN_GET_URI) > 0 ||
            lws_hdr_total_length(wsi, WSI_TOKEN_HEAD_URI) > 0) {
            return 0;
        }
        lws_return_http_status(wsi, HTTP_STATUS_METHOD_NOT_ALLOWED, NULL);
        return 1;
    case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION: {
        char uri[WS_URI_MAX];
        return lws_hdr_copy(wsi, uri, sizeof uri, WSI_TOKEN_GET_URI) > 0 && strcmp(uri, "/ws") == 0
                   ? 0
                   : 1; /* upgrades are served at /ws only */
    }
    case LWS_CALLBACK_ESTABLISHED:
        open_conn(w, wsi, ss);
        if (ss->refuse != 0) {
            lws_callback_on_writable(wsi);
        }
        return 0;
    case LWS_CALLBACK_RECEIVE:
        if (ss->conn != NULL) {
            receive(w, wsi, ss->conn, in, len);
        }
        return 0;
    case LWS_CALLBACK_SERVER_WRITEABLE:
        if (ss->conn == NULL) {
            return send_close(wsi, ss->refuse != 0 ? ss->refuse : WS_CLOSE_SHUTTING_OFF);
        }
        if (ss->conn->closing != 0) {
            return send_close(wsi, ss->conn->closing);
        }
        return drain(w, ss->conn);
    case LWS_CALLBACK_CLOSED:
        close_conn(w, ss);
        return 0;
    default:
        return lws_callback_http_dummy(wsi, reason, user, in, len);
    }
}

/* The end of a stop: every connection has closed (or the grace is over); lws's handles close
 * with the context. Runs on the idle timer, never inside an lws callback. */
static void finish_stop(uv_timer_t *timer)
{
    struct ws_server *w = timer->data;
    if (w->ctx != NULL) {
        lws_context_destroy(w->ctx); /* close_conn for any connection still open */
        w->ctx = NULL;
    }
    uv_close((uv_handle_t *)timer, NULL);
}

/* Once a second: closes the connections that sent nothing for --ws-idle seconds. */
static void sweep_idle(uv_timer_t *timer)
{
    struct ws_server *w = timer->data;
    double now = state_clock(w->st, uv_hrtime());
    for (uint32_t i = 0; i < w->st->cfg.max_ws; i++) {
        struct ws_conn *c = &w->conns[i];
        if (c->wsi != NULL && c->closing == 0 && now - c->last_rx > w->st->cfg.ws_idle_s) {
            w->st->stats.ws.idle++;
            close_soon(c, WS_CLOSE_IDLE);
        }
    }
}

/* ---- Lifecycle ------------------------------------------------------------------------------ */

/* The first protocol serves connections that name none, so /ws needs no subprotocol. */
static const struct lws_protocols ws_protocols[] = {
    {"orient", ws_callback, sizeof(struct ws_session), 65536, 0, NULL, 0},
    {NULL, NULL, 0, 0, 0, NULL, 0},
};

/* Says where the viewer comes from, and warns when it is not there: the WebSocket works
 * without it, but a browser at / would get a 404 and no clue. */
static void log_root(struct state *st, const char *root)
{
    char index[CONFIG_PATH_MAX + sizeof "/index.html"];
    snprintf(index, sizeof index, "%s/index.html", root);
    if (access(index, R_OK) == 0) {
        log_write(&st->log, LOG_INFO, "http: the viewer from %s, three.js from %s", root,
                  ORIENT_THREE_DIR);
    } else {
        log_write(&st->log, LOG_WARN,
                  "http: no viewer at --http-root %s (no readable index.html): / answers 404, "
                  "/ws works",
                  root);
    }
}

int ws_init(struct ws_server *w, uv_loop_t *loop, struct state *st)
{
    memset(w, 0, sizeof *w);
    w->st = st;
    const struct config *cfg = &st->cfg;
    if (cfg->http_port == 0 && !cfg->http_auto) {
        return 0;
    }
    w->conns = calloc(cfg->max_ws, sizeof *w->conns);
    w->reply = malloc(MSG_DATAGRAM_MAX);
    w->mounts = malloc(2 * sizeof *w->mounts); /* lws keeps pointers to them, to the end */
    if (w->conns == NULL || w->reply == NULL || w->mounts == NULL) {
        log_write(&st->log, LOG_ERROR, "websocket: out of memory");
        return -1;
    }
    for (uint32_t i = cfg->max_ws; i-- > 0;) {
        w->conns[i].id = i;
        w->conns[i].next_free = w->free;
        w->free = &w->conns[i];
    }
    w->sink = (struct reply_sink){w->reply, MSG_DATAGRAM_MAX, true, ws_reply, w, true};
    w->mounts[1] = (struct lws_http_mount){
        .mountpoint = "/three",
        .origin = ORIENT_THREE_DIR,
        .origin_protocol = LWSMPRO_FILE,
        .mountpoint_len = 6,
    };
    w->mounts[0] = (struct lws_http_mount){
        .mount_next = &w->mounts[1],
        .mountpoint = "/",
        .origin = cfg->http_root,
        .def = "index.html",
        .origin_protocol = LWSMPRO_FILE,
        .mountpoint_len = 1,
    };
    lws_set_log_level(LLL_ERR, NULL);
    struct lws_context_creation_info info;
    memset(&info, 0, sizeof info);
    void *loops[] = {loop};
    info.port = cfg->http_auto ? 0 : cfg->http_port;
    info.iface = cfg->bind;
    info.protocols = ws_protocols;
    info.mounts = w->mounts;
    info.user = w;
    info.foreign_loops = loops;
    info.options = LWS_SERVER_OPTION_LIBUV | LWS_SERVER_OPTION_VALIDATE_UTF8 |
                   (strchr(cfg->bind, ':') ? 0 : LWS_SERVER_OPTION_DISABLE_IPV6);
    w->ctx = lws_create_context(&info);
    if (w->ctx == NULL) {
        log_write(&st->log, LOG_ERROR,
                  "http://%s:%u: cannot listen (in use, or no libuv "
                  "event library: libwebsockets-evlib-uv)",
                  cfg->bind, (unsigned)info.port);
        return -1;
    }
    int port = lws_get_vhost_listen_port(lws_get_vhost_by_name(w->ctx, "default"));
    w->port = port > 0 ? (uint16_t)port : 0;
    log_root(st, cfg->http_root);
    int rc = uv_timer_init(loop, &w->idle);
    if (rc == 0) {
        w->idle.data = w;
        w->idle_ready = true;
        rc = uv_timer_start(&w->idle, sweep_idle, 1000, 1000);
    }
    if (rc != 0) {
        log_write(&st->log, LOG_ERROR, "websocket idle timer: %s", uv_strerror(rc));
        return -1;
    }
    return 0;
}

void ws_stop(struct ws_server *w)
{
    if (w->stopping) {
        return;
    }
    w->stopping = true;
    if (w->ctx == NULL || !w->idle_ready) {
        if (w->ctx != NULL) {
            lws_context_destroy(w->ctx);
            w->ctx = NULL;
        }
        return;
    }
    /* Each open connection is sent its close frame (1001) at its next writeable; the context
     * goes when the last has closed, or after WS_STOP_GRACE_MS for a peer that never reads. */
    for (uint32_t i = 0; i < w->st->cfg.max_ws; i++) {
        if (w->conns[i].wsi != NULL) {
            close_soon(&w->conns[i], WS_CLOSE_SHUTTING_OFF);
        }
    }
    uv_timer_start(&w->idle, finish_stop, w->n_conns == 0 ? 0 : WS_STOP_GRACE_MS, 0);
}

void ws_close(struct ws_server *w)
{
    ws_stop(w);
    if (w->conns != NULL) {
        for (uint32_t i = 0; i < w->st->cfg.max_ws; i++) {
            free(w->conns[i].q);
            free(w->conns[i].rx);
        }
    }
    free(w->conns);
    free(w->reply);
    free(w->mounts);
    w->conns = NULL;
    w->reply = NULL;
    w->mounts = NULL;
}
