/* tests/lib/orientd.c: the real daemon for C tests (see orientd.h). */
#include "orientd.h"

#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

void orientd_start(struct orientd *d, const char *port, ...)
{
    const char *bin = getenv("ORIENTD");
    char *argv[16] = {(char *)"orientd", (char *)"-p", (char *)(port ? port : "0")};
    int n = 3;
    va_list ap;
    va_start(ap, port);
    for (const char *a; n < 12 && (a = va_arg(ap, const char *)) != NULL;)
        argv[n++] = (char *)a;
    va_end(ap);
    assert_non_null(bin);
    int out[2];
    assert_int_equal(pipe(out), 0);
    d->pid = fork();
    assert_true(d->pid >= 0);
    if (d->pid == 0) {
        dup2(out[1], 1);
        close(out[0]);
        execv(bin, argv);
        _exit(127);
    }
    close(out[1]);
    FILE *f = fdopen(out[0], "r");
    char line[256] = "";
    assert_non_null(fgets(line, sizeof line, f)); /* orientd listening on udp://HOST:PORT */
    fclose(f);
    const char *colon = strrchr(line, ':');
    assert_non_null(colon);
    snprintf(d->port, sizeof d->port, "%d", atoi(colon + 1));
}

void orientd_stop(struct orientd *d)
{
    int status = 0;
    kill(d->pid, SIGTERM);
    assert_int_equal(waitpid(d->pid, &status, 0), d->pid);
    assert_true(WIFEXITED(status));
    assert_int_equal(WEXITSTATUS(status), 0);
}
