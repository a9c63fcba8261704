/* daemon/config.h: orientd's configuration: every flag, its default and its range, from the
 * command line and from a --config file.
 *
 * config_parse is the only reader of argv and of the file. The file has the same settings as the
 * flags, one `key = value` a line with the flag's long name as key (`#` starts a comment line),
 * and the command line overrides it. Units are those of the flags (ms, s, Hz, bytes); the server
 * converts them where it needs to. Each flag's default is printed by --help. */
#ifndef ORIENTD_CONFIG_H
#define ORIENTD_CONFIG_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "log.h"
#include "msg.h"

/* --bind takes a numeric IPv4 or IPv6 address (no name lookup at startup: a daemon binding to a
 * name that resolves differently on each start is a surprise); 45 is INET6_ADDRSTRLEN - 1. */
#define CONFIG_BIND_MAX 45
/* Paths given to flags (--keys, --state, --config): longer ones are refused at startup. */
#define CONFIG_PATH_MAX 1024
/* A lines of a --config file is at most this long. */
#define CONFIG_LINE_MAX 4096
/* A limit as a string literal, for messages. */
#define CONFIG_STR(x)  CONFIG_STR_(x)
#define CONFIG_STR_(x) #x
/* --max-ws at most: a connection's number fits 16 bits of its address (ws.h). */
#define CONFIG_MAX_WS 65535
/* Where --http-root points by default: the installed viewer (CMake sets it). */
#ifndef ORIENT_WEB_DIR
#define ORIENT_WEB_DIR "/usr/share/orientd/web"
#endif
/* --federation: a NATS bucket name, at most this long. */
#define CONFIG_NAME_MAX 64
/* --anonymous: its permissions, space-separated as given (16 of 128-byte globs at most). */
#define CONFIG_PERMS_MAX 2400

struct config {
    char bind[CONFIG_BIND_MAX + 1]; /* --bind, default 127.0.0.1: safe by default */
    uint16_t port;                  /* --port, default 47800; 0 picks a free port */
    unsigned tick_hz;               /* --tick-hz, 1..1000, default 60 */
    enum msg_mode mode;             /* --mode, default follow (never MSG_MODE_DEFAULT) */
    double smoothing_ms;            /* --smoothing-ms: follow's time constant tau, default 100 */
    double max_dps;                 /* --max-dps: angular speed cap in degrees/s, 0 = off */
    double settle_rad;              /* --settle-rad, default 1e-6 */
    double max_mps;                 /* --max-mps: linear speed cap in m/s, 0 = off */
    double settle_m;                /* --settle-m, default 1e-6 */
    double interp_delay_ms;         /* --interp-delay-ms, default 100 (unused when auto) */
    bool interp_delay_auto;         /* --interp-delay-ms auto: the adaptive delay (delay.h) */
    double interp_auto_k;           /* --interp-auto-k, default 1 */
    double interp_auto_c;           /* --interp-auto-c, default 1 */
    double interp_auto_margin_ms;   /* --interp-auto-margin-ms, default 2 */
    double interp_auto_min_ms;      /* --interp-auto-min-ms, default 5 */
    double interp_auto_max_ms;      /* --interp-auto-max-ms, default 500 */
    double max_extrapolate_ms;      /* --max-extrapolate-ms, default 0 (hold) */
    uint32_t max_objects;           /* --max-objects, default 65536 */
    double object_ttl_s;            /* --object-ttl, seconds, default 0 = never */
    double sub_timeout_s;           /* --sub-timeout, seconds, default 10 */
    uint32_t max_subscribers;       /* --max-subscribers, default 1024 */
    double keyframe_ms;             /* --keyframe-ms, default 1000; 0 = every frame full */
    double rate_limit;              /* --rate-limit, datagrams/s per source, 0 = off */
    double tap_rate;                /* --tap-rate, entries/s per tap, 0 = off */
    uint32_t max_sources;           /* --max-sources: source addresses remembered, LRU */
    uint32_t max_request;           /* --max-request: bytes, default 65507 */
    uint32_t payload_size;          /* --payload-size: frame part bytes, default 1200 */
    uint32_t rcvbuf;                /* --rcvbuf: SO_RCVBUF asked for, 0 = the system's */
    enum log_level log_level;       /* --log-level, default info */
    char keys[CONFIG_PATH_MAX + 1]; /* --keys: the key file; "" = no authentication */
    char anonymous[CONFIG_PERMS_MAX + 1];  /* --anonymous: what a request without a key may do */
    char state[CONFIG_PATH_MAX + 1];       /* --state: the state file; "" = nothing kept */
    double snapshot_ms;                    /* --snapshot-ms, default 1000 */
    bool state_reset;                      /* --state-reset: a bad state file is moved aside */
    uint16_t http_port;                    /* --http-port: 0 = off (unless http_auto) */
    bool http_auto;                        /* --http-port auto: a free port, printed at start */
    char http_root[CONFIG_PATH_MAX + 1];   /* --http-root: the viewer's files */
    char http_origin[CONFIG_PATH_MAX + 1]; /* --http-origin: "" = same host, "*" = any */
    uint32_t max_ws;                       /* --max-ws, default 64 */
    uint32_t ws_queue;                     /* --ws-queue: bytes per connection, default 8 MiB */
    double ws_idle_s;                      /* --ws-idle: seconds, default 60 */
    char nats[CONFIG_PATH_MAX + 1];        /* --nats: NATS server URLs; "" = not federated */
    char nats_creds[CONFIG_PATH_MAX + 1];  /* --nats-creds: a credentials file; "" = none */
    char federation[CONFIG_NAME_MAX + 1];  /* --federation, default "orient" */
    uint32_t nats_buffer;                  /* --nats-buffer: bytes, default 8 MiB */
    uint32_t nats_replicas;                /* --nats-replicas: the bucket's, default 1 */
    char config_file[CONFIG_PATH_MAX + 1]; /* --config: the file read before the flags */
};

/* What main should do after config_parse. */
enum config_result {
    CONFIG_RUN = 0,  /* start the daemon with the parsed configuration */
    CONFIG_EXIT = 1, /* --help or --version was printed: exit 0 */
    CONFIG_USAGE = 2 /* a bad flag or value: one line went to err; exit 2 */
};

/* Fills cfg with every default. */
void config_defaults(struct config *cfg);

/* Parses argv into cfg (starting from the defaults, then the --config file if one is named,
 * then the flags). --help and --version print to out; a bad flag or an out-of-range value prints
 * one line naming it (and the file and line, for the file) to err. Uses getopt_long, so it resets
 * optind first and may be called more than once (tests; SIGHUP rereads the file this way). */
enum config_result config_parse(struct config *cfg, int argc, char **argv, FILE *out, FILE *err);

/* Prints the usage text with every flag's default. */
void config_usage(FILE *out);

/* The flag table, for tests and documentation that must name every flag: the number of flags,
 * and flag i's long name without dashes ("tick-hz"; NULL past the end) and whether it has a
 * default printed by --help (every flag but help and version). */
size_t config_flag_count(void);
const char *config_flag_name(size_t i);
bool config_flag_has_default(size_t i);
/* Flag i's value in cfg as text, as --help prints defaults ("100", "0.25" read back exactly,
 * "follow", "none" for an empty path, "on"/"off"), into buf (cap bytes, cut to fit). False for
 * help and version. For SIGHUP's comparison of the old and the new. */
bool config_flag_value(const struct config *cfg, size_t i, char *buf, size_t cap);

/* Flag i's value in cfg, typed, for the stats reply's settings. text is borrowed from cfg (or a
 * static name such as "follow") and NULL for an empty path. */
enum config_type { CONFIG_NUMBER, CONFIG_TEXT, CONFIG_SWITCH };
struct config_value {
    enum config_type type;
    double number;    /* CONFIG_NUMBER: exact (every integer flag fits a double) */
    const char *text; /* CONFIG_TEXT */
    bool on;          /* CONFIG_SWITCH */
};
/* False (out untouched) for help and version, and past the end. */
bool config_flag_get(const struct config *cfg, size_t i, struct config_value *out);

#endif /* ORIENTD_CONFIG_H */
