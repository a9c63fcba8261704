/* load_modes: the entry point of each orient-load mode; load_main.c dispatches on argv[1].
 * Each takes the arguments after the mode name (argv[0] is the mode) and returns an exit status:
 * 0 success, 1 a failure while running, 2 bad usage. Results go to stdout as one key=value line. */
#ifndef LOAD_MODES_H
#define LOAD_MODES_H

/* Many senders in one process: set/rotate (and malformed) datagrams through sendmmsg. */
int load_send_main(int argc, char **argv);
/* The bare reference receiver: one socket, recvmmsg, counts what arrives. */
int load_sink_main(int argc, char **argv);
/* Many subscribers in one process: handshake with orientd, then count frames via recvmmsg. */
int load_sub_main(int argc, char **argv);
/* The same receive loop without a daemon: bare sockets waiting for `blast`. */
int load_listen_main(int argc, char **argv);
/* The bare reference sender: replays captured frame datagrams to many sockets at a tick rate. */
int load_blast_main(int argc, char **argv);
/* One-way latency from a set leaving to the first frame holding it. */
int load_latency_main(int argc, char **argv);

#endif
