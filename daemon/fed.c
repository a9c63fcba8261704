/* daemon/fed.c: the NATS link of the federation (see fed.h): the live connection on the loop,
 * the inbox between nats.c's threads and the loop, the resync worker and the 1 Hz upkeep. */
#include "fed.h"

#include <nats/adapters/libuv.h> /* static functions: included here only */
#include <sodium.h>
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* One inbox entry: a live message, a bucket entry, or the worker's mark that every record of
 * the bucket is before it. */
struct fed_item {
    natsMsg *msg;
    kvEntry *entry;
};

static void item_free(struct fed_item *it)
{
    natsMsg_Destroy(it->msg);
    kvEntry_Destroy(it->entry);
}

/* ---- The inbox (any thread) ---------------------------------------------------------- */

/* Adds it for the loop. A live message (wait false) is dropped when the inbox is full, and a
 * resync is due then; the worker (wait true) waits for room. After fed_stop, everything is
 * dropped. The loop is woken under the lock, so never after fed_stop closed its handle. */
static void inbox_push(struct fed *f, struct fed_item it, bool wait)
{
    uv_mutex_lock(&f->lock);
    while (wait && f->count == FED_INBOX && !f->stopping)
        uv_cond_wait(&f->room, &f->lock);
    bool take = f->count < FED_INBOX && !f->stopping;
    if (take) {
        f->inbox[(f->head + f->count) % FED_INBOX] = it;
        f->count++;
        uv_async_send(&f->wake);
    } else if (!f->stopping) {
        f->receive_dropped++;
        f->resync_due = true;
    }
    uv_mutex_unlock(&f->lock);
    if (!take)
        item_free(&it);
}

/* Sets the flags of a connection event and wakes the loop. */
static void note_event(struct fed *f, bool connected, bool resync)
{
    uv_mutex_lock(&f->lock);
    f->connected = connected;
    f->resync_due = f->resync_due || resync;
    if (!f->stopping)
        uv_async_send(&f->wake);
    uv_mutex_unlock(&f->lock);
}

static void on_msg(natsConnection *nc, natsSubscription *sub, natsMsg *msg, void *closure)
{
    (void)nc;
    (void)sub;
    inbox_push(closure, (struct fed_item){.msg = msg}, false);
}

static void on_disconnected(natsConnection *nc, void *closure)
{
    (void)nc;
    note_event(closure, false, false);
}

static void on_reconnected(natsConnection *nc, void *closure)
{
    (void)nc;
    note_event(closure, true, true); /* what was published meanwhile is in the bucket */
}

static void on_error(natsConnection *nc, natsSubscription *sub, natsStatus err, void *closure)
{
    (void)sub;
    if (err == NATS_SLOW_CONSUMER) /* nats.c dropped messages for us: read the bucket again */
        note_event(closure, natsConnection_Status(nc) == NATS_CONN_STATUS_CONNECTED, true);
}

/* ---- Applying records (the loop) ----------------------------------------------------- */

/* Counts a live record against its peer: presence, and gaps in its sequence. */
static void note_peer(struct fed *f, const struct fedrec *r, double now)
{
    uint32_t h = (uint32_t)(r->origin * 0x9E3779B97F4A7C15u >> 56);
    for (uint32_t i = 0; i < 8; i++) { /* a short probe: more peers than that share no gaps */
        struct fed_peer *p = &f->peers[(h + i) % FED_PEERS];
        if (p->origin == 0)
            *p = (struct fed_peer){.origin = r->origin, .seen = -FED_PEER_S - 1};
        if (p->origin != r->origin)
            continue;
        if (p->seen < now - FED_PEER_S) /* new, or back: present from now (the timer recounts) */
            f->st->stats.fed.peers++;
        if (p->oseq != 0 && r->oseq > p->oseq + 1)
            f->st->stats.fed.gaps += r->oseq - p->oseq - 1;
        p->oseq = r->oseq > p->oseq ? r->oseq : p->oseq;
        p->seen = now;
        return;
    }
}

static void note_lag(struct fed *f, const struct fedrec *r, double now)
{
    struct stats_fed *n = &f->st->stats.fed;
    double lag = (double)((int64_t)merge_time_us(&f->st->merge, now) - (int64_t)r->stamp_us) / 1e3;
    n->lag_ms = lag;
    if (lag > n->lag_max_ms)
        n->lag_max_ms = lag;
}

/* The record in item it, checked against the key it came under. */
static bool decode_item(const struct fed *f, const struct fed_item *it, struct fedrec *r)
{
    const char *data, *key;
    size_t len, key_len;
    if (it->msg != NULL) {
        data = natsMsg_GetData(it->msg);
        len = (size_t)natsMsg_GetDataLength(it->msg);
        key = natsMsg_GetSubject(it->msg);
        if (strncmp(key, f->prefix, f->prefix_len) != 0)
            return false;
        key += f->prefix_len;
    } else {
        data = kvEntry_Value(it->entry);
        len = (size_t)kvEntry_ValueLen(it->entry);
        key = kvEntry_Key(it->entry);
    }
    key_len = strlen(key);
    char name[MSG_NAME_MAX + 1];
    const char *why;
    return data != NULL && fedrec_decode(data, len, r, &why) &&
           fedrec_name_of(key, key_len, name) == r->name_len &&
           memcmp(name, r->name, r->name_len) == 0;
}

static void apply_item(struct fed *f, const struct fed_item *it, double now)
{
    struct state *st = f->st;
    struct fedrec r;
    st->stats.fed.received++;
    if (it->entry != NULL)
        st->stats.fed.resync_records++;
    if (!decode_item(f, it, &r)) {
        st->stats.fed.bad++;
        return;
    }
    if (it->msg != NULL) {
        note_peer(f, &r, now);
        note_lag(f, &r, now);
    }
    (void)merge_remote(st, &r, now); /* counted there */
}

static void start_resync(struct fed *f);

/* The worker's mark came through: the state holds all of the bucket. */
static void synced(struct fed *f)
{
    struct stats_fed *n = &f->st->stats.fed;
    n->resyncs++;
    log_write(&f->st->log, LOG_INFO, "federation %s: in step with the bucket (%llu objects)",
              f->st->cfg.federation, (unsigned long long)store_count(&f->st->store));
    if (n->publish_dropped > f->publish_dropped_seen) { /* some of ours never got out */
        f->publish_dropped_seen = n->publish_dropped;
        f->republish_at = 0;
    }
    if (!f->synced_once) {
        f->synced_once = true;
        f->ready(f->ready_ctx);
    }
}

static void on_wake(uv_async_t *h)
{
    struct fed *f = h->data;
    static const struct fed_item none = {0};
    struct fed_item batch[64];
    uint32_t taken = 0;
    bool more = true, resync = false;
    double now = state_clock(f->st, uv_hrtime());
    while (more && taken < FED_BATCH) {
        uint32_t n = 0;
        uv_mutex_lock(&f->lock);
        while (n < 64 && f->count > 0) {
            batch[n++] = f->inbox[f->head];
            f->inbox[f->head] = none;
            f->head = (f->head + 1) % FED_INBOX;
            f->count--;
        }
        more = f->count > 0;
        f->st->stats.fed.connected = f->connected;
        f->st->stats.fed.receive_dropped = f->receive_dropped;
        bool due = f->resync_due && !f->working && !f->work_failed && f->synced_once;
        f->resync_due = f->resync_due && !due;
        resync = resync || due; /* a later pass must not forget an earlier one's */
        uv_cond_signal(&f->room);
        uv_mutex_unlock(&f->lock);
        for (uint32_t i = 0; i < n; i++) {
            if (batch[i].msg == NULL && batch[i].entry == NULL)
                synced(f);
            else
                apply_item(f, &batch[i], now);
            item_free(&batch[i]);
        }
        taken += n;
    }
    merge_flush(f->st); /* our newer records again, after older ones that came in */
    if (more)
        uv_async_send(&f->wake); /* the rest next turn, after the tick and the sockets */
    if (resync)
        start_resync(f);
}

/* ---- Resync (the worker, on libuv's thread pool) ------------------------------------- */

/* Binds the federation's bucket, creating it if no daemon has yet. */
static natsStatus open_bucket(struct fed *f)
{
    const struct config *cfg = &f->st->cfg;
    natsStatus s = js_KeyValue(&f->kv, f->js, cfg->federation);
    if (s != NATS_NOT_FOUND)
        return s;
    kvConfig kc;
    kvConfig_Init(&kc);
    kc.Bucket = cfg->federation;
    kc.Description = "orientd federation: the newest record of every object";
    kc.History = 1;
    kc.MaxValueSize = FEDREC_MAX;
    kc.StorageType = js_FileStorage;
    kc.Replicas = (int)cfg->nats_replicas;
    /* Twice the objects' TTL: a live object is written more often than that, and a tombstone
     * outlives every record it supersedes. */
    kc.TTL = cfg->object_ttl_s > 0 ? (int64_t)(2e9 * cfg->object_ttl_s) : 0;
    s = js_CreateKeyValue(&f->kv, f->js, &kc);
    return s == NATS_OK ? s : js_KeyValue(&f->kv, f->js, cfg->federation); /* a race: bind */
}

/* The worker's connection: blocking, with nats.c's own threads, never on the loop. */
/* What both connections share: --nats's servers, --nats-creds, a name, the connect timeout and
 * reconnecting for ever, every 250 ms. *out is the caller's to destroy, even on failure. */
static natsStatus common_options(const struct fed *f, const char *name, natsOptions **out)
{
    natsStatus s = natsOptions_Create(out);
    natsOptions *o = *out;
    if (s == NATS_OK)
        s = natsOptions_SetServers(o, (const char **)f->servers, f->n_servers);
    if (s == NATS_OK && f->st->cfg.nats_creds[0] != '\0')
        s = natsOptions_SetUserCredentialsFromFiles(o, f->st->cfg.nats_creds, NULL);
    if (s == NATS_OK)
        s = natsOptions_SetName(o, name);
    if (s == NATS_OK)
        s = natsOptions_SetTimeout(o, FED_WAIT_MS);
    if (s == NATS_OK)
        s = natsOptions_SetMaxReconnect(o, -1);
    if (s == NATS_OK)
        s = natsOptions_SetReconnectWait(o, 250);
    return s;
}

static natsStatus open_worker_connection(struct fed *f)
{
    if (f->kv != NULL)
        return NATS_OK;
    natsStatus s = NATS_OK;
    if (f->kvnc == NULL) {
        natsOptions *o = NULL;
        s = common_options(f, "orientd resync", &o);
        if (s == NATS_OK)
            s = natsConnection_Connect(&f->kvnc, o);
        natsOptions_Destroy(o);
    }
    if (s == NATS_OK && f->js == NULL)
        s = natsConnection_JetStream(&f->js, f->kvnc, NULL);
    return s == NATS_OK ? open_bucket(f) : s;
}

/* Feeds every record of the bucket to the inbox, then the mark. */
static natsStatus read_bucket(struct fed *f)
{
    kvWatchOptions wo;
    kvWatchOptions_Init(&wo);
    wo.IgnoreDeletes = true; /* deletes are our tombstones, records like any other */
    kvWatcher *w = NULL;
    natsStatus s = kvStore_WatchAll(&w, f->kv, &wo);
    if (s != NATS_OK)
        return s;
    uv_mutex_lock(&f->lock);
    f->watcher = w;
    if (f->stopping)
        kvWatcher_Stop(w);
    uv_mutex_unlock(&f->lock);
    kvEntry *e = NULL;
    while ((s = kvWatcher_Next(&e, w, FED_WAIT_MS)) == NATS_OK && e != NULL)
        inbox_push(f, (struct fed_item){.entry = e}, true);
    uv_mutex_lock(&f->lock);
    f->watcher = NULL;
    uv_mutex_unlock(&f->lock);
    kvWatcher_Destroy(w);
    if (s == NATS_OK)
        inbox_push(f, (struct fed_item){0}, true);
    return s;
}

static void resync_work(uv_work_t *w)
{
    struct fed *f = w->data;
    /* Our subscription is in force first (the flush's PONG comes after the server took the SUB,
     * also the one nats.c sends again on reconnect), so nothing falls between the two. */
    natsStatus s = open_worker_connection(f);
    if (s == NATS_OK)
        s = natsConnection_FlushTimeout(f->nc, FED_WAIT_MS);
    if (s == NATS_OK)
        s = read_bucket(f);
    f->work_status = s;
}

static void finish_stop(struct fed *f);

static void resync_done(uv_work_t *w, int status)
{
    struct fed *f = w->data;
    f->working = false;
    if (f->stopping) {
        finish_stop(f);
        return;
    }
    if (status != 0 || f->work_status != NATS_OK) {
        log_write(&f->st->log, LOG_WARN,
                  "federation %s: reading the bucket failed (%s); again in 1 s",
                  f->st->cfg.federation,
                  status != 0 ? uv_strerror(status) : natsStatus_GetText(f->work_status));
        uv_mutex_lock(&f->lock);
        f->work_failed = true;
        f->resync_due = true;
        uv_mutex_unlock(&f->lock);
    }
}

static void start_resync(struct fed *f)
{
    if (f->working || f->stopping)
        return;
    f->work.data = f;
    f->working = uv_queue_work(f->loop, &f->work, resync_work, resync_done) == 0;
}

/* ---- Upkeep (1 Hz) ------------------------------------------------------------------- */

static void count_peers(struct fed *f, double now)
{
    uint64_t n = 0;
    for (size_t i = 0; i < FED_PEERS; i++)
        n += f->peers[i].origin != 0 && f->peers[i].seen >= now - FED_PEER_S;
    f->st->stats.fed.peers = n;
}

/* Publishes again, FED_REPUBLISH at a time, the objects whose newest update this daemon made.
 * The store's order may change between two slices; a record sent twice is harmless. */
static void republish(struct fed *f)
{
    struct store *s = &f->st->store;
    uint32_t end = f->republish_at + FED_REPUBLISH;
    for (; f->republish_at < store_count(s) && f->republish_at < end; f->republish_at++)
        (void)merge_republish(f->st, store_at(s, f->republish_at)); /* counted there */
    if (f->republish_at >= store_count(s))
        f->republish_at = UINT32_MAX;
}

static void on_timer(uv_timer_t *t)
{
    struct fed *f = t->data;
    count_peers(f, state_clock(f->st, uv_hrtime()));
    uv_mutex_lock(&f->lock);
    bool resync = f->resync_due && !f->working && f->synced_once;
    f->resync_due = f->resync_due && !resync;
    f->work_failed = false;
    f->st->stats.fed.connected = f->connected;
    uv_mutex_unlock(&f->lock);
    if (resync || (!f->synced_once && !f->working))
        start_resync(f);
    if (f->republish_at != UINT32_MAX && f->connected)
        republish(f);
}

/* ---- Publishing (the loop, from merge.h) --------------------------------------------- */

static void publish(void *ctx, const struct fedrec *r)
{
    struct fed *f = ctx;
    char subject[sizeof f->prefix + FEDREC_KEY_MAX + 1];
    memcpy(subject, f->prefix, f->prefix_len);
    fedrec_key_of(r->name, r->name_len, subject + f->prefix_len);
    size_t n = fedrec_encode(f->pub, sizeof f->pub, r);
    natsStatus s =
        n > 0 && f->nc != NULL ? natsConnection_Publish(f->nc, subject, f->pub, (int)n) : NATS_ERR;
    if (s == NATS_OK)
        f->st->stats.fed.published++;
    else
        f->st->stats.fed.publish_dropped++;
}

/* ---- Lifecycle ----------------------------------------------------------------------- */

/* --nats's comma-separated URLs into f->servers (one allocation, cut in place). */
static int split_servers(struct fed *f, const char *urls)
{
    f->urls = strdup(urls);
    if (f->urls == NULL)
        return -1;
    for (char *u = f->urls; u != NULL && f->n_servers < FED_SERVERS_MAX; f->n_servers++) {
        f->servers[f->n_servers] = u;
        u = strchr(u, ',');
        if (u != NULL)
            *u++ = '\0';
    }
    return 0;
}

static natsStatus live_options(struct fed *f, uv_loop_t *loop)
{
    natsStatus s = common_options(f, "orientd", &f->opts);
    natsOptions *o = f->opts;
    if (s == NATS_OK)
        s = natsOptions_SetNoEcho(o, true); /* our own records are applied already */
    if (s == NATS_OK)
        s = natsOptions_SetSendAsap(o, true); /* with an event loop nats.c never writes on the
                                                 caller's thread: this only asks the loop for a
                                                 write at once, not after its flusher's delay */
    if (s == NATS_OK)
        s = natsOptions_SetReconnectBufSize(o, (int)f->st->cfg.nats_buffer);
    if (s == NATS_OK)
        s = natsOptions_SetPingInterval(o, 2000); /* a dead server noticed within 6 s */
    if (s == NATS_OK)
        s = natsOptions_SetDisconnectedCB(o, on_disconnected, f);
    if (s == NATS_OK)
        s = natsOptions_SetReconnectedCB(o, on_reconnected, f);
    if (s == NATS_OK)
        s = natsOptions_SetErrorHandler(o, on_error, f);
    if (s == NATS_OK)
        s = natsOptions_SetEventLoop(o, loop, natsLibuv_Attach, natsLibuv_Read, natsLibuv_Write,
                                     natsLibuv_Detach);
    return s;
}

/* This daemon's id in the federation: random, so a restarted daemon is a new peer. */
static uint64_t new_origin(void)
{
    uint64_t id = 0;
    while (id == 0) {
        randombytes_buf(&id, sizeof id);
        id &= FEDREC_ORIGIN_LIMIT - 1;
    }
    return id;
}

/* The epoch time of daemon clock 0, in microseconds. */
static int64_t clock_base_us(const struct state *st)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    double now = state_clock(st, uv_hrtime());
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000 - (int64_t)(now * 1e6);
}

static int init_handles(struct fed *f, uv_loop_t *loop)
{
    f->inbox = calloc(FED_INBOX, sizeof *f->inbox);
    if (f->inbox == NULL || uv_mutex_init(&f->lock) != 0)
        return -1;
    if (uv_cond_init(&f->room) != 0) {
        uv_mutex_destroy(&f->lock);
        return -1;
    }
    f->locks_ready = true;
    uv_async_init(loop, &f->wake, on_wake);
    uv_timer_init(loop, &f->timer);
    f->wake.data = f->timer.data = f;
    f->handles_ready = true;
    return 0;
}

int fed_init(struct fed *f, uv_loop_t *loop, struct state *st)
{
    memset(f, 0, sizeof *f);
    f->st = st;
    f->loop = loop;
    f->republish_at = UINT32_MAX;
    const struct config *cfg = &st->cfg;
    f->prefix_len = (size_t)snprintf(f->prefix, sizeof f->prefix, "$KV.%s.", cfg->federation);
    if (init_handles(f, loop) != 0 || split_servers(f, cfg->nats) != 0) {
        log_write(&st->log, LOG_ERROR, "federation: out of memory");
        return -1;
    }
    if (cfg->nats_creds[0] != '\0' && access(cfg->nats_creds, R_OK) != 0) {
        log_write(&st->log, LOG_ERROR, "federation: --nats-creds %s: %s", cfg->nats_creds,
                  strerror(errno));
        return -1;
    }
    natsLibuv_Init();
    natsLibuv_SetThreadLocalLoop(loop);
    char subject[sizeof f->prefix + 1];
    snprintf(subject, sizeof subject, "%s>", f->prefix);
    natsStatus s = live_options(f, loop);
    if (s == NATS_OK)
        s = natsConnection_Connect(&f->nc, f->opts);
    if (s == NATS_OK)
        s = natsConnection_Subscribe(&f->sub, f->nc, subject, on_msg, f);
    if (s == NATS_OK)
        s = natsSubscription_SetPendingLimits(f->sub, -1, -1); /* the inbox bounds it */
    if (s != NATS_OK) {
        const char *why = nats_GetLastError(NULL);
        log_write(&st->log, LOG_ERROR, "federation: NATS at %s: %s", cfg->nats,
                  why != NULL && why[0] != '\0' ? why : natsStatus_GetText(s));
        return -1;
    }
    f->connected = true;
    uint64_t origin = new_origin();
    int rc = merge_init(&st->merge, origin, clock_base_us(st), publish, f);
    if (rc != 0) {
        log_write(&st->log, LOG_ERROR, "federation: %s", uv_strerror(rc));
        return -1;
    }
    log_write(&st->log, LOG_INFO, "federation %s through NATS at %s: this daemon is %llx",
              cfg->federation, cfg->nats, (unsigned long long)origin);
    return 0;
}

void fed_start(struct fed *f, fed_ready_fn ready, void *ctx)
{
    f->ready = ready;
    f->ready_ctx = ctx;
    uv_timer_start(&f->timer, on_timer, 1000, 1000);
    start_resync(f);
}

/* Closes the live side once no worker uses it. */
static void finish_stop(struct fed *f)
{
    uv_close((uv_handle_t *)&f->wake, NULL);
    uv_close((uv_handle_t *)&f->timer, NULL);
    natsSubscription_Destroy(f->sub);
    f->sub = NULL;
    natsConnection_Destroy(f->nc); /* the adapter closes its handles on this loop */
    f->nc = NULL;
    merge_close(&f->st->merge);
}

void fed_stop(struct fed *f)
{
    if (!f->handles_ready || f->stopping)
        return;
    uv_mutex_lock(&f->lock);
    f->stopping = true;
    if (f->watcher != NULL)
        kvWatcher_Stop(f->watcher);
    uv_cond_broadcast(&f->room);
    uv_mutex_unlock(&f->lock);
    if (!f->working)
        finish_stop(f);
}

void fed_close(struct fed *f)
{
    natsSubscription_Destroy(f->sub);
    natsConnection_Destroy(f->nc);
    kvStore_Destroy(f->kv);
    jsCtx_Destroy(f->js);
    natsConnection_Destroy(f->kvnc);
    natsOptions_Destroy(f->opts);
    nats_CloseAndWait(FED_WAIT_MS); /* nats.c's threads, which use f, are gone after this */
    if (f->inbox != NULL) {
        for (uint32_t i = 0; i < f->count; i++)
            item_free(&f->inbox[(f->head + i) % FED_INBOX]);
    }
    if (f->locks_ready) {
        uv_cond_destroy(&f->room);
        uv_mutex_destroy(&f->lock);
    }
    free(f->inbox);
    free(f->urls);
    memset(f, 0, sizeof *f);
}
