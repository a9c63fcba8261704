/* client/cli.h: orientctl's command line: global options, the command table, per-command
 * options, usage and help text, and the exit statuses every command returns.
 *
 * cli_parse turns argv into a struct cli_args, checking every number, Euler order and argument
 * count before anything is sent; cli_run dispatches to the command. Options take a fixed number
 * of values, so negative numbers ("--quat 1 -0.5 0 0") are values, never options. Global
 * options may stand before or after the command. */
#ifndef ORIENT_CLIENT_CLI_H
#define ORIENT_CLIENT_CLI_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "args.h"
#include "msg.h"

/* Exit statuses: the same for every command (the README lists them). */
enum cli_status {
    CLI_OK = 0,      /* success */
    CLI_EDAEMON = 1, /* the daemon answered with an error (code and detail on stderr) */
    CLI_EUSAGE = 2,  /* a usage error (one line naming the problem, pointing to --help) */
    CLI_ENOREPLY = 3 /* no answer within the timeout (names host and port) */
};

/* Defaults of the global options; $ORIENT_HOST and $ORIENT_PORT override the first two. */
#define CLI_DEFAULT_HOST       "127.0.0.1"
#define CLI_DEFAULT_PORT       MSG_DEFAULT_PORT
#define CLI_DEFAULT_TIMEOUT_MS 1000
/* Globs a watch or monitor may name: the codec's filter limit. */
#define CLI_MAX_GLOBS MSG_FILTER_MAX
/* replay --rename options at most. */
#define CLI_MAX_RENAMES 16
/* Positionals any command takes at most: keygen's NAME and 16 permissions. */
#define CLI_MAX_POS (1 + MSG_FILTER_MAX)
/* list's bounds: orientd examines up to 1024 objects a page and holds at most 16,777,216
 * (--max-objects), so no honest listing needs more than 16,384 pages, and at a page per round
 * trip that is well within the minute. */
#define CLI_LIST_PAGES_MAX   20000
#define CLI_LIST_SECONDS_MAX 60.0
/* A spin's default rate: smooth to the eye, light on the daemon. */
#define CLI_SPIN_DEFAULT_HZ 30.0
/* tf --follow's default rate: tf2_echo's, one lookup a tenth of a second. */
#define CLI_TF_DEFAULT_HZ 10
/* How long tree waits for one whole full frame (s): orientd sends one at the first frame of a
 * subscription and a keyframe at least every second, so a lost part costs a second, not this. */
#define CLI_TREE_WAIT_S 5

struct cli_command;

/* Everything the command line said, validated. Strings point into argv. */
struct cli_args {
    /* global */
    const char *host;
    uint16_t port;
    unsigned timeout_ms;
    const char *key_name; /* --key or $ORIENT_KEY: sign every request; NULL unsigned */
    const char *key_file; /* --key-file or $ORIENT_KEY_FILE */
    bool json;
    int verbose; /* -v count */

    const struct cli_command *cmd;
    const char *pos[CLI_MAX_POS]; /* positionals: NAME, GLOB..., JSON, PERMISSION... */
    int npos;

    /* set, rotate */
    struct args_orient orient;
    enum msg_mode mode;
    struct msg_smoothing smoothing; /* --tau-ms, --delay-ms; KEEP where not given */
    bool has_seq;
    uint32_t seq;
    bool local;    /* rotate --local (the object's axes); watch/monitor --local (local poses) */
    bool teleport; /* set/rotate --teleport */
    bool has_p;    /* set --pos X Y Z (the position) or rotate --translate X Y Z (dp) */
    vec3 p;        /* metres, in the parent's frame (rotate --local: the object's axes) */
    const char *parent; /* set/rotate --parent NAME (a valid name): attach; NULL: keep */
    bool detach;        /* set/rotate --detach: become a root ("parent":null) */

    /* watch, monitor: frames carry omega and vel (--velocity) */
    bool velocity;
    /* tap, record: the session subscribes to the raw tap; its GLOBs are pos[glob_first..]
     * (record's FILE comes first). Set by the command, not by the command line. */
    bool tap;
    int glob_first;
    /* replay: --speed (1 = as recorded), --loop, --rename FROM=TO (prefixes, first match wins) */
    double speed;
    bool loop;
    const char *rename[CLI_MAX_RENAMES];
    int n_rename;
    /* stats --config: the settings in force as a configuration file */
    bool show_config;
    /* tf: repeat the lookup at --hz (--follow) */
    bool follow;

    /* get, watch, monitor: Euler angles shown in this order ("" = none); --deg for output */
    char show_euler[4];
    bool deg;

    /* watch, monitor, spin, ping, tf --follow */
    double hz;       /* 0 = the daemon's tick rate (watch) / CLI_SPIN_DEFAULT_HZ (spin) /
                        CLI_TF_DEFAULT_HZ (tf --follow) */
    uint64_t count;  /* frames (watch), pings (ping), lookups (tf --follow); 0 = unlimited / 1 */
    double duration; /* seconds; 0 = until Ctrl-C */
    vec3 axis;       /* spin */
    double dps;      /* spin: degrees per second */
};

/* One command: its name, positional arity, help, and the function that runs it. */
struct cli_command {
    const char *name;
    int min_pos, max_pos;
    const char *synopsis; /* e.g. "set NAME ORIENTATION [--mode M] [--seq N]" */
    const char *summary;  /* one line for the general help */
    const char *help;     /* the per-command help body */
    uint64_t options;     /* bit set of the per-command options it accepts */
    int (*run)(const struct cli_args *args);
    int n_names; /* the first n_names positionals are object NAMEs, checked with msg_name_valid */
};

/* The environment's defaults (each NULL when unset): $ORIENT_HOST, $ORIENT_PORT, $ORIENT_KEY,
 * $ORIENT_KEY_FILE. The options replace them. */
struct cli_env {
    const char *host, *port, *key, *key_file;
};

/* Parses argv (argc entries, argv[0] the program). Returns CLI_OK with *out filled and a
 * command to run; or, having printed help or the version to `out_stream`, CLI_OK with
 * out->cmd == NULL; or CLI_EUSAGE, having printed one line naming the problem to err_stream.
 * env holds the environment's defaults (NULL: none), which the options replace; a bad $ORIENT_PORT
 * is a usage error only when it is used (a command runs, no -p). */
int cli_parse(int argc, char **argv, const struct cli_env *env, struct cli_args *out,
              FILE *out_stream, FILE *err_stream);

/* Runs the parsed command; returns its exit status. */
int cli_run(const struct cli_args *args);

struct conn;
/* Opens the connection every command uses (conn_open) and, when a key is named (--key,
 * --key-file), loads it from its file and signs every request with it (conn_set_key); the
 * file must be readable by its owner only. CLI_OK; CLI_EUSAGE (the key cannot be used; said
 * why); CLI_ENOREPLY (the host cannot be reached; said why). Call conn_close either way. */
int cli_connect(const struct cli_args *args, struct conn *c);

/* Prints "orientctl: <message>; see 'orientctl <cmd> --help'" to stderr and returns CLI_EUSAGE:
 * the one-line usage error every command gives, for checks a command makes after parsing. */
int cli_usage_error(const struct cli_args *args, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

#endif /* ORIENT_CLIENT_CLI_H */
