/* daemon/stats.c: histogram arithmetic and the stats reply's layout (see stats.h). */
#include "stats.h"

#include <string.h>

void stats_init(struct stats *st)
{
    memset(st, 0, sizeof *st);
}

static unsigned bucket_of(uint64_t v)
{
    if (v < (1u << STATS_HIST_LINEAR_BITS)) {
        return (unsigned)v;
    }
    unsigned msb = 63u - (unsigned)__builtin_clzll(v); /* >= STATS_HIST_LINEAR_BITS */
    if (msb >= STATS_HIST_MAX_BITS) {
        return STATS_HIST_BUCKETS - 1;
    }
    unsigned sub = (unsigned)(v >> (msb - STATS_HIST_SUB_BITS)) & ((1u << STATS_HIST_SUB_BITS) - 1);
    return (1u << STATS_HIST_LINEAR_BITS) +
           ((msb - STATS_HIST_LINEAR_BITS) << STATS_HIST_SUB_BITS) + sub;
}

/* The largest value that falls in bucket b. */
static uint64_t bucket_upper(unsigned b)
{
    if (b < (1u << STATS_HIST_LINEAR_BITS)) {
        return b;
    }
    unsigned rel = b - (1u << STATS_HIST_LINEAR_BITS);
    unsigned msb = STATS_HIST_LINEAR_BITS + (rel >> STATS_HIST_SUB_BITS);
    uint64_t sub = rel & ((1u << STATS_HIST_SUB_BITS) - 1);
    uint64_t step = (uint64_t)1 << (msb - STATS_HIST_SUB_BITS);
    return ((uint64_t)1 << msb) + (sub + 1) * step - 1;
}

void stats_hist_record(struct stats_hist *h, uint64_t value)
{
    h->buckets[bucket_of(value)]++;
    h->count++;
    if (value > h->max) {
        h->max = value;
    }
}

void stats_record_tick(struct stats *st, uint64_t now_ns, uint64_t us)
{
    struct stats_window *w = &st->tick_us_recent;
    if (w->started_ns == 0) {
        w->started_ns = now_ns;
    } else if (now_ns - w->started_ns >= (uint64_t)STATS_WINDOW_S * 1000000000u) {
        w->current ^= 1u;
        memset(&w->hist[w->current], 0, sizeof w->hist[w->current]);
        w->started_ns = now_ns;
        w->complete = true;
    }
    stats_hist_record(&w->hist[w->current], us);
    stats_hist_record(&st->tick_us, us);
}

const struct stats_hist *stats_window_hist(const struct stats_window *w)
{
    return &w->hist[w->complete ? w->current ^ 1u : w->current];
}

uint64_t stats_hist_quantile(const struct stats_hist *h, double p)
{
    if (h->count == 0) {
        return 0;
    }
    if (p < 0) {
        p = 0;
    }
    /* rank of the p-quantile, 1-based: the smallest value with at least p of the samples at or
     * below it */
    uint64_t rank = (uint64_t)(p * (double)h->count);
    if ((double)rank < p * (double)h->count || rank == 0) {
        rank++;
    }
    if (rank > h->count) {
        rank = h->count;
    }
    uint64_t seen = 0;
    for (unsigned b = 0; b < STATS_HIST_BUCKETS; b++) {
        seen += h->buckets[b];
        if (seen >= rank) {
            if (b == STATS_HIST_BUCKETS - 1) {
                return h->max; /* the overflow bucket has no upper edge */
            }
            uint64_t up = bucket_upper(b);
            return up < h->max ? up : h->max;
        }
    }
    return h->max;
}

#define U64(k, val)  ((struct msg_stat){.key = (k), .kind = MSG_STAT_U64, .v.u = (val)})
#define F64(k, val)  ((struct msg_stat){.key = (k), .kind = MSG_STAT_F64, .v.d = (val)})
#define STR(k, val)  ((struct msg_stat){.key = (k), .kind = MSG_STAT_STR, .v.s = (val)})
#define BOOL(k, val) ((struct msg_stat){.key = (k), .kind = MSG_STAT_BOOL, .v.b = (val)})
#define BEGIN(k)     ((struct msg_stat){.key = (k), .kind = MSG_STAT_BEGIN})
#define END()        ((struct msg_stat){.key = NULL, .kind = MSG_STAT_END})

/* "settings":{"bind":"127.0.0.1","port":7777,..}: every flag but help and version, as the
 * daemon uses it now. Returns the entries written (at most STATS_SETTINGS_MAX). */
static size_t settings(const struct config *cfg, struct msg_stat *s)
{
    size_t n = 0;
    s[n++] = BEGIN("settings");
    for (size_t i = 0; i < config_flag_count() && n < STATS_SETTINGS_MAX - 1; i++) {
        struct config_value v;
        if (!config_flag_get(cfg, i, &v))
            continue;
        const char *key = config_flag_name(i);
        if (v.type == CONFIG_NUMBER)
            s[n++] = F64(key, v.number);
        else if (v.type == CONFIG_SWITCH)
            s[n++] = BOOL(key, v.on);
        else
            s[n++] = STR(key, v.text);
    }
    s[n++] = END();
    return n;
}

/* "federation":{"connected":true,"peers":2,...}: the fields of struct stats_fed. Returns the
 * entries written into s. */
static size_t federation(const struct stats_fed *f, struct msg_stat *s)
{
    size_t n = 0;
    s[n++] = BEGIN("federation");
    s[n++] = BOOL("connected", f->connected);
    s[n++] = U64("peers", f->peers);
    s[n++] = F64("lag_ms", f->lag_ms);
    s[n++] = F64("lag_max_ms", f->lag_max_ms);
    s[n++] = U64("published", f->published);
    s[n++] = U64("publish_dropped", f->publish_dropped);
    s[n++] = U64("received", f->received);
    s[n++] = U64("receive_dropped", f->receive_dropped);
    s[n++] = U64("bad", f->bad);
    s[n++] = U64("applied", f->applied);
    s[n++] = U64("older", f->older);
    s[n++] = U64("refused", f->refused);
    s[n++] = U64("gaps", f->gaps);
    s[n++] = U64("resyncs", f->resyncs);
    s[n++] = U64("resync_records", f->resync_records);
    s[n++] = U64("republished", f->republished);
    s[n++] = END();
    return n;
}

/* "interp_delay_ms":{"objects":N,"le5":..,"le10":..,...,"le320":..,"more":..}: the interp objects
 * the last tick stepped, by their delay. Returns the entries written into s. */
static size_t interp_delays(const struct smooth_delays *d, struct msg_stat *s)
{
    static const char *const keys[SMOOTH_DELAY_BUCKETS] = {"le5",  "le10",  "le20",  "le40",
                                                           "le80", "le160", "le320", "more"};
    uint64_t total = 0;
    size_t n = 0;
    for (int i = 0; i < SMOOTH_DELAY_BUCKETS; i++)
        total += d->count[i];
    s[n++] = BEGIN("interp_delay_ms");
    s[n++] = U64("objects", total);
    for (int i = 0; i < SMOOTH_DELAY_BUCKETS; i++)
        s[n++] = U64(keys[i], d->count[i]);
    s[n++] = END();
    return n;
}

size_t stats_encode(const struct stats *st, const struct stats_gauges *g, char *buf, size_t cap,
                    const struct msg_id *id)
{
    struct msg_stat s[128 + SMOOTH_DELAY_BUCKETS + 3 + MSG_OP_COUNT + MSG_ERR_COUNT +
                      5 * STATS_KEYS_MAX + STATS_SETTINGS_MAX];
    size_t n = 0;
    if (g->version != NULL)
        s[n++] = STR("version", g->version);
    s[n++] = F64("uptime", g->uptime_s);
    s[n++] = U64("datagrams_in", st->datagrams_in);
    s[n++] = U64("bytes_in", st->bytes_in);
    s[n++] = U64("datagrams_out", st->datagrams_out);
    s[n++] = U64("bytes_out", st->bytes_out);
    s[n++] = BEGIN("requests");
    for (int op = 1; op < MSG_OP_COUNT; op++) {
        s[n++] = U64(msg_op_name((enum msg_op)op), st->requests[op]);
    }
    s[n++] = END();
    s[n++] = BEGIN("updates");
    s[n++] = U64("set", st->updates_set);
    s[n++] = U64("rotate", st->updates_rotate);
    s[n++] = U64("delete", st->deletes);
    s[n++] = U64("expired", st->expired);
    s[n++] = U64("batch_items", st->batch_items);
    s[n++] = U64("reparents", st->reparents);
    s[n++] = END();
    s[n++] = BEGIN("rejected");
    for (int c = 1; c < MSG_ERR_COUNT; c++) {
        s[n++] = U64(msg_err_name((enum msg_err)c), st->rejected[c]);
    }
    s[n++] = END();
    s[n++] = U64("stale", st->stale);
    s[n++] = U64("interp_dropped", st->interp_dropped);
    s[n++] = U64("late_samples", st->late_samples);
    n += interp_delays(&g->interp_delays, &s[n]);
    s[n++] = U64("seq_resyncs", st->seq_resyncs);
    s[n++] = U64("t_refused", st->t_refused);
    s[n++] = U64("rate_limited", st->rate_limited);
    s[n++] = U64("send_drops", st->send_drops);
    s[n++] = U64("challenges", st->challenges);
    s[n++] = U64("suppressed", st->suppressed);
    s[n++] = U64("objects", g->objects);
    s[n++] = U64("moving", g->moving);
    s[n++] = U64("subscribers", g->subscribers);
    s[n++] = U64("groups", g->groups);
    s[n++] = U64("sources", g->sources);
    s[n++] = U64("sub_expired", st->sub_expired);
    s[n++] = U64("taps", g->taps);
    s[n++] = U64("tap_entries", g->tap_entries);
    s[n++] = U64("tap_dropped", g->tap_dropped);
    s[n++] = U64("frames", st->frames);
    s[n++] = U64("frame_datagrams", st->frame_datagrams);
    s[n++] = U64("frames_deferred", st->frames_deferred);
    s[n++] = U64("ticks", st->ticks);
    s[n++] = U64("overruns", st->overruns);
    s[n++] = BEGIN("tick_us");
    s[n++] = U64("p50", stats_hist_quantile(&st->tick_us, 0.50));
    s[n++] = U64("p99", stats_hist_quantile(&st->tick_us, 0.99));
    s[n++] = U64("max", st->tick_us.max);
    s[n++] = END();
    const struct stats_hist *recent = stats_window_hist(&st->tick_us_recent);
    s[n++] = BEGIN("tick_us_recent");
    s[n++] = U64("p50", stats_hist_quantile(recent, 0.50));
    s[n++] = U64("p99", stats_hist_quantile(recent, 0.99));
    s[n++] = U64("max", recent->max);
    s[n++] = U64("ticks", recent->count);
    s[n++] = END();
    s[n++] = U64("rcvbuf", g->rcvbuf);
    if (g->state) {
        s[n++] = BEGIN("state");
        s[n++] = U64("snapshots", st->snapshots);
        s[n++] = U64("errors", st->snapshot_errors);
        s[n++] = U64("bytes", st->snapshot_bytes);
        s[n++] = F64("build_ms", st->snapshot_build_ms);
        s[n++] = F64("write_ms", st->snapshot_write_ms);
        s[n++] = U64("loaded", st->state_loaded);
        s[n++] = END();
    }
    if (g->ws) {
        s[n++] = BEGIN("ws");
        s[n++] = U64("open", st->ws.open);
        s[n++] = U64("accepted", st->ws.accepted);
        s[n++] = U64("refused", st->ws.refused);
        s[n++] = U64("messages_in", st->ws.messages_in);
        s[n++] = U64("bytes_in", st->ws.bytes_in);
        s[n++] = U64("messages_out", st->ws.messages_out);
        s[n++] = U64("bytes_out", st->ws.bytes_out);
        s[n++] = U64("slow", st->ws.slow);
        s[n++] = U64("idle", st->ws.idle);
        s[n++] = U64("bad", st->ws.bad);
        s[n++] = END();
    }
    if (g->fed) {
        n += federation(&st->fed, &s[n]);
    }
    if (g->auth) {
        s[n++] = U64("keys_total", g->keys_total);
        s[n++] = BEGIN("keys");
        for (size_t i = 0; i < g->n_keys; i++) {
            s[n++] = BEGIN(g->keys[i].name);
            s[n++] = U64("updates", g->keys[i].updates);
            s[n++] = U64("rejects", g->keys[i].rejects);
            s[n++] = F64("last_seen", g->keys[i].last_seen);
            s[n++] = END();
        }
        s[n++] = END();
    }
    if (g->cfg != NULL)
        n += settings(g->cfg, s + n);
    return msg_encode_stats(buf, cap, s, n, id);
}
