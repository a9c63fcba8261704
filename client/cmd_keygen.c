/* client/cmd_keygen.c: orientctl keygen NAME PERMISSION...: one new line for a key file, its
 * secret drawn from libsodium's random source (proto/keyfile.h says the format). */
#include <stdio.h>
#include <string.h>

#include <sodium.h>

#include "cmd.h"
#include "keyfile.h"

int cmd_keygen(const struct cli_args *args)
{
    char perms[CLI_MAX_POS * (MSG_GLOB_MAX + 8)];
    size_t used = 0;
    perms[0] = '\0';
    for (int i = 1; i < args->npos; i++) {
        struct keyfile_perm p;
        const char *why = NULL;
        size_t len = strlen(args->pos[i]);
        if (!keyfile_parse_perm(args->pos[i], len, &p, &why))
            return cli_usage_error(args, "\"%.48s\": %s", args->pos[i], why);
        if (used + 1 + len >= sizeof perms) /* cannot happen: each is at most a glob long */
            return cli_usage_error(args, "too many permissions");
        used += (size_t)snprintf(perms + used, sizeof perms - used, "%s%s", i > 1 ? " " : "",
                                 args->pos[i]);
    }
    if (!auth_name_valid(args->pos[0], strlen(args->pos[0])))
        return cli_usage_error(args, "NAME \"%.48s\" is not 1 to %d of A-Z a-z 0-9 _ . -",
                               args->pos[0], AUTH_NAME_MAX);
    char line[KEYFILE_LINE_MAX + 1];
    size_t n = keyfile_generate(line, sizeof line, args->pos[0], perms);
    if (n == 0) {
        fprintf(stderr, "orientctl: keygen: no random source (libsodium cannot initialize)\n");
        return CLI_ENOREPLY;
    }
    printf("%s\n", line);
    sodium_memzero(line, sizeof line);
    return fflush(stdout) == 0 ? CLI_OK : CLI_ENOREPLY;
}
