/* daemon/main.c: orientd's entry point: parse the flags, run the server, map the outcome to an
 * exit status (0 clean stop or --help/--version, 1 runtime failure, 2 usage error), and make sure
 * a crash says so in the log before the default action (a core dump) takes over. */
#define _GNU_SOURCE /* SIGSYS, SIGTRAP, SIGXCPU: signals of XSI, not of plain POSIX */
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "config.h"
#include "server.h"

/* The sanitizers report crashes themselves, better than a line could: leave theirs in place. */
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_UNDEFINED__)
#define MAIN_CRASH_LINE 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(undefined_behavior_sanitizer)
#define MAIN_CRASH_LINE 0
#endif
#endif
#ifndef MAIN_CRASH_LINE
#define MAIN_CRASH_LINE 1
#endif

#if MAIN_CRASH_LINE
static const struct {
    int signum;
    const char *line; /* written whole with write(2): async-signal-safe */
} crash_signals[] = {
    {SIGSEGV, "orientd error: fatal signal SIGSEGV; dumping core\n"},
    {SIGBUS, "orientd error: fatal signal SIGBUS; dumping core\n"},
    {SIGILL, "orientd error: fatal signal SIGILL; dumping core\n"},
    {SIGFPE, "orientd error: fatal signal SIGFPE; dumping core\n"},
    {SIGABRT, "orientd error: fatal signal SIGABRT; dumping core\n"},
    {SIGSYS, "orientd error: fatal signal SIGSYS; dumping core\n"},
    {SIGTRAP, "orientd error: fatal signal SIGTRAP; dumping core\n"},
    {SIGXCPU, "orientd error: fatal signal SIGXCPU (CPU time limit); dumping core\n"},
};

/* One line on stderr, then the default action again (SA_RESETHAND) for the same signal. */
static void on_crash(int signum)
{
    for (size_t i = 0; i < sizeof crash_signals / sizeof crash_signals[0]; i++) {
        if (crash_signals[i].signum == signum) {
            ssize_t rc = write(STDERR_FILENO, crash_signals[i].line, strlen(crash_signals[i].line));
            (void)rc; /* nothing more can be done about a failed write here */
        }
    }
    raise(signum);
}

static void report_crashes(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_crash;
    sa.sa_flags = SA_RESETHAND | SA_NODEFER;
    sigemptyset(&sa.sa_mask);
    for (size_t i = 0; i < sizeof crash_signals / sizeof crash_signals[0]; i++) {
        if (sigaction(crash_signals[i].signum, &sa, NULL) != 0) {
            fprintf(stderr, "orientd warn: cannot watch signal %d\n", crash_signals[i].signum);
        }
    }
}
#endif

int main(int argc, char **argv)
{
    struct config cfg;
    enum config_result r = config_parse(&cfg, argc, argv, stdout, stderr);
    if (r == CONFIG_EXIT) {
        return 0;
    }
    if (r == CONFIG_USAGE) {
        return 2;
    }
    /* A closed stdout or stderr (orientd | head -1) must not kill the daemon: writes fail. */
    signal(SIGPIPE, SIG_IGN);
#if MAIN_CRASH_LINE
    report_crashes();
#endif
    static struct server srv; /* large (buffers are pointers, but the tables are inline) */
    int rc = server_init(&srv, &cfg, stderr);
    server_set_command_line(&srv, argc, argv);
    if (rc == 0) {
        rc = server_run(&srv);
    }
    server_close(&srv);
    return rc == 0 ? 0 : 1;
}
