/* daemon/log.h: orientd's event log on stderr, one line per event, filtered by level.
 *
 * A line reads `orientd <level>: <message>`. The logger is a small value owned by the server
 * (no global state); the per-datagram paths log only at debug, so a flood costs no formatting
 * unless debug is on (check log_enabled first on hot paths). */
#ifndef ORIENTD_LOG_H
#define ORIENTD_LOG_H

#include <stdbool.h>
#include <stdio.h>

/* Levels in increasing verbosity: a logger at level L writes lines of level <= L. */
enum log_level { LOG_ERROR = 0, LOG_WARN, LOG_INFO, LOG_DEBUG };

struct log {
    enum log_level level;
    FILE *out; /* borrowed; stderr in the daemon, a temporary file in tests */
};

/* A logger writing lines of level <= level to out. */
void log_init(struct log *lg, enum log_level level, FILE *out);

/* Changes the level (SIGHUP's --log-level). */
void log_set_level(struct log *lg, enum log_level level);

/* "error", "warn", "info", "debug". */
const char *log_level_name(enum log_level level);
/* Parses a level name; false (and *out untouched) if it is none of the four. */
bool log_level_parse(const char *s, enum log_level *out);

/* True if a line at level would be written: lets hot paths skip building a message. */
bool log_enabled(const struct log *lg, enum log_level level);

/* Writes one line (the newline is added; a trailing one in fmt is not doubled) and flushes it,
 * if level is enabled. A NULL logger writes nothing. */
#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
void log_write(const struct log *lg, enum log_level level, const char *fmt, ...);

#endif /* ORIENTD_LOG_H */
