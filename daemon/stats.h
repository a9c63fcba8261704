/* daemon/stats.h: the daemon's counters and the tick-duration histogram behind the stats reply.
 *
 * Plain counters bumped on the hot paths (no allocation, no locking: one thread) and a fixed
 * log-linear histogram of tick durations in microseconds, so p50/p99 cost O(1) to record and a
 * bounded walk to read. Gauges (objects, subscribers, ...) are not stored twice: the server
 * passes their current values when it encodes the reply. */
#ifndef ORIENTD_STATS_H
#define ORIENTD_STATS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "config.h"
#include "msg.h"
#include "smooth.h"

/* Histogram layout: values below 2^STATS_HIST_LINEAR_BITS us get a bucket each; above, every
 * power of two is split into 2^STATS_HIST_SUB_BITS buckets (relative error under 1/16, 6%),
 * up to 2^STATS_HIST_MAX_BITS us (about 67 s); larger values land in the last bucket. */
#define STATS_HIST_LINEAR_BITS 6
#define STATS_HIST_SUB_BITS    4
#define STATS_HIST_MAX_BITS    26
#define STATS_HIST_BUCKETS                                                                         \
    ((1u << STATS_HIST_LINEAR_BITS) +                                                              \
     ((STATS_HIST_MAX_BITS - STATS_HIST_LINEAR_BITS) << STATS_HIST_SUB_BITS))

struct stats_hist {
    uint64_t count;
    uint64_t max;
    uint64_t buckets[STATS_HIST_BUCKETS];
};

/* Tick durations over the last complete window of STATS_WINDOW_S seconds, beside the cumulative
 * histogram: after hours of uptime the cumulative p99 barely moves, so a soak compares its tick
 * p99 now with its start through this one. Two histograms alternate; rotating clears one. */
#define STATS_WINDOW_S 10
struct stats_window {
    struct stats_hist hist[2];
    unsigned current;    /* the index being filled; the other is the last complete window */
    uint64_t started_ns; /* when the current one began (uv_hrtime clock) */
    bool complete;       /* whether a whole window has been filled since start */
};

/* The WebSocket transport (ws.h): connections open now, opened, and refused at open (origin,
 * --max-ws), messages and bytes each way, and connections closed as too slow, idle, or for a
 * bad message. */
struct stats_ws {
    uint64_t open, accepted, refused;
    uint64_t messages_in, bytes_in, messages_out, bytes_out;
    uint64_t slow, idle, bad;
};

/* The federation (fed.h, merge.h). Gauges: whether NATS is connected, the daemons heard from in
 * the last FED_PEER_S seconds, the lag of the last remote record and the most since start (its
 * federation time to its arrival, ms). Counters: records published, and dropped because NATS
 * would not take them (away past --nats-buffer); received (live and from the bucket), dropped
 * on arrival (the inbox full), undecodable; applied, older than what the object had (the
 * conflict rule), refused by the state; gaps in a peer's sequence; resyncs from the bucket and
 * the records they read; own objects republished after drops. */
struct stats_fed {
    bool connected;
    uint64_t peers;
    double lag_ms, lag_max_ms;
    uint64_t published, publish_dropped;
    uint64_t received, receive_dropped, bad;
    uint64_t applied, older, refused, gaps;
    uint64_t resyncs, resync_records, republished;
};

struct stats {
    uint64_t datagrams_in, bytes_in;
    uint64_t datagrams_out, bytes_out;
    uint64_t requests[MSG_OP_COUNT]; /* valid requests by op (index MSG_OP_*) */
    uint64_t updates_set, updates_rotate, deletes, expired;
    uint64_t batch_items;             /* items of batches, applied or not */
    uint64_t reparents;               /* changes of parent (set/rotate with "parent") */
    uint64_t rejected[MSG_ERR_COUNT]; /* rejections by code (index MSG_ERR_*) */
    uint64_t stale;                   /* updates dropped as stale by seq (also in rejected) */
    uint64_t interp_dropped;          /* interp samples dropped by time (also rejected stale) */
    uint64_t late_samples;            /* interp samples applied although their seq was older */
    uint64_t seq_resyncs;             /* updates accepted as a sender's new counter (store.h) */
    uint64_t t_refused;               /* sender times refused by the clock window (source.h) */
    uint64_t rate_limited;            /* datagrams dropped by the token bucket */
    uint64_t send_drops;              /* datagrams the socket would not take without blocking */
    uint64_t challenges;              /* challenges sent */
    uint64_t suppressed;              /* replies not sent: even a challenge exceeded 3x */
    uint64_t frames,
        frame_datagrams;      /* frames encoded (one per group per frame tick), parts sent */
    uint64_t frames_deferred; /* frames a lagging subscriber was not sent (tick.h) */
    struct stats_ws ws;
    struct stats_fed fed;
    uint64_t ticks, overruns; /* overruns: ticks that started more than half a period late or
                                 ran longer than a period (ticker.h); the schedule restarts */
    uint64_t sub_expired;     /* subscriptions that timed out */
    /* --state (persist.h): snapshots written, failures, the last one's size and durations, and
     * the objects loaded at start */
    uint64_t snapshots, snapshot_errors, snapshot_bytes, state_loaded;
    double snapshot_build_ms, snapshot_write_ms;
    struct stats_hist tick_us; /* tick durations, microseconds, since start */
    struct stats_window tick_us_recent;
};

/* Keys listed in the stats reply: the first of the key file, so that the reply stays a
 * datagram (about 70 bytes each); "keys_total" says how many there are. */
#define STATS_KEYS_MAX 64
/* Entries the settings object may take: its BEGIN and END and one per flag (a test checks the
 * flag table fits). */
#define STATS_SETTINGS_MAX 64

/* What the stats reply says of one key (keyring.h). */
struct stats_key {
    const char *name;
    uint64_t updates, rejects;
    double last_seen; /* daemon clock; -1 never */
};

/* Current values the server reads at reply time. */
struct stats_gauges {
    uint64_t objects, moving, subscribers, groups, sources;
    uint64_t taps, tap_entries, tap_dropped; /* live taps; entries sent, and lost to the rate */
    double uptime_s;
    uint32_t rcvbuf; /* the SO_RCVBUF the kernel gave us, bytes */
    bool auth;       /* --keys is on: the keys are listed */
    bool state;      /* --state is on: its counters are listed */
    bool ws;         /* --http-port is on: the WebSocket counters are listed */
    bool fed;        /* --nats is on: the federation is listed */
    const struct stats_key *keys;
    size_t n_keys, keys_total;
    const char *version;      /* the daemon's, e.g. "0.1.0" */
    const struct config *cfg; /* the effective settings (after SIGHUP); NULL: not listed */
    struct smooth_delays interp_delays; /* the last tick's interp objects by delay */
};

/* Zeroes every counter. */
void stats_init(struct stats *st);

/* Records one value in the histogram: O(1), no allocation. */
void stats_hist_record(struct stats_hist *h, uint64_t value);
/* Records one tick of us microseconds that ended at now_ns (uv_hrtime) in the cumulative and
 * the windowed histogram, rotating the window every STATS_WINDOW_S seconds. */
void stats_record_tick(struct stats *st, uint64_t now_ns, uint64_t us);
/* The last complete window, or the one being filled while none is complete yet. */
const struct stats_hist *stats_window_hist(const struct stats_window *w);
/* The value at quantile p in [0, 1] (the upper edge of its bucket, never above the maximum);
 * 0 for an empty histogram. */
uint64_t stats_hist_quantile(const struct stats_hist *h, double p);

/* Encodes the stats reply: the version, counters, the gauges, tick p50/p99/max in us since
 * start and over the recent window (tick_us_recent, with its tick count), and the settings by
 * flag name. Returns the bytes written, or 0 if it does not fit cap (msg_encode_stats). */
size_t stats_encode(const struct stats *st, const struct stats_gauges *g, char *buf, size_t cap,
                    const struct msg_id *id);

#endif /* ORIENTD_STATS_H */
