/* orientctl entry point: until the client's issue lands it only knows --help and --version. */
#include <stdio.h>
#include <string.h>

int main(int argc, char **argv)
{
    if (argc > 1 && strcmp(argv[1], "--version") == 0) {
        printf("orientctl %s\n", ORIENT_VERSION);
        return 0;
    }
    printf("usage: orientctl [--help] [--version]\n");
    return argc > 1 && strcmp(argv[1], "--help") == 0 ? 0 : 2;
}
