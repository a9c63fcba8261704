/* examples/game_loop.c: a game server's loop on liborient: 20 players, each a head and a hand
 * (the hand a child of the head), moved at 60 Hz and published as one batch per tick (one
 * datagram), and a subscriber that prints render-ready state once a second: every player's
 * world pose extrapolated to the render time with its velocity.
 *
 *   cc game_loop.c $(pkg-config --cflags --libs liborient) -lm -o game_loop
 *   ./game_loop [HOST [PORT [SECONDS]]]        (127.0.0.1 47800 5)
 *
 * Both clients are polled from the one loop (orient_poll(c, 0) never waits), as a game would
 * from its frame loop; a real game has the subscriber in each player's process. */
#include <math.h>
#include <orient/orient.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#define PLAYERS 20
#define TICK_HZ 60
/* A full turn in radians (M_PI is not ISO C). */
#define TAU 6.283185307179586

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec / 1e9;
}

static void sleep_until(double t)
{
    double d = t - now_s();
    if (d > 0) {
        struct timespec s = {(time_t)d, (long)((d - floor(d)) * 1e9)};
        nanosleep(&s, NULL);
    }
}

/* One tick: each player runs round a circle, its head turning with it, its hand swinging. */
static int publish_tick(orient_client *pub, double t, uint32_t seq)
{
    int rc = orient_batch_begin(pub, 0);
    for (int i = 0; i < PLAYERS && rc == 0; i++) {
        char head[32], hand[32];
        double a = t * 0.5 + i * (TAU / PLAYERS), swing = 0.4 * sin(t * 3 + i);
        snprintf(head, sizeof head, "player-%02d/head", i);
        snprintf(hand, sizeof hand, "player-%02d/hand", i);
        orient_pose h = {.q = {cos(a / 2), 0, 0, sin(a / 2)},
                         .p = {10 * cos(a), 10 * sin(a), 1.7},
                         .flags = ORIENT_POSE_P};
        orient_pose k = {.q = {cos(swing / 2), sin(swing / 2), 0, 0},
                         .p = {0.3, -0.2, -0.4},
                         .parent = head,
                         .flags = ORIENT_POSE_P | ORIENT_POSE_PARENT};
        struct orient_update u = {.flags = ORIENT_UPDATE_SEQ | ORIENT_UPDATE_T, .seq = seq, .t = t};
        rc = orient_set(pub, head, &h, &u);
        if (rc == 0)
            rc = orient_set(pub, hand, &k, &u);
    }
    int sent = orient_batch_end(pub);
    return rc != 0 ? rc : (sent < 0 ? sent : 0);
}

/* What a renderer draws now: each head, extrapolated from its last frame to the render time. */
static void print_render_state(orient_client *sub, double t, double since_frame)
{
    orient_counters k;
    orient_counters_get(sub, &k);
    printf("t=%.2f objects=%zu frames=%llu parts_lost=%llu\n", t, orient_count(sub),
           (unsigned long long)k.frames, (unsigned long long)k.parts_lost);
    for (int i = 0; i < PLAYERS; i += 5) {
        char head[32];
        orient_pose p;
        snprintf(head, sizeof head, "player-%02d/head", i);
        if (orient_predict(sub, head, since_frame, &p) == 0)
            printf("  %s p %.3f %.3f %.3f q %.4f %.4f %.4f %.4f\n", head, p.p[0], p.p[1], p.p[2],
                   p.q[0], p.q[1], p.q[2], p.q[3]);
    }
    fflush(stdout);
}

struct frame_clock {
    double at; /* when the last frame was applied */
};

static void on_frame(orient_client *c, const orient_frame *f, void *data)
{
    (void)c, (void)f;
    ((struct frame_clock *)data)->at = now_s();
}

static int run(orient_client *pub, orient_client *sub, double seconds)
{
    struct frame_clock fc = {now_s()};
    orient_on_frame(sub, on_frame, &fc);
    int rc = orient_subscribe_ex(sub, (const char *const[]){"player-*"}, 1, 0, ORIENT_SUB_VELOCITY);
    if (rc != 0) {
        fprintf(stderr, "game_loop: subscribe: %s\n", orient_strerror(rc));
        return 1;
    }
    double start = now_s(), next_print = 1.0;
    for (uint32_t tick = 1;; tick++) {
        double t = (double)tick / TICK_HZ;
        if (t > seconds)
            return 0;
        sleep_until(start + t);
        if ((rc = publish_tick(pub, t, tick)) != 0 || (rc = orient_poll(sub, 0)) < 0) {
            fprintf(stderr, "game_loop: %s\n", orient_strerror(rc));
            return 1;
        }
        (void)orient_poll(pub, 0); /* the publisher's own upkeep: errors sent back */
        if (t >= next_print) {
            print_render_state(sub, t, now_s() - fc.at);
            next_print += 1.0;
        }
    }
}

int main(int argc, char **argv)
{
    const char *host = argc > 1 ? argv[1] : "127.0.0.1";
    const char *port = argc > 2 ? argv[2] : ORIENT_DEFAULT_PORT;
    double seconds = argc > 3 ? atof(argv[3]) : 5;
    int err;
    orient_client *pub = orient_open(host, port, NULL, &err);
    orient_client *sub = pub ? orient_open(host, port, NULL, &err) : NULL;
    if (!sub) {
        fprintf(stderr, "game_loop: %s port %s: %s\n", host, port, orient_strerror(err));
        orient_close(pub);
        return 1;
    }
    int status = run(pub, sub, seconds);
    orient_close(sub);
    orient_close(pub);
    return status;
}
