/* orientd entry point: until the daemon's issue lands it binds its UDP port and idles. */
#include <stdio.h>
#include <string.h>
#include <uv.h>

static void on_signal(uv_signal_t *sig, int signum)
{
    (void)signum;
    uv_stop(sig->loop);
}

int main(int argc, char **argv)
{
    if (argc > 1 && strcmp(argv[1], "--version") == 0) {
        printf("orientd %s\n", ORIENT_VERSION);
        return 0;
    }
    if (argc > 1) {
        printf("usage: orientd [--help] [--version]\n"
               "Binds udp://127.0.0.1:47800 and idles until SIGINT or SIGTERM.\n");
        return strcmp(argv[1], "--help") == 0 ? 0 : 2;
    }
    uv_loop_t loop;
    uv_udp_t sock;
    uv_signal_t sigint;
    struct sockaddr_in addr;
    uv_loop_init(&loop);
    uv_udp_init(&loop, &sock);
    uv_ip4_addr("127.0.0.1", 47800, &addr);
    int rc = uv_udp_bind(&sock, (const struct sockaddr *)&addr, 0);
    if (rc != 0) {
        fprintf(stderr, "orientd: bind: %s\n", uv_strerror(rc));
        return 1;
    }
    printf("orientd listening on udp://127.0.0.1:47800\n");
    fflush(stdout);
    uv_signal_init(&loop, &sigint);
    uv_signal_start(&sigint, on_signal, SIGINT);
    uv_run(&loop, UV_RUN_DEFAULT);
    uv_close((uv_handle_t *)&sock, NULL);
    uv_close((uv_handle_t *)&sigint, NULL);
    uv_run(&loop, UV_RUN_DEFAULT);
    return uv_loop_close(&loop) == 0 ? 0 : 1;
}
