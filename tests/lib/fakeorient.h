/* tests/lib/fakeorient.h: a scripted orientd for liborient's unit tests: a UDP socket on a free
 * loopback port, answered by a thread of the test process. It does the cookie handshake as the
 * daemon does (every subscribe, get, list, stats and unsubscribe needs its cookie, a wrong one
 * is bad_cookie), grants subscriptions (taps too) for `expires` seconds, answers ping, a get
 * with the object the test scripted (fake_object), and acks what asks for an ack; it keeps the
 * last set or rotate it received (fake_last). The test sends the state frames and tap entries
 * itself (fake_send), crafted to be lost, reordered or late. fake_restart is a daemon restart: a
 * new cookie key, the subscriptions forgotten; and fake_silence(true) a daemon that is gone
 * (nothing is answered). */
#ifndef ORIENT_TESTS_FAKEORIENT_H
#define ORIENT_TESTS_FAKEORIENT_H

#include <netinet/in.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdint.h>

#include "msg.h"

struct fake {
    int fd;
    uint16_t port;
    char port_text[8];
    pthread_t thread;
    pthread_mutex_t mu;
    bool stop, silent;
    struct sockaddr_in client; /* the last address a request came from */
    bool have_client;
    bool subscribed; /* the client holds a subscription (until a restart) */
    char cookie[33]; /* the cookie of this "daemon instance" */
    double expires;  /* what subscribed says (s) */
    int subscribes;  /* subscribes granted */
    int bad_cookies; /* bad_cookie errors sent */
    int unsubscribes;
    int batches;            /* batch datagrams received */
    int batch_items;        /* ...and their items */
    int updates;            /* sets and rotates received, batch items too */
    struct msg_update last; /* ...the last of them */
    char object[2048];      /* a get's answer: the members after "op" (fake_object); "": none */
    unsigned generation;    /* of the cookie: one more per restart */
    struct msg_update items[MSG_BATCH_MAX]; /* the parser's batch items */
    char buf[65536];                        /* the datagram being answered */
};

/* Binds 127.0.0.1:0 and starts answering. Fails the test if it cannot. */
void fake_start(struct fake *f, double expires);
/* Sends one datagram (a JSON text) to the client. */
void fake_send(struct fake *f, const char *json);
/* sprintf-style fake_send. */
void fake_sendf(struct fake *f, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* A daemon restart: a new cookie, no subscription. */
void fake_restart(struct fake *f);
/* A daemon that answers nothing (true), or answers again (false). */
void fake_silence(struct fake *f, bool silent);
/* The members of the object reply to every get from now on (after {"op":"object", and before
 * the id; "" answers no get). */
void fake_object(struct fake *f, const char *members);
/* The last set or rotate received (a batch's last item) in *out; returns how many came. */
int fake_last(struct fake *f, struct msg_update *out);
/* A counter, read under the lock. */
int fake_count(struct fake *f, const int *counter);
/* Stops the thread and closes the socket. */
void fake_stop(struct fake *f);

#endif /* ORIENT_TESTS_FAKEORIENT_H */
