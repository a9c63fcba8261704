/* daemon/main.c: orientd's entry point: parse the flags, run the server, map the outcome to an
 * exit status (0 clean stop or --help/--version, 1 runtime failure, 2 usage error). */
#include <signal.h>
#include <stdio.h>

#include "config.h"
#include "server.h"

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
    static struct server srv; /* large (buffers are pointers, but the tables are inline) */
    int rc = server_init(&srv, &cfg, stderr);
    if (rc == 0) {
        rc = server_run(&srv);
    }
    server_close(&srv);
    return rc == 0 ? 0 : 1;
}
