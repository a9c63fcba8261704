/* orient-load: the load generator of bench/. One binary with one mode per role, so a benchmark
 * run can put a sender, a receiver and orientd on different cores as separate processes. */
#include "load_modes.h"

#include <stdio.h>
#include <string.h>

typedef struct {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *what;
} load_mode;

static const load_mode load_table[] = {
    {"send", load_send_main, "many senders: set/rotate datagrams via sendmmsg"},
    {"sink", load_sink_main, "bare recvmmsg sink (reference for ingest)"},
    {"subscribe", load_sub_main, "many subscribers of orientd via recvmmsg"},
    {"listen", load_listen_main, "bare sockets counting frames (reference for fan-out)"},
    {"blast", load_blast_main, "bare sendmmsg loop replaying frames (reference for fan-out)"},
    {"latency", load_latency_main, "set-to-frame latency percentiles"},
};

int main(int argc, char **argv)
{
    size_t n = sizeof load_table / sizeof load_table[0];
    if (argc >= 2) {
        for (size_t i = 0; i < n; i++) {
            if (strcmp(argv[1], load_table[i].name) == 0) {
                return load_table[i].run(argc - 1, argv + 1);
            }
        }
    }
    FILE *out = argc >= 2 && strcmp(argv[1], "--help") == 0 ? stdout : stderr;
    fprintf(out, "usage: orient-load MODE [options]   (MODE --help for its options)\n");
    for (size_t i = 0; i < n; i++) {
        fprintf(out, "  %-10s %s\n", load_table[i].name, load_table[i].what);
    }
    return out == stdout ? 0 : 2;
}
