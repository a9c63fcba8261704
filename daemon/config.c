/* daemon/config.c: the flag table, getopt_long parsing, range checks and --help.
 *
 * One table drives parsing, range checking and the usage text, so a flag's default, range and
 * help can never disagree. */
#include "config.h"

#include "keyfile.h"
#include "numfmt.h"

#include <arpa/inet.h>
#include <sys/socket.h>
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum opt_kind {
    K_BIND,
    K_PORT,
    K_UINT,
    K_U32,
    K_DOUBLE,
    K_DELAY, /* a double, or "auto" (interp_delay_auto) */
    K_MODE,
    K_LEVEL,
    K_PATH,
    K_PERMS,
    K_BOOL,    /* no value on the command line; true or false in the file */
    K_HTTP,    /* --http-port: a port, 0 or "off", or "auto" (a free one) */
    K_ORIGINS, /* --http-origin: "*", or origins separated by commas */
    K_URLS,    /* --nats: nats:// URLs separated by commas, no credentials in them */
    K_NAME,    /* --federation: a NATS bucket name */
    K_CONFIG,  /* --config FILE: read before the other flags */
    K_HELP,
    K_VERSION
};

struct opt_spec {
    const char *name;
    int short_name; /* 0: long only */
    enum opt_kind kind;
    size_t offset; /* of the field in struct config */
    double min, max;
    const char *arg;  /* metavariable in --help */
    const char *help; /* one line */
};

#define OFF(f) offsetof(struct config, f)

/* Ranges: wide enough for every sane deployment, narrow enough that a typo (ms for s, an extra
 * zero) is caught at startup rather than as a daemon that silently misbehaves. */
static const struct opt_spec specs[] = {
    {"bind", 'b', K_BIND, OFF(bind), 0, 0, "ADDR", "IPv4 or IPv6 address (0.0.0.0 or :: for all)"},
    {"port", 'p', K_PORT, OFF(port), 0, 65535, "PORT", "UDP port; 0 picks a free one"},
    {"tick-hz", 0, K_UINT, OFF(tick_hz), 1, 1000, "HZ", "ticks per second (1..1000)"},
    {"mode", 0, K_MODE, OFF(mode), 0, 0, "MODE", "default smoothing: snap|follow|interp"},
    {"smoothing-ms", 0, K_DOUBLE, OFF(smoothing_ms), 0.001, 3600e3, "MS",
     "follow: tau of exp(-dt/tau)"},
    {"max-dps", 0, K_DOUBLE, OFF(max_dps), 0, 1e9, "DPS",
     "follow: angular speed cap, deg/s (0 = off)"},
    {"settle-rad", 0, K_DOUBLE, OFF(settle_rad), 0, QUAT_PI, "RAD",
     "follow: snap to the target within this angle"},
    {"max-mps", 0, K_DOUBLE, OFF(max_mps), 0, 1e9, "MPS",
     "follow: linear speed cap, m/s (0 = off)"},
    {"settle-m", 0, K_DOUBLE, OFF(settle_m), 0, 1e6, "M",
     "follow: snap to the target within this distance"},
    {"interp-delay-ms", 0, K_DELAY, OFF(interp_delay_ms), 0, 60e3, "MS|auto",
     "interp: render at now minus this delay, or adapt it"},
    {"interp-auto-k", 0, K_DOUBLE, OFF(interp_auto_k), 0, 100, "K",
     "interp auto: sample intervals of delay"},
    {"interp-auto-c", 0, K_DOUBLE, OFF(interp_auto_c), 0, 100, "C",
     "interp auto: spreads of arrival of delay"},
    {"interp-auto-margin-ms", 0, K_DOUBLE, OFF(interp_auto_margin_ms), 0, 60e3, "MS",
     "interp auto: added to the delay"},
    {"interp-auto-min-ms", 0, K_DOUBLE, OFF(interp_auto_min_ms), 0, 60e3, "MS",
     "interp auto: the shortest delay"},
    {"interp-auto-max-ms", 0, K_DOUBLE, OFF(interp_auto_max_ms), 0, 60e3, "MS",
     "interp auto: the longest delay"},
    {"max-extrapolate-ms", 0, K_DOUBLE, OFF(max_extrapolate_ms), 0, 60e3, "MS",
     "interp: extrapolate past the newest sample (0 = hold)"},
    {"max-objects", 0, K_U32, OFF(max_objects), 1, 16777216, "N", "most objects held"},
    {"object-ttl", 0, K_DOUBLE, OFF(object_ttl_s), 0, 31536000, "S",
     "remove objects idle this long (0 = never)"},
    {"sub-timeout", 0, K_DOUBLE, OFF(sub_timeout_s), 0.05, MSG_SUB_TIMEOUT_MAX_S, "S",
     "subscriptions expire unless renewed"},
    {"max-subscribers", 0, K_U32, OFF(max_subscribers), 1, 1048576, "N",
     "most subscribers at once"},
    {"keyframe-ms", 0, K_DOUBLE, OFF(keyframe_ms), 0, 3600e3, "MS",
     "full frame interval (0 = always full)"},
    {"rate-limit", 0, K_DOUBLE, OFF(rate_limit), 0, 1e8, "N",
     "datagrams/s per source, burst 1 s worth (0 = off)"},
    {"tap-rate", 0, K_DOUBLE, OFF(tap_rate), 0, 1e7, "N",
     "entries/s per tap, burst 1 s worth (0 = no limit)"},
    {"max-sources", 0, K_U32, OFF(max_sources), 16, 16777216, "N",
     "source addresses remembered (LRU)"},
    {"max-request", 0, K_U32, OFF(max_request), 256, MSG_DATAGRAM_MAX, "BYTES",
     "largest request datagram; larger is too_large"},
    {"payload-size", 0, K_U32, OFF(payload_size), MSG_PAYLOAD_MIN, MSG_DATAGRAM_MAX, "BYTES",
     "largest frame datagram (frames split)"},
    {"rcvbuf", 0, K_U32, OFF(rcvbuf), 0, 1073741824, "BYTES",
     "SO_RCVBUF to ask for (0 = system's)"},
    {"log-level", 0, K_LEVEL, OFF(log_level), 0, 0, "LEVEL", "error|warn|info|debug"},
    {"keys", 0, K_PATH, OFF(keys), 0, 0, "FILE", "authenticate clients with these keys"},
    {"anonymous", 0, K_PERMS, OFF(anonymous), 0, 0, "PERMS",
     "with --keys: what a request without a key may do"},
    {"state", 0, K_PATH, OFF(state), 0, 0, "FILE", "keep the objects in this file across restarts"},
    {"snapshot-ms", 0, K_DOUBLE, OFF(snapshot_ms), 10, 3600e3, "MS",
     "with --state: snapshot this often when something changed"},
    {"state-reset", 0, K_BOOL, OFF(state_reset), 0, 0, NULL,
     "with --state: move a bad file aside and start empty"},
    {"http-port", 0, K_HTTP, OFF(http_port), 0, 65535, "PORT|auto",
     "HTTP and WebSocket port on --bind (0 = off)"},
    {"http-root", 0, K_PATH, OFF(http_root), 0, 0, "DIR", "the viewer's files, served at /"},
    {"http-origin", 0, K_ORIGINS, OFF(http_origin), 0, 0, "ORIGINS",
     "browser origins allowed on /ws, or * (none = same host)"},
    {"max-ws", 0, K_U32, OFF(max_ws), 1, CONFIG_MAX_WS, "N", "most WebSocket connections at once"},
    {"ws-queue", 0, K_U32, OFF(ws_queue), 65536, 1073741824, "BYTES",
     "a connection's send queue: half full lags, full closes"},
    {"ws-idle", 0, K_DOUBLE, OFF(ws_idle_s), 1, 86400, "S",
     "close a WebSocket that sent nothing this long"},
    {"nats", 0, K_URLS, OFF(nats), 0, 0, "URL[,URL...]",
     "federate with other daemons through these NATS servers"},
    {"nats-creds", 0, K_PATH, OFF(nats_creds), 0, 0, "FILE",
     "with --nats: a NATS credentials file"},
    {"federation", 0, K_NAME, OFF(federation), 0, 0, "NAME",
     "with --nats: the federation (its subjects and bucket)"},
    {"nats-buffer", 0, K_U32, OFF(nats_buffer), 65536, 1073741824, "BYTES",
     "with --nats: publishes held while NATS is away"},
    {"nats-replicas", 0, K_U32, OFF(nats_replicas), 1, 5, "N",
     "with --nats: copies of the bucket in a NATS cluster"},
    {"config", 0, K_CONFIG, OFF(config_file), 0, 0, "FILE", "read settings from this file first"},
    {"help", 'h', K_HELP, 0, 0, 0, NULL, "print this help and exit"},
    {"version", 'V', K_VERSION, 0, 0, 0, NULL, "print the version and exit"},
};
#define N_SPECS (sizeof specs / sizeof specs[0])

size_t config_flag_count(void)
{
    return N_SPECS;
}

const char *config_flag_name(size_t i)
{
    return i < N_SPECS ? specs[i].name : NULL;
}

bool config_flag_has_default(size_t i)
{
    return i < N_SPECS && specs[i].kind != K_HELP && specs[i].kind != K_VERSION;
}

void config_defaults(struct config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    strcpy(cfg->bind, "127.0.0.1");
    cfg->port = MSG_DEFAULT_PORT;
    cfg->tick_hz = 60;
    cfg->mode = MSG_MODE_FOLLOW;
    cfg->smoothing_ms = 100;
    cfg->max_dps = 0;
    cfg->settle_rad = 1e-6;
    cfg->settle_m = 1e-6;
    cfg->interp_delay_ms = 100;
    cfg->interp_auto_k = 1;
    cfg->interp_auto_c = 1;
    cfg->interp_auto_margin_ms = 2;
    cfg->interp_auto_min_ms = 5;
    cfg->interp_auto_max_ms = 500;
    cfg->max_extrapolate_ms = 0;
    cfg->max_objects = 65536;
    cfg->object_ttl_s = 0;
    cfg->sub_timeout_s = 10;
    cfg->max_subscribers = 1024;
    cfg->keyframe_ms = 1000;
    cfg->rate_limit = 10000;
    cfg->tap_rate = 10000;
    cfg->max_sources = 65536;
    cfg->max_request = MSG_REQUEST_MAX_DEFAULT;
    cfg->payload_size = MSG_PAYLOAD_DEFAULT;
    cfg->rcvbuf = 4u << 20; /* 4 MiB: ~40,000 datagrams of 100 bytes of burst */
    cfg->log_level = LOG_INFO;
    cfg->snapshot_ms = 1000;
    snprintf(cfg->http_root, sizeof cfg->http_root, "%s", ORIENT_WEB_DIR);
    cfg->max_ws = 64;
    cfg->ws_queue = 8u << 20;
    cfg->ws_idle_s = 60;
    snprintf(cfg->federation, sizeof cfg->federation, "%s", "orient");
    cfg->nats_buffer = 8u << 20;
    cfg->nats_replicas = 1;
}

/* The value of spec s in d, as text (its default when d holds the defaults, so --help cannot
 * drift from them). */
static void format_value(const struct opt_spec *s, const struct config *d, char *buf, size_t cap)
{
    const char *base = (const char *)d;
    switch (s->kind) {
    case K_BIND:
        snprintf(buf, cap, "%s", d->bind);
        break;
    case K_PORT:
        snprintf(buf, cap, "%u", (unsigned)d->port);
        break;
    case K_HTTP:
        if (d->http_auto || d->http_port == 0)
            snprintf(buf, cap, "%s", d->http_auto ? "auto" : "off");
        else
            snprintf(buf, cap, "%u", (unsigned)d->http_port);
        break;
    case K_UINT:
        snprintf(buf, cap, "%u", *(const unsigned *)(const void *)(base + s->offset));
        break;
    case K_U32:
        snprintf(buf, cap, "%lu",
                 (unsigned long)*(const uint32_t *)(const void *)(base + s->offset));
        break;
    case K_DELAY:
    case K_DOUBLE: {
        char t[NUMFMT_MAX + 1];
        t[numfmt_double(t, *(const double *)(const void *)(base + s->offset))] = '\0';
        snprintf(buf, cap, "%s", s->kind == K_DELAY && d->interp_delay_auto ? "auto" : t);
        break;
    }
    case K_MODE:
        snprintf(buf, cap, "%s", msg_mode_name(d->mode));
        break;
    case K_LEVEL:
        snprintf(buf, cap, "%s", log_level_name(d->log_level));
        break;
    case K_PATH:
    case K_PERMS:
    case K_ORIGINS:
    case K_URLS:
    case K_NAME:
    case K_CONFIG: {
        const char *v = (const char *)d + s->offset;
        snprintf(buf, cap, "%s", v[0] ? v : "none");
        break;
    }
    case K_BOOL:
        snprintf(buf, cap, "%s",
                 *(const bool *)(const void *)((const char *)d + s->offset) ? "on" : "off");
        break;
    default:
        buf[0] = '\0';
    }
}

void config_usage(FILE *out)
{
    struct config d;
    config_defaults(&d);
    /* GNU's layout (Usage:, a paragraph, Options:), which help2man turns into the man page */
    fprintf(out, "Usage: orientd [OPTION]...\n\n"
                 "Holds named poses, smooths them on a fixed tick and broadcasts them to\n"
                 "subscribers over UDP (JSON datagrams; see docs/PROTOCOL.md).\n\n"
                 "Options:\n");
    for (size_t i = 0; i < N_SPECS; i++) {
        const struct opt_spec *s = &specs[i];
        char flag[64], def[64];
        if (s->short_name) {
            snprintf(flag, sizeof flag, "-%c, --%s%s%s", s->short_name, s->name, s->arg ? " " : "",
                     s->arg ? s->arg : "");
        } else {
            snprintf(flag, sizeof flag, "    --%s%s%s", s->name, s->arg ? " " : "",
                     s->arg ? s->arg : "");
        }
        format_value(s, &d, def, sizeof def);
        if (def[0]) {
            fprintf(out, "  %-30s %s (default %s)\n", flag, s->help, def);
        } else {
            fprintf(out, "  %-30s %s\n", flag, s->help);
        }
    }
    fprintf(out,
            "\nWithout --keys anyone who can send it a datagram may change and read everything:\n"
            "serve only a trusted network then. PERMS are read:GLOB, write:GLOB or admin,\n"
            "separated by spaces or commas (the flag may be repeated).\n"
            "A --config file holds the same settings, one per line: key = value, the key a\n"
            "flag's long name (smoothing-ms = 50); # begins a comment; the flags override it.\n"
            "SIGINT or SIGTERM stops it cleanly; SIGHUP reloads --config, the flags and --keys.\n"
            "Exit status: 0 ok, 1 runtime error, 2 usage error.\n");
}

bool config_flag_value(const struct config *cfg, size_t i, char *buf, size_t cap)
{
    if (!config_flag_has_default(i) || cap == 0)
        return false;
    format_value(&specs[i], cfg, buf, cap);
    return true;
}

bool config_flag_get(const struct config *cfg, size_t i, struct config_value *out)
{
    if (!config_flag_has_default(i))
        return false;
    const struct opt_spec *s = &specs[i];
    const char *field = (const char *)cfg + s->offset;
    struct config_value v = {.type = CONFIG_NUMBER};
    switch (s->kind) {
    case K_PORT:
        v.number = cfg->port;
        break;
    case K_HTTP:
        if (cfg->http_auto)
            v = (struct config_value){.type = CONFIG_TEXT, .text = "auto"};
        else
            v.number = cfg->http_port;
        break;
    case K_UINT:
        v.number = *(const unsigned *)(const void *)field;
        break;
    case K_U32:
        v.number = *(const uint32_t *)(const void *)field;
        break;
    case K_DOUBLE:
        v.number = *(const double *)(const void *)field;
        break;
    case K_DELAY:
        if (cfg->interp_delay_auto)
            v = (struct config_value){.type = CONFIG_TEXT, .text = "auto"};
        else
            v.number = *(const double *)(const void *)field;
        break;
    case K_BOOL:
        v = (struct config_value){.type = CONFIG_SWITCH, .on = *(const bool *)(const void *)field};
        break;
    case K_MODE:
        v = (struct config_value){.type = CONFIG_TEXT, .text = msg_mode_name(cfg->mode)};
        break;
    case K_LEVEL:
        v = (struct config_value){.type = CONFIG_TEXT, .text = log_level_name(cfg->log_level)};
        break;
    default: /* bind, paths, perms */
        v = (struct config_value){.type = CONFIG_TEXT, .text = field[0] ? field : NULL};
        break;
    }
    *out = v;
    return true;
}

static bool parse_double(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(v)) {
        return false;
    }
    *out = v;
    return true;
}

/* One line on err about a bad value: "orientd: [FILE:LINE: ]--flag value: why". */
__attribute__((format(printf, 5, 6))) static void
bad(FILE *err, const char *where, const struct opt_spec *s, const char *arg, const char *fmt, ...)
{
    va_list ap;
    fprintf(err, "orientd: %s%s--%s %s: ", where ? where : "", where ? ": " : "", s->name, arg);
    va_start(ap, fmt);
    vfprintf(err, fmt, ap);
    va_end(ap);
    fputc('\n', err);
}

/* --nats: URLs of one NATS cluster, comma-separated, each nats:// or tls:// with a host. No
 * credentials in them (the stats reply shows the settings): --nats-creds or NATS's own files. */
static bool parse_urls(const char *arg, char *dst, FILE *err, const char *where,
                       const struct opt_spec *s)
{
    size_t n = strlen(arg);
    bool ok = n > 0 && n <= CONFIG_PATH_MAX && strpbrk(arg, " \t@") == NULL && arg[n - 1] != ',';
    for (const char *u = arg; ok && *u != '\0'; u += strcspn(u, ","), u += *u == ',') {
        size_t len = strcspn(u, ",");
        size_t scheme = strncmp(u, "nats://", 7) == 0 ? 7 : strncmp(u, "tls://", 6) == 0 ? 6 : 0;
        ok = scheme > 0 && len > scheme;
    }
    if (!ok) {
        bad(err, where, s, arg,
            "nats://HOST:PORT or tls://HOST:PORT, separated by commas, at most " CONFIG_STR(
                CONFIG_PATH_MAX) " bytes, credentials only through --nats-creds");
        return false;
    }
    memcpy(dst, arg, n + 1);
    return true;
}

/* Parses and range-checks one value into cfg; false (with one line on err) if it is bad. where
 * is "FILE:LINE" for a value from --config, NULL for one from the command line. */
static bool apply(const struct opt_spec *s, const char *arg, struct config *cfg, FILE *err,
                  const char *where)
{
    char *base = (char *)cfg;
    double v;
    switch (s->kind) {
    case K_BIND: {
        unsigned char tmp[16];
        if (strlen(arg) > CONFIG_BIND_MAX ||
            (inet_pton(AF_INET, arg, tmp) != 1 && inet_pton(AF_INET6, arg, tmp) != 1)) {
            bad(err, where, s, arg, "not a numeric IPv4 or IPv6 address");
            return false;
        }
        memcpy(cfg->bind, arg, strlen(arg) + 1); /* fits: checked above */
        return true;
    }
    case K_MODE:
        if (!msg_mode_from_name(arg, strlen(arg), &cfg->mode)) {
            bad(err, where, s, arg, "expected snap, follow or interp");
            return false;
        }
        return true;
    case K_BOOL:
        if (strcmp(arg, "true") != 0 && strcmp(arg, "false") != 0) {
            bad(err, where, s, arg, "expected true or false");
            return false;
        }
        *(bool *)(void *)(base + s->offset) = arg[0] == 't';
        return true;
    case K_PATH:
    case K_CONFIG:
        if (strlen(arg) == 0 || strlen(arg) > CONFIG_PATH_MAX) {
            bad(err, where, s, arg, "a path of 1 to " CONFIG_STR(CONFIG_PATH_MAX) " bytes");
            return false;
        }
        memcpy(base + s->offset, arg, strlen(arg) + 1); /* fits: checked above */
        return true;
    case K_PERMS: {
        /* Repeated flags add up: "--anonymous read:x --anonymous read:y" is both. */
        struct keyfile_perms perms = {0};
        char why[KEYFILE_ERR_MAX];
        char *dst = base + s->offset;
        size_t have = strlen(dst);
        if (have + 1 + strlen(arg) > CONFIG_PERMS_MAX) {
            bad(err, where, s, arg, "too long");
            return false;
        }
        if (have > 0) {
            dst[have++] = ' ';
        }
        memcpy(dst + have, arg, strlen(arg) + 1); /* fits: checked above */
        if (!keyfile_parse_perms(dst, &perms, why, sizeof why)) {
            bad(err, where, s, arg, "%s", why);
            return false;
        }
        return true;
    }
    case K_LEVEL:
        if (!log_level_parse(arg, &cfg->log_level)) {
            bad(err, where, s, arg, "expected error, warn, info or debug");
            return false;
        }
        return true;
    case K_DELAY:
        cfg->interp_delay_auto = strcmp(arg, "auto") == 0;
        if (cfg->interp_delay_auto)
            return true;
        break;
    case K_HTTP:
        cfg->http_auto = strcmp(arg, "auto") == 0;
        if (cfg->http_auto || strcmp(arg, "off") == 0) {
            cfg->http_port = 0;
            return true;
        }
        break;
    case K_ORIGINS:
        if (strlen(arg) > CONFIG_PATH_MAX || strpbrk(arg, " \t") != NULL) {
            bad(err, where, s, arg,
                "origins (scheme://host[:port]) separated by commas, or *, at most " CONFIG_STR(
                    CONFIG_PATH_MAX) " bytes");
            return false;
        }
        memcpy(base + s->offset, arg, strlen(arg) + 1); /* fits: checked above */
        return true;
    case K_URLS:
        return parse_urls(arg, base + s->offset, err, where, s);
    case K_NAME:
        if (strlen(arg) == 0 || strlen(arg) > CONFIG_NAME_MAX ||
            arg[strspn(arg, "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")] !=
                '\0') {
            bad(err, where, s, arg,
                "1 to " CONFIG_STR(CONFIG_NAME_MAX) " of A-Z a-z 0-9 _ - (a NATS bucket name)");
            return false;
        }
        memcpy(base + s->offset, arg, strlen(arg) + 1); /* fits: checked above */
        return true;
    default:
        break;
    }
    bool integral = s->kind != K_DOUBLE && s->kind != K_DELAY;
    /* Ports and counts are decimal digits only: strtod would take "0x10" as 16 and "1e3". */
    if (integral && arg[strspn(arg, "0123456789")] != '\0') {
        bad(err, where, s, arg, "not a decimal integer");
        return false;
    }
    if (!parse_double(arg, &v)) {
        bad(err, where, s, arg, "not a number");
        return false;
    }
    if ((integral && v != floor(v)) || v < s->min || v > s->max) {
        bad(err, where, s, arg, "out of range (%s%g to %g)", integral ? "an integer, " : "", s->min,
            s->max);
        return false;
    }
    switch (s->kind) {
    case K_PORT:
        cfg->port = (uint16_t)v;
        break;
    case K_HTTP:
        cfg->http_port = (uint16_t)v;
        break;
    case K_UINT:
        *(unsigned *)(void *)(base + s->offset) = (unsigned)v;
        break;
    case K_U32:
        *(uint32_t *)(void *)(base + s->offset) = (uint32_t)v;
        break;
    default:
        *(double *)(void *)(base + s->offset) = v;
        break;
    }
    return true;
}

/* The long options of the table, and its short ones in getopt's form. */
static void getopt_tables(struct option *longopts, char *shortopts)
{
    size_t ns = 0;
    shortopts[ns++] = ':'; /* report a missing argument as ':' so the message can name it */
    for (size_t i = 0; i < N_SPECS; i++) {
        bool has_arg = specs[i].arg != NULL;
        longopts[i] = (struct option){specs[i].name, has_arg ? required_argument : no_argument,
                                      NULL, 256 + (int)i};
        if (specs[i].short_name) {
            shortopts[ns++] = (char)specs[i].short_name;
            if (has_arg) {
                shortopts[ns++] = ':';
            }
        }
    }
    shortopts[ns] = '\0';
    longopts[N_SPECS] = (struct option){NULL, 0, NULL, 0};
}

/* The flag getopt_long returned as c, or NULL. */
static const struct opt_spec *spec_of(int c)
{
    if (c >= 256 && c < 256 + (int)N_SPECS) {
        return &specs[c - 256];
    }
    for (size_t i = 0; i < N_SPECS; i++) {
        if (specs[i].short_name == c) {
            return &specs[i];
        }
    }
    return NULL;
}

/* The flag named key in a --config file (not help, version or config itself), or NULL. */
static const struct opt_spec *spec_named(const char *key)
{
    for (size_t i = 0; i < N_SPECS; i++) {
        enum opt_kind k = specs[i].kind;
        if (k != K_HELP && k != K_VERSION && k != K_CONFIG && strcmp(specs[i].name, key) == 0) {
            return &specs[i];
        }
    }
    return NULL;
}

/* Cuts a comment off: from a '#' at the start of the line or after a space or a tab (so that a
 * value may hold a '#' of its own, as in "a#b"). */
static void strip_comment(char *s)
{
    for (char *p = s; *p != '\0'; p++) {
        if (*p == '#' && (p == s || p[-1] == ' ' || p[-1] == '\t')) {
            *p = '\0';
            return;
        }
    }
}

static char *trim(char *s)
{
    while (*s == ' ' || *s == '\t') {
        s++;
    }
    size_t n = strlen(s);
    while (n > 0 && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\n' || s[n - 1] == '\r')) {
        s[--n] = '\0';
    }
    return s;
}

/* Reads the --config file at path into cfg; false after one line on err naming the file and the
 * line. */
static bool load_file(struct config *cfg, const char *path, FILE *err)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        fprintf(err, "orientd: --config %s: %s\n", path, strerror(errno));
        return false;
    }
    char line[CONFIG_LINE_MAX + 2], where[CONFIG_PATH_MAX + 16];
    bool ok = true;
    for (unsigned n = 1; ok && fgets(line, sizeof line, f) != NULL; n++) {
        snprintf(where, sizeof where, "%s:%u", path, n);
        size_t len = strlen(line);
        if (len > CONFIG_LINE_MAX && line[len - 1] != '\n') {
            fprintf(err, "orientd: %s: longer than " CONFIG_STR(CONFIG_LINE_MAX) " bytes\n", where);
            ok = false;
            break;
        }
        strip_comment(line);
        char *p = trim(line);
        if (*p == '\0') {
            continue;
        }
        char *eq = strchr(p, '=');
        if (eq == NULL) {
            fprintf(err, "orientd: %s: expected key = value\n", where);
            ok = false;
            break;
        }
        *eq = '\0';
        char *key = trim(p), *value = trim(eq + 1);
        const struct opt_spec *s = spec_named(key);
        if (s == NULL) {
            fprintf(err, "orientd: %s: unknown key \"%s\" (keys are the long flags)\n", where, key);
            ok = false;
        } else {
            ok = apply(s, value, cfg, err, where);
        }
    }
    if (ok && ferror(f)) {
        fprintf(err, "orientd: --config %s: %s\n", path, strerror(errno));
        ok = false;
    }
    fclose(f);
    return ok;
}

/* The first pass over argv: only --config, whose file is read before the other flags so that
 * they override it. Everything else waits for the second pass (and its errors). */
static bool read_config_flag(struct config *cfg, int argc, char **argv, const struct option *lo,
                             const char *so, FILE *err)
{
    opterr = 0;
    optind = 1;
    int c;
    while ((c = getopt_long(argc, argv, so, lo, NULL)) != -1) {
        const struct opt_spec *s = c == '?' || c == ':' ? NULL : spec_of(c);
        if (s != NULL && s->kind == K_CONFIG) {
            if (!apply(s, optarg, cfg, err, NULL) || !load_file(cfg, optarg, err)) {
                return false;
            }
        }
    }
    return true;
}

enum config_result config_parse(struct config *cfg, int argc, char **argv, FILE *out, FILE *err)
{
    struct option longopts[N_SPECS + 1];
    char shortopts[2 * N_SPECS + 2];
    getopt_tables(longopts, shortopts);
    config_defaults(cfg);
    if (!read_config_flag(cfg, argc, argv, longopts, shortopts, err)) {
        return CONFIG_USAGE;
    }
    opterr = 0;
    optind = 1;
    for (;;) {
        int c = getopt_long(argc, argv, shortopts, longopts, NULL);
        if (c == -1) {
            break;
        }
        if (c == '?' || c == ':') {
            const char *what = argv[optind - 1 < argc ? optind - 1 : argc - 1];
            fprintf(err, "orientd: %s: %s (try --help)\n", what,
                    c == ':' ? "needs a value" : "unknown option");
            return CONFIG_USAGE;
        }
        const struct opt_spec *s = spec_of(c);
        if (s == NULL) {
            return CONFIG_USAGE;
        }
        if (s->kind == K_HELP) {
            config_usage(out);
            return CONFIG_EXIT;
        }
        if (s->kind == K_VERSION) {
            fprintf(out, "orientd %s\n", ORIENT_VERSION);
            return CONFIG_EXIT;
        }
        if (s->kind == K_CONFIG) {
            continue; /* read in the first pass */
        }
        if (!apply(s, s->kind == K_BOOL ? "true" : optarg, cfg, err, NULL)) {
            return CONFIG_USAGE;
        }
    }
    if (optind < argc) {
        fprintf(err, "orientd: %s: unexpected argument (try --help)\n", argv[optind]);
        return CONFIG_USAGE;
    }
    if (cfg->interp_auto_min_ms > cfg->interp_auto_max_ms) {
        fprintf(err, "orientd: --interp-auto-min-ms %g is above --interp-auto-max-ms %g\n",
                cfg->interp_auto_min_ms, cfg->interp_auto_max_ms);
        return CONFIG_USAGE;
    }
    return CONFIG_RUN;
}
