/* orientctl entry point: parse the command line, run the command, exit with its status. */
#include <stdlib.h>

#include "cli.h"

int main(int argc, char **argv)
{
    struct cli_args args;
    int rc =
        cli_parse(argc, argv, getenv("ORIENT_HOST"), getenv("ORIENT_PORT"), &args, stdout, stderr);
    if (rc != CLI_OK || args.cmd == NULL)
        return rc;
    return cli_run(&args);
}
