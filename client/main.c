/* orientctl entry point: parse the command line, run the command, exit with its status. */
#include <signal.h>
#include <stdlib.h>

#include "cli.h"

int main(int argc, char **argv)
{
    /* A reader that goes away (orientctl watch | head -3) shows up as a write error, which
     * watch and monitor answer by unsubscribing, instead of a SIGPIPE that kills at once. */
    signal(SIGPIPE, SIG_IGN);
    struct cli_args args;
    struct cli_env env = {getenv("ORIENT_HOST"), getenv("ORIENT_PORT"), getenv("ORIENT_KEY"),
                          getenv("ORIENT_KEY_FILE")};
    int rc = cli_parse(argc, argv, &env, &args, stdout, stderr);
    if (rc != CLI_OK || args.cmd == NULL)
        return rc;
    return cli_run(&args);
}
