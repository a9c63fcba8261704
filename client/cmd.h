/* client/cmd.h: the commands of orientctl, one function each, called by cli_run with validated
 * arguments. Each returns an exit status of enum cli_status and reports its own errors. */
#ifndef ORIENT_CLIENT_CMD_H
#define ORIENT_CLIENT_CMD_H

#include "cli.h"

/* cmd_update.c: set and rotate (wait for the ack), spin (a steady rotation at --hz). */
int cmd_set(const struct cli_args *args);
int cmd_rotate(const struct cli_args *args);
int cmd_spin(const struct cli_args *args);

/* cmd_query.c: get, list (following pages), delete, stats, ping, send (a raw datagram). */
int cmd_get(const struct cli_args *args);
int cmd_list(const struct cli_args *args);
int cmd_delete(const struct cli_args *args);
int cmd_stats(const struct cli_args *args);
int cmd_ping(const struct cli_args *args);
int cmd_send(const struct cli_args *args);

/* cmd_tf.c: the pose of one object in another's frame (lookup), once or --follow. */
int cmd_tf(const struct cli_args *args);

/* cmd_tree.c: the transform tree of the matching objects, from one full frame of local poses. */
int cmd_tree(const struct cli_args *args);

/* cmd_keygen.c: a new key line with a random secret. */
int cmd_keygen(const struct cli_args *args);

/* cmd_watch.c: print every state frame. cmd_monitor.c: a per-second table of what arrives. */
int cmd_watch(const struct cli_args *args);
int cmd_monitor(const struct cli_args *args);

/* cmd_tap.c: print the daemon's raw tap (tap), or write it to a file (record).
 * cmd_replay.c: send a recording's updates again with their timing. */
int cmd_tap(const struct cli_args *args);
int cmd_record(const struct cli_args *args);
int cmd_replay(const struct cli_args *args);

#endif /* ORIENT_CLIENT_CMD_H */
