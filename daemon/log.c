/* daemon/log.c: formats and writes one log line per event (see log.h). */
#include "log.h"

#include <stdarg.h>
#include <string.h>

static const char *const level_names[] = {"error", "warn", "info", "debug"};

void log_init(struct log *lg, enum log_level level, FILE *out)
{
    lg->level = level;
    lg->out = out;
}

void log_set_level(struct log *lg, enum log_level level)
{
    lg->level = level;
}

const char *log_level_name(enum log_level level)
{
    if ((unsigned)level > LOG_DEBUG) {
        return "?";
    }
    return level_names[level];
}

bool log_level_parse(const char *s, enum log_level *out)
{
    for (unsigned i = 0; i <= LOG_DEBUG; i++) {
        if (strcmp(s, level_names[i]) == 0) {
            *out = (enum log_level)i;
            return true;
        }
    }
    return false;
}

bool log_enabled(const struct log *lg, enum log_level level)
{
    return lg != NULL && lg->out != NULL && level <= lg->level;
}

void log_write(const struct log *lg, enum log_level level, const char *fmt, ...)
{
    if (!log_enabled(lg, level)) {
        return;
    }
    /* One buffer and one fwrite per line, so concurrent writers never interleave mid-line. */
    char line[1024];
    int n = snprintf(line, sizeof line, "orientd %s: ", log_level_name(level));
    if (n < 0) {
        return;
    }
    size_t len = (size_t)n;
    va_list ap;
    va_start(ap, fmt);
    int m = vsnprintf(line + len, sizeof line - len - 1, fmt, ap);
    va_end(ap);
    if (m < 0) {
        return;
    }
    len += (size_t)m < sizeof line - len - 1 ? (size_t)m : sizeof line - len - 2;
    if (len > 0 && line[len - 1] == '\n') {
        len--;
    }
    line[len++] = '\n';
    fwrite(line, 1, len, lg->out);
    fflush(lg->out);
}
