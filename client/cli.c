/* client/cli.c: orientctl's option tables, help texts and parser (see cli.h).
 *
 * The parser is table-driven rather than getopt_long: each option takes a fixed number of
 * values, so "--quat 1 -0.5 0 0" reads -0.5 as a value, and "--euler" can take three angles in
 * set/rotate but one sequence in get/watch. The help texts document every output format. */
#include "cli.h"

#include <sodium.h>

#include "conn.h"
#include "report.h"
#include "keyfile.h"

#include <stdarg.h>
#include <string.h>

#include "cmd.h"

/* ---- Options --------------------------------------------------------------------------- */

enum cli_opt_id {
    OPT_HOST,
    OPT_PORT,
    OPT_TIMEOUT,
    OPT_KEY,
    OPT_KEY_FILE,
    OPT_JSON,
    OPT_VERBOSE,
    OPT_HELP,
    OPT_VERSION,
    /* per command; each is one bit of struct cli_command.options */
    OPT_QUAT,
    OPT_AXIS_ANGLE,
    OPT_ROTVEC,
    OPT_EULER3,
    OPT_ORDER,
    OPT_DEG,
    OPT_MODE,
    OPT_TAU_MS,
    OPT_DELAY_MS,
    OPT_SEQ,
    OPT_LOCAL,
    OPT_TELEPORT,
    OPT_SHOW_EULER,
    OPT_HZ,
    OPT_COUNT,
    OPT_DURATION,
    OPT_AXIS,
    OPT_DPS,
    OPT_POS,
    OPT_TRANSLATE,
    OPT_PARENT,
    OPT_DETACH,
    OPT_VELOCITY,
    OPT_FOLLOW,
    OPT_SPEED,
    OPT_LOOP,
    OPT_RENAME,
    OPT_CONFIG,
};

#define BIT(o) (UINT64_C(1) << (o))
#define ORIENT_OPTS                                                                                \
    (BIT(OPT_QUAT) | BIT(OPT_AXIS_ANGLE) | BIT(OPT_ROTVEC) | BIT(OPT_EULER3) | BIT(OPT_ORDER) |    \
     BIT(OPT_DEG) | BIT(OPT_MODE) | BIT(OPT_TAU_MS) | BIT(OPT_DELAY_MS) | BIT(OPT_SEQ) |           \
     BIT(OPT_TELEPORT) | BIT(OPT_PARENT) | BIT(OPT_DETACH))

struct cli_opt {
    const char *long_name;
    char short_name;
    int nargs;
    enum cli_opt_id id;
};

static const struct cli_opt global_opts[] = {
    {"--host", 'H', 1, OPT_HOST},       {"--port", 'p', 1, OPT_PORT},
    {"--timeout", 0, 1, OPT_TIMEOUT},   {"--json", 0, 0, OPT_JSON},
    {"--key", 0, 1, OPT_KEY},           {"--key-file", 0, 1, OPT_KEY_FILE},
    {"--verbose", 'v', 0, OPT_VERBOSE}, {"--help", 'h', 0, OPT_HELP},
    {"--version", 0, 0, OPT_VERSION},
};

static const struct cli_opt command_opts[] = {
    {"--quat", 0, 4, OPT_QUAT},         {"--axis-angle", 0, 4, OPT_AXIS_ANGLE},
    {"--rotvec", 0, 3, OPT_ROTVEC},     {"--euler", 0, 3, OPT_EULER3},
    {"--order", 0, 1, OPT_ORDER},       {"--deg", 0, 0, OPT_DEG},
    {"--mode", 0, 1, OPT_MODE},         {"--tau-ms", 0, 1, OPT_TAU_MS},
    {"--delay-ms", 0, 1, OPT_DELAY_MS}, {"--seq", 0, 1, OPT_SEQ},
    {"--local", 0, 0, OPT_LOCAL},       {"--teleport", 0, 0, OPT_TELEPORT},
    {"--euler", 0, 1, OPT_SHOW_EULER},  {"--hz", 0, 1, OPT_HZ},
    {"--count", 'c', 1, OPT_COUNT},     {"--duration", 'd', 1, OPT_DURATION},
    {"--axis", 0, 3, OPT_AXIS},         {"--dps", 0, 1, OPT_DPS},
    {"--pos", 0, 3, OPT_POS},           {"--translate", 0, 3, OPT_TRANSLATE},
    {"--parent", 0, 1, OPT_PARENT},     {"--detach", 0, 0, OPT_DETACH},
    {"--velocity", 0, 0, OPT_VELOCITY}, {"--follow", 'f', 0, OPT_FOLLOW},
    {"--speed", 0, 1, OPT_SPEED},       {"--loop", 0, 0, OPT_LOOP},
    {"--rename", 0, 1, OPT_RENAME},     {"--config", 0, 0, OPT_CONFIG},
};

#define N_ELEMS(a) (sizeof(a) / sizeof((a)[0]))

/* ---- Commands and their help ----------------------------------------------------------- */

#define ORIENT_HELP                                                                                \
    "ORIENTATION is one of the following; it may be left out when a position, a translation,\n"    \
    "--parent or --detach is given (the orientation then stays as it is):\n"                       \
    "  --quat W X Y Z           a quaternion, scalar first (normalized by the daemon)\n"           \
    "  --axis-angle X Y Z A     rotation by angle A about axis (X, Y, Z)\n"                        \
    "  --rotvec X Y Z           rotation vector: axis times angle\n"                               \
    "  --euler A B C            Euler angles in the order of --order (default ZYX: upper-case\n"   \
    "                           intrinsic, lower-case extrinsic, the 24 sequences of scipy)\n"     \
    "  --deg                    angles in degrees (default radians)\n"                             \
    "The client converts it to a quaternion and sends \"q\":[w,x,y,z].\n"                          \
    "Options:\n"                                                                                   \
    "  --parent NAME            attach under NAME, keeping the world pose; the rest of the\n"      \
    "                           update is then in NAME's frame (a cycle is the daemon's error)\n"  \
    "  --detach                 become a root (\"parent\":null), keeping the world pose\n"         \
    "  --mode snap|follow|interp  smoothing of this object (default: the daemon's --mode)\n"       \
    "  --tau-ms MS|default      follow's time constant for this object (0..3600000 ms);\n"         \
    "                           default: back to the daemon's --smoothing-ms\n"                    \
    "  --delay-ms MS|auto|default  interp's delay for this object (0..60000 ms), or auto:\n"       \
    "                           the adaptive delay; default: back to --interp-delay-ms\n"          \
    "                           (like --mode, both stay with the object until changed, and\n"      \
    "                           go with an orientation, a position or a move in the tree)\n"       \
    "  --seq N                  sequence number (0..4294967295); older ones are stale\n"           \
    "  --teleport               jump: the broadcast pose is set at once\n"

static const struct cli_command commands[] = {
    {"set", 1, 1,
     "set NAME [ORIENTATION] [--pos X Y Z] [--parent P|--detach] [--mode M] [--tau-ms MS] "
     "[--delay-ms MS] [--seq N] [--teleport]",
     "replace an object's target pose",
     "Replaces NAME's target orientation, position or both and waits for the daemon's ack.\n"
     "Both are local: in the frame of NAME's parent (the world's for a root); an unknown NAME\n"
     "starts at the identity at the origin. Prints nothing on success (-v: a confirmation\n"
     "line; --json: the ack as received).\n"
     "  --pos X Y Z              the position, in metres (sent as \"p\":[x,y,z])\n" ORIENT_HELP,
     ORIENT_OPTS | BIT(OPT_POS), cmd_set, 1},
    {"rotate", 1, 1,
     "rotate NAME [ORIENTATION] [--translate X Y Z] [--local] [--parent P|--detach] [--mode M] "
     "[--tau-ms MS] [--delay-ms MS] [--seq N]",
     "compose a rotation and a translation onto an object's target",
     "Composes ORIENTATION (delta) and the translation (dp) onto NAME's target pose and waits\n"
     "for the ack. By default both are in the frame NAME's pose is in (its parent's, the\n"
     "world's for a root): target = delta * target, p = p + dp. With --local, along NAME's\n"
     "own axes: target = target * delta, p = p + rotate(target, dp), the axes before the\n"
     "turn. An unknown NAME starts from the identity at the origin. Prints nothing on\n"
     "success (-v: a confirmation; --json: the ack).\n"
     "  --translate X Y Z        move by (X, Y, Z) metres (sent as \"dp\":[x,y,z])\n"
     "  --local                  compose in the object's own frame\n" ORIENT_HELP,
     ORIENT_OPTS | BIT(OPT_TRANSLATE) | BIT(OPT_LOCAL), cmd_rotate, 1},
    {"get", 1, 1, "get NAME [--euler ORDER] [--deg]", "show one object",
     "Shows NAME, one 'key value...' line each, keys padded to 16 columns:\n"
     "  name      NAME\n"
     "  q         W X Y Z          the broadcast (smoothed) orientation, local\n"
     "  q.axis    X Y Z ANGLE      axis-angle of q (angle in [0, pi], or degrees with --deg)\n"
     "  q.euler   ORDER A B C      with --euler ORDER: Euler angles of q\n"
     "  p         X Y Z            the broadcast position, local (metres)\n"
     "  target    W X Y Z          the target orientation, local\n"
     "  target.axis, target.euler  the same for the target\n"
     "  target_p  X Y Z            the target position, local\n"
     "  world_q   W X Y Z          the broadcast orientation in the world frame\n"
     "  world_q.axis, world_q.euler  the same for world_q\n"
     "  world_p   X Y Z            the broadcast position in the world frame\n"
     "  parent    NAME             the parent, or '-' for a root\n"
     "  children  N                objects whose parent NAME is\n"
     "  omega     X Y Z            world angular velocity (rad/s, also with --deg; 0 settled)\n"
     "  vel       X Y Z            world linear velocity (m/s)\n"
     "  age       SECONDS          since the last update\n"
     "  updates   N                updates applied\n"
     "  mode      snap|follow|interp\n"
     "  tau_ms    MS               follow's time constant in effect: the object's own\n"
     "                             (set --tau-ms), else the daemon's --smoothing-ms\n"
     "  delay_ms  MS               interp's delay in effect now: its own (set --delay-ms),\n"
     "                             else --interp-delay-ms; with auto, where it has adapted to\n"
     "  delay     auto|fixed       whether that delay adapts to the updates' arrival\n"
     "  interval_ms MS             with auto, once measured: the interval of its samples\n"
     "  spread_ms MS               with auto, once measured: the spread of their arrival\n"
     "Local poses are in the parent's frame (the world's for a root). Numbers have enough\n"
     "digits to round-trip; the lines a daemon's reply lacks (an older daemon's) are left\n"
     "out. --json prints the daemon's reply as received.\n"
     "  --euler ORDER            also show Euler angles in ORDER (e.g. ZYX, xyz)\n"
     "  --deg                    angles in degrees\n",
     BIT(OPT_SHOW_EULER) | BIT(OPT_DEG), cmd_get, 1},
    {"list", 0, 1, "list [GLOB]", "list object names",
     "Prints every object name (matching the fnmatch GLOB, e.g. 'arm/*'), one per line,\n"
     "in the daemon's order (not sorted). --json: {\"names\":[...]}.\n"
     "Follows the daemon's pages until one says there are no more, empty pages included.\n"
     "If the name a page ended at is deleted before the next page is asked for (the\n"
     "daemon's unknown_name), list starts again from the first page, once, and prints\n"
     "each name only once (-v says so); a second time is exit 1. Names created or deleted\n"
     "while it pages may be missing or shown: a state frame is the consistent view.\n",
     0, cmd_list, 0},
    {"tf", 2, 2,
     "tf FROM TO [--follow [--hz N] [--count N] [--duration S]] [--euler ORDER] [--deg]",
     "show the pose of one object in another's frame",
     "Looks up the pose of TO in the frame of FROM (tf2's lookupTransform: a point x in TO's\n"
     "frame is at q x q* + p in FROM's), composed from the daemon's broadcast poses, and\n"
     "prints one 'key value...' line each, keys padded to 16 columns:\n"
     "  from      FROM\n"
     "  to        TO\n"
     "  q         W X Y Z          the orientation of TO in FROM's frame\n"
     "  q.axis    X Y Z ANGLE      axis-angle of q (angle in [0, pi], or degrees with --deg)\n"
     "  q.euler   ORDER A B C      with --euler ORDER: Euler angles of q\n"
     "  p         X Y Z            the position of TO's origin in FROM's frame (metres)\n"
     "  t         SECONDS          the daemon's clock at the lookup\n"
     "With --follow, like tf2_echo: one aligned line per lookup instead,\n"
     "  T W X Y Z PX PY PZ [A B C]\n"
     "--hz times a second (default " MSG_STR(
         CLI_TF_DEFAULT_HZ) "), until Ctrl-C, SIGTERM, N lookups or S seconds (exit\n"
                            "0); a lookup still unanswered when the next is due is skipped. "
                            "--json: each reply as\n"
                            "received, one per line. An unknown FROM or TO is the daemon's "
                            "unknown_name (exit 1).\n"
                            "  -f, --follow             repeat the lookup\n"
                            "  --hz N                   lookups per second (with --follow)\n"
                            "  -c, --count N            stop after N lookups (with --follow)\n"
                            "  -d, --duration S         stop after S seconds (with --follow)\n"
                            "  --euler ORDER, --deg     add Euler angles (radians, or degrees)\n",
     BIT(OPT_FOLLOW) | BIT(OPT_HZ) | BIT(OPT_COUNT) | BIT(OPT_DURATION) | BIT(OPT_SHOW_EULER) |
         BIT(OPT_DEG),
     cmd_tf, 2},
    {"tree", 0, CLI_MAX_GLOBS, "tree [GLOB...]", "print the transform tree",
     "Prints the objects matching the GLOBs (default all) as a tree, one aligned line each:\n"
     "roots first, each child under its parent indented by two more spaces, siblings sorted\n"
     "by name:\n"
     "  NAME X Y Z [parent=P]\n"
     "X Y Z is the object's position in its parent's frame (the world's for a root; metres).\n"
     "An object whose parent the GLOBs do not match is shown as a root, with 'parent=P'\n"
     "naming its parent. The names, parents and poses come from the first full frame of\n"
     "local poses of one subscription (a consistent snapshot), which tree then cancels.\n"
     "--json: one line {\"objects\":[{\"name\":N,\"parent\":P|null,\"depth\":D,\"p\":[x,y,z],\n"
     "\"q\":[w,x,y,z]},..]} in the same order (depth: the indentation level; q the local\n"
     "orientation). Exit 3 if no whole full frame arrives within " MSG_STR(
         CLI_TREE_WAIT_S) " seconds.\n",
     0, cmd_tree, 0},
    {"delete", 1, 1, "delete NAME", "delete an object",
     "Deletes NAME and waits for the ack. Prints nothing on success (-v: a confirmation;\n"
     "--json: the ack). An unknown NAME is the daemon's error unknown_name (exit 1).\n",
     0, cmd_delete, 1},
    {"stats", 0, 0, "stats [--config]", "show the daemon's counters",
     "Prints the daemon's counters, its version and the settings in force as a table, one\n"
     "'key value' line each, nested ones as 'group.key' (e.g. rejected.bad_json,\n"
     "settings.mode). --json prints the daemon's reply as received.\n"
     "  --config                 print only the settings, as an orientd configuration file\n"
     "                           ('key = value' lines; settings that are unset are left out)\n",
     BIT(OPT_CONFIG), cmd_stats, 0},
    {"ping", 0, 0, "ping [--count N]", "measure the round-trip time",
     "Sends ping and prints one line per pong:\n"
     "  pong HOST PORT rtt_ms=MS t=DAEMON_CLOCK_SECONDS\n"
     "--json: one {\"op\":\"pong\",\"host\":..,\"port\":..,\"rtt_ms\":..,\"t\":..} per line.\n"
     "  -c, --count N            send N pings, one after the other (default 1)\n",
     BIT(OPT_COUNT), cmd_ping, 0},
    {"watch", 0, CLI_MAX_GLOBS,
     "watch [GLOB...] [--local] [--velocity] [--hz N] [--count N] [--duration S] "
     "[--euler ORDER] [--deg]",
     "print the state frames of a subscription",
     "Subscribes to the objects matching the GLOBs (default all), renews before the\n"
     "subscription expires, and prints every object of every frame, one aligned line each:\n"
     "  TICK NAME W X Y Z [A B C] [p X Y Z] [parent P] [omega X Y Z vel X Y Z]\n"
     "W X Y Z is the world orientation, or with --local the one in the parent's frame; A B C\n"
     "its Euler angles when --euler ORDER is given; 'p X Y Z' the position (world, or local),\n"
     "for an object that has one (given with --pos or --translate, or a child); 'parent P'\n"
     "the parent, in every line with --local ('-' for a root), else when the frame carries\n"
     "it (full frames, and a change: '-' once detached); 'omega X Y Z vel X Y Z' the angular\n"
     "(rad/s) and linear (m/s) velocity with --velocity, for a moving object. Without these\n"
     "the line ends after W X Y Z [A B C]. 'TICK NAME removed' for a deleted or expired name.\n"
     "A frame in several datagrams shares its TICK. --json: each frame datagram as received,\n"
     "one per line (NDJSON).\n"
     "Ends, unsubscribing, on Ctrl-C, SIGTERM, after N frames (whole frames), after S\n"
     "seconds, or when its reader goes away (orientctl watch | head -3); exit status 0.\n"
     "  --local                  local poses and parents (\"space\":\"local\")\n"
     "  --velocity               velocities of moving objects (\"velocity\":true)\n"
     "  --hz N                   frames per second (default: the daemon's tick rate)\n"
     "  -c, --count N            stop after N frames\n"
     "  -d, --duration S         stop after S seconds\n"
     "  --euler ORDER, --deg     add Euler angles (radians, or degrees; human form only)\n"
     "The name column is at least 16 wide and grows to the longest name seen so far.\n",
     BIT(OPT_HZ) | BIT(OPT_COUNT) | BIT(OPT_DURATION) | BIT(OPT_SHOW_EULER) | BIT(OPT_DEG) |
         BIT(OPT_LOCAL) | BIT(OPT_VELOCITY),
     cmd_watch, 0},
    {"monitor", 0, CLI_MAX_GLOBS,
     "monitor [GLOB...] [--local] [--velocity] [--hz N] [--duration S] [--euler ORDER] [--deg]",
     "a live per-object table, refreshed every second",
     "Subscribes and, once a second, shows the daemon's counters from stats (objects,\n"
     "moving, subscribers, ticks, overruns, send_drops, uptime), then one row per object:\n"
     "  NAME UPD/S FRM/S LOST AGE W X Y Z\n"
     "UPD/S: its publish rate, the updates a second the daemon applied to it (the growth of\n"
     "get's 'updates' between two gets of it; objects are asked in turn, 32 a second, so with\n"
     "more than 32 the rate spans more than a second; '-' until known); FRM/S: frames a second\n"
     "that carried it; LOST: frames missed since the start while it was moving (gaps in the\n"
     "tick numbers, counting only the ticks on this subscriber's schedule: one frame every\n"
     "tick_hz / hz ticks); AGE: seconds since its pose last changed in the frames received,\n"
     "or for one not seen changing, since its last update (the daemon's age, from the same\n"
     "gets; '-' or null until known, and if the daemon's age is negative or absurd); then\n"
     "W X Y Z (world, or with --local in the parent's frame), or with --euler ORDER the three\n"
     "Euler angles A B C instead (radians, or degrees with --deg). Rows are laid out for 80\n"
     "columns (numbers rounded: get and watch give them exactly); on a terminal every line is\n"
     "cut at the terminal's width, as top does, and the screen is redrawn; otherwise tables\n"
     "are separated by a blank line. Below a row, indented lines 'KEY VALUE...' follow where\n"
     "they apply:\n"
     "  p      X Y Z     the position, for an object that has one\n"
     "  parent NAME      with --local: the parent, '-' for a root\n"
     "  omega  X Y Z     with --velocity: angular velocity (rad/s; 0 when settled)\n"
     "  vel    X Y Z     with --velocity: linear velocity (m/s)\n"
     "The summary row '(all)' gives the totals (LOST: every frame missed).\n"
     "--json: one object per second instead:\n"
     "  "
     "{\"t\":..,\"frames_per_s\":..,\"frames\":..,\"tick\":LAST,\"lost\":..,\"objects\":[{\"name\":"
     "..,\n"
     "   \"updates_per_s\":..,\"changes_per_s\":..,\"frames_per_s\":..,\"lost\":..,\"age\":..,\n"
     "   \"q\":[w,x,y,z]}],\"stats\":{<the daemon's counters, nested keys joined with '.'>}}\n"
     "(changes_per_s: frames a second that changed its pose) with \"euler\":[a,b,c] with\n"
     "--euler, \"p\" in an object that has a position, \"parent\" (a name or null) with\n"
     "--local, \"omega\" and \"vel\" with --velocity.\n"
     "Ends, unsubscribing, on Ctrl-C or after S seconds.\n"
     "  --local                  local poses and parents (\"space\":\"local\")\n"
     "  --velocity               velocities (\"velocity\":true)\n"
     "  --hz N                   frames per second to subscribe at\n"
     "  -d, --duration S         stop after S seconds\n"
     "  --euler ORDER, --deg     Euler angles instead of the quaternion (e.g. ZYX, xyz)\n",
     BIT(OPT_HZ) | BIT(OPT_DURATION) | BIT(OPT_LOCAL) | BIT(OPT_VELOCITY) | BIT(OPT_SHOW_EULER) |
         BIT(OPT_DEG),
     cmd_monitor, 0},
    {"tap", 0, CLI_MAX_GLOBS, "tap [GLOB...] [--count N] [--duration S]",
     "print every update the daemon applies, as it arrives",
     "Subscribes to the daemon's raw tap (like redis-cli MONITOR; needs the admin permission\n"
     "when orientd has keys) and prints each set, rotate and delete the moment it is\n"
     "applied to an object matching the GLOBs (default all), one line each:\n"
     "  ARRIVAL SOURCE KEY KIND NAME [W X Y Z [p X Y Z] parent P mode M [tau_ms T]\n"
     "      [delay_ms D|auto]] [seq S] [t T] [teleport] [dropped D]\n"
     "ARRIVAL is the daemon's clock when the datagram arrived (s); SOURCE the sender's\n"
     "address; KEY the key that signed it, '-' for none; KIND set, rotate or delete. W X Y Z\n"
     "and p X Y Z are the local target the update made (a rotate's composition), P the parent\n"
     "('-' for a root), 'tau_ms T' and 'delay_ms D' the object's own smoothing settings (ms,\n"
     "or auto: set --tau-ms, --delay-ms) where it has them, S and T the sender's seq and t\n"
     "when it sent them. 'dropped D': D updates before this one were not tapped (the daemon's\n"
     "--tap-rate). --json: each entry as received, one per line (NDJSON). Ends on Ctrl-C,\n"
     "after N entries or S seconds.\n"
     "  -c, --count N            stop after N entries\n"
     "  -d, --duration S         stop after S seconds\n",
     BIT(OPT_COUNT) | BIT(OPT_DURATION), cmd_tap, 0},
    {"record", 1, CLI_MAX_POS, "record FILE [GLOB...] [--count N] [--duration S]",
     "record every applied update to a file, for replay",
     "Writes the daemon's raw tap (see tap) for the objects matching the GLOBs (default all)\n"
     "to FILE ('-' for standard output), NDJSON: a header line\n"
     "  {\"orientd_record\":1,\"date\":\"2026-12-15T11:40:00Z\",\"version\":\"0.1.0\",\n"
     "   \"host\":..,\"port\":..,\"globs\":[..]}\n"
     "(the date in UTC, the daemon's version from stats), then one tap entry per line as the\n"
     "daemon sent it, with its arrival time, exact numbers and the sender's seq and t. Ends on\n"
     "Ctrl-C, SIGTERM, after N entries or S seconds, and says on stderr how many entries were\n"
     "written and how many the daemon's --tap-rate dropped (a replay lacks those).\n"
     "  -c, --count N            stop after N entries\n"
     "  -d, --duration S         stop after S seconds\n",
     BIT(OPT_COUNT) | BIT(OPT_DURATION), cmd_record, 0},
    {"replay", 1, 1, "replay FILE [--speed X] [--loop] [--rename FROM=TO]... [--duration S]",
     "send a recording's updates with their original timing",
     "Reads a file written by record and sends its updates to the daemon (any daemon: -H,\n"
     "-p) with the timing of their arrival, each as a set of the target it made (q, p,\n"
     "parent, mode, tau_ms, delay_ms, teleport; a smoothing setting the entry does not give\n"
     "is sent as null: the object had none of its own) or a delete. An update sent with seq\n"
     "is sent with a new seq, counting from 1 per object through the whole replay (loops\n"
     "included), so that the daemon accepts it; one sent with t gets the recorded sample time\n"
     "('at', on the recording daemon's clock) relative to the first, divided by the speed and\n"
     "continued across loops, so that interp spaces the samples as they were. The first\n"
     "update waits for an ack (exit 3 without a daemon); errors the daemon sends back are\n"
     "printed and make the exit status 1. Ends after the last update, on Ctrl-C or after S\n"
     "seconds.\n"
     "  --speed X                play X times as fast (default 1; 0.001 <= X <= 1000)\n"
     "  --loop                   start again after the last update, until Ctrl-C\n"
     "  --rename FROM=TO         names (and parents) that start with FROM start with TO\n"
     "                           instead (repeatable, the first match wins), e.g.\n"
     "                           --rename arm/=replay/arm/\n"
     "  -d, --duration S         stop after S seconds\n",
     BIT(OPT_SPEED) | BIT(OPT_LOOP) | BIT(OPT_RENAME) | BIT(OPT_DURATION), cmd_replay, 0},
    {"spin", 1, 1, "spin NAME --axis X Y Z --dps RATE [--hz 30] [--duration S] [--mode M]",
     "send a steadily rotating orientation",
     "Sends NAME a rotation about the axis at RATE degrees per second, --hz times a second,\n"
     "with seq and t (seconds since the start), until Ctrl-C or S seconds. The first update\n"
     "asks for an ack, so a missing daemon is noticed (exit 3); the rest are fire-and-forget.\n"
     "An error the daemon sends back (bad name, rate_limited) ends it with exit 1.\n"
     "-v prints each update sent.\n"
     "  --axis X Y Z             rotation axis (required)\n"
     "  --dps RATE               degrees per second (required)\n"
     "  --hz N                   updates per second (default 30)\n"
     "  -d, --duration S         stop after S seconds\n"
     "  --mode snap|follow|interp  smoothing mode sent with each update\n",
     BIT(OPT_AXIS) | BIT(OPT_DPS) | BIT(OPT_HZ) | BIT(OPT_DURATION) | BIT(OPT_MODE), cmd_spin, 1},
    {"send", 1, 1, "send JSON", "send one raw datagram and print the reply",
     "Sends JSON as one datagram and prints the reply as received. A request shorter than\n"
     "48 bytes is padded (an ignored \"pad\" field), so that its challenge may be sent. No\n"
     "cookie handshake is done: a challenge is printed like any reply. With --key, orientctl\n"
     "first fetches a cookie, adds it, and signs the JSON (key, ctr and tag last). Exit 1 if\n"
     "the reply is an error. A set or rotate without \"ack\":true gets no reply on success:\n"
     "orientctl then waits for the timeout in case of an error and exits 0.\n",
     0, cmd_send, 0},
    {"keygen", 2, CLI_MAX_POS, "keygen NAME PERMISSION...", "print a new key line for a key file",
     "Prints one line for an orientd key file (--keys) and orientctl's --key-file: NAME, a\n"
     "fresh secret of 64 hex digits from the system's random source, and the permissions:\n"
     "  read:GLOB    subscribe, get and list the names GLOB matches\n"
     "  write:GLOB   set, rotate and delete them\n"
     "  admin        stats, and the daemon's other operator requests\n"
     "NAME is 1 to 32 of A-Z a-z 0-9 _ . -. Keep the file readable by its owner only\n"
     "(chmod 600): orientd and orientctl refuse it otherwise. Example:\n"
     "  orientctl keygen arm-controller 'write:arm/*' 'read:*' >> keys\n",
     0, cmd_keygen, 0},
};

static const struct cli_command *find_command(const char *name)
{
    for (size_t i = 0; i < N_ELEMS(commands); i++) {
        if (strcmp(commands[i].name, name) == 0)
            return &commands[i];
    }
    return NULL;
}

static void print_general_help(FILE *f)
{
    fprintf(
        f,
        "Usage: orientctl [OPTIONS] COMMAND [ARGS...]\n"
        "\n"
        "The command-line client of orientd (JSON over UDP). Options may come before or\n"
        "after the command.\n"
        "\n"
        "Options:\n"
        "  -H, --host HOST   daemon host name or address, IPv4 or IPv6\n"
        "                    (default " CLI_DEFAULT_HOST ", or $ORIENT_HOST)\n"
        "  -p, --port PORT   daemon UDP port (default " MSG_STR(
            MSG_DEFAULT_PORT) ", or $ORIENT_PORT)\n"
                              "      --timeout MS  how long to wait for each reply (default 1000)\n"
                              "      --key NAME    sign every request with this key (or "
                              "$ORIENT_KEY)\n"
                              "      --key-file F  the key file that holds it (or "
                              "$ORIENT_KEY_FILE; mode 600)\n"
                              "      --json        machine-readable output\n"
                              "  -v, --verbose     say what was done\n"
                              "  -h, --help        this help; 'orientctl COMMAND --help' for a "
                              "command\n"
                              "      --version     print the version\n"
                              "\n"
                              "Commands:\n");
    for (size_t i = 0; i < N_ELEMS(commands); i++)
        fprintf(f, "  %-8s %s\n", commands[i].name, commands[i].summary);
    fprintf(f, "\n"
               "Human output is whitespace-separated and documented in each command's --help;\n"
               "numbers have the fewest digits that read back as the same double.\n"
               "\n"
               "Exit status: 0 success; 1 the daemon answered with an error (code and detail on\n"
               "stderr); 2 usage error; 3 no answer within the timeout.\n");
}

static void print_command_help(FILE *f, const struct cli_command *c)
{
    fprintf(f, "Usage: orientctl [OPTIONS] %s\n\n%s\n%s", c->synopsis, c->summary, c->help);
    fprintf(f, "Global options: -H HOST, -p PORT, --timeout MS, --json, -v (see orientctl "
               "--help).\n");
}

/* ---- Parsing --------------------------------------------------------------------------- */

/* Parser state: what is seen so far, for the checks that need the whole line. */
struct parse {
    struct cli_args *a;
    FILE *err;
    bool help, version;
    int orient_forms; /* ORIENTATION options given */
    bool order_given;
    int tree_moves;  /* --parent and --detach given */
    bool port_given; /* -p/--port: $ORIENT_PORT is then not used, so not checked either */
};

static int usage(struct parse *p, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static int usage(struct parse *p, const char *fmt, ...)
{
    va_list ap;
    fputs("orientctl: ", p->err);
    va_start(ap, fmt);
    vfprintf(p->err, fmt, ap);
    va_end(ap);
    if (p->a->cmd)
        fprintf(p->err, " (see 'orientctl %s --help')\n", p->a->cmd->name);
    else
        fputs(" (see 'orientctl --help')\n", p->err);
    return CLI_EUSAGE;
}

int cli_usage_error(const struct cli_args *args, const char *fmt, ...)
{
    va_list ap;
    fputs("orientctl: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    if (args->cmd)
        fprintf(stderr, " (see 'orientctl %s --help')\n", args->cmd->name);
    else
        fputs(" (see 'orientctl --help')\n", stderr);
    return CLI_EUSAGE;
}

static const struct cli_opt *find_opt(const struct cli_opt *tab, size_t n, const char *name,
                                      uint64_t allowed)
{
    for (size_t i = 0; i < n; i++) {
        const struct cli_opt *o = &tab[i];
        bool match = strcmp(o->long_name, name) == 0 ||
                     (o->short_name && name[0] == '-' && name[1] == o->short_name && !name[2]);
        if (match && (allowed & BIT(o->id)))
            return o;
    }
    return NULL;
}

static bool is_any_command_opt(const char *name)
{
    return find_opt(command_opts, N_ELEMS(command_opts), name, ~UINT64_C(0)) != NULL;
}

static int parse_positive(struct parse *p, const char *opt, const char *s, double max, double *out)
{
    double v;
    if (!args_parse_double(s, &v) || !(v > 0) || v > max)
        return usage(p, "%s: \"%.48s\" is not a number in (0, %g]", opt, s, max);
    *out = v;
    return CLI_OK;
}

static int parse_mode(struct parse *p, const char *s)
{
    if (msg_mode_from_name(s, strlen(s), &p->a->mode))
        return CLI_OK;
    return usage(p, "--mode: \"%.48s\" is not one of snap, follow, interp", s);
}

static int apply_global(struct parse *p, enum cli_opt_id id, const char *v)
{
    struct cli_args *a = p->a;
    uint64_t n;
    switch (id) {
    case OPT_HOST:
        if (*v == '\0')
            return usage(p, "--host: empty host name");
        a->host = v;
        return CLI_OK;
    case OPT_PORT:
        if (!args_parse_u64(v, 1, 65535, &n))
            return usage(p, "--port: \"%.48s\" is not a port number (1..65535)", v);
        a->port = (uint16_t)n;
        p->port_given = true;
        return CLI_OK;
    case OPT_TIMEOUT:
        if (!args_parse_u64(v, 1, 3600000, &n))
            return usage(p, "--timeout: \"%.48s\" is not a number of milliseconds (1..3600000)", v);
        a->timeout_ms = (unsigned)n;
        return CLI_OK;
    case OPT_KEY:
        if (!auth_name_valid(v, strlen(v)))
            return usage(p, "--key: \"%.48s\" is not a key name (1 to %d of A-Z a-z 0-9 _ . -)", v,
                         AUTH_NAME_MAX);
        a->key_name = v;
        return CLI_OK;
    case OPT_KEY_FILE:
        if (*v == '\0')
            return usage(p, "--key-file: empty path");
        a->key_file = v;
        return CLI_OK;
    case OPT_JSON:
        a->json = true;
        return CLI_OK;
    case OPT_VERBOSE:
        a->verbose++;
        return CLI_OK;
    case OPT_HELP:
        p->help = true;
        return CLI_OK;
    case OPT_VERSION:
        p->version = true;
        return CLI_OK;
    default:
        break;
    }
    return usage(p, "internal: unhandled option");
}

static int apply_orient(struct parse *p, enum args_orient_form form, const char *const *vals)
{
    char err[ARGS_ERR_MAX];
    if (p->orient_forms++ > 0)
        return usage(p, "give only one of --quat, --axis-angle, --rotvec, --euler");
    if (!args_orient_numbers(&p->a->orient, form, vals, err, sizeof err))
        return usage(p, "%s", err);
    return CLI_OK;
}

/* --pos or --translate: three finite numbers into a->p, once. */
static int apply_vec3(struct parse *p, const char *opt, const char *const *vals)
{
    struct cli_args *a = p->a;
    double v[3];
    if (a->has_p)
        return usage(p, "give %s only once", opt);
    for (int i = 0; i < 3; i++) {
        if (!args_parse_double(vals[i], &v[i]))
            return usage(p, "%s: \"%.48s\" is not a finite decimal number", opt, vals[i]);
    }
    a->has_p = true;
    a->p = (vec3){v[0], v[1], v[2]};
    return CLI_OK;
}

/* --parent NAME or --detach: one of them, once. NAME is checked with the daemon's rule. */
static int apply_tree_move(struct parse *p, const char *parent)
{
    if (p->tree_moves++ > 0)
        return usage(p, "give only one of --parent and --detach");
    if (parent == NULL) {
        p->a->detach = true;
        return CLI_OK;
    }
    if (!msg_name_valid(parent, strlen(parent)))
        return usage(p, "--parent: \"%.48s\" is not a name: 1 to %d bytes of A-Z a-z 0-9 _ . : / -",
                     parent, MSG_NAME_MAX);
    p->a->parent = parent;
    return CLI_OK;
}

/* --rename FROM=TO: FROM a name prefix (1..64 bytes), TO a prefix that may be empty; whether a
 * renamed name is valid is checked against the recording (replay). */
static int apply_rename(struct parse *p, const char *v)
{
    struct cli_args *a = p->a;
    const char *eq = strchr(v, '=');
    if (a->n_rename == CLI_MAX_RENAMES)
        return usage(p, "--rename: at most %d", CLI_MAX_RENAMES);
    if (eq == NULL || eq == v || eq - v > MSG_NAME_MAX || strlen(eq + 1) > MSG_NAME_MAX)
        return usage(p, "--rename: \"%.48s\" is not FROM=TO (name prefixes of 1 to %d bytes)", v,
                     MSG_NAME_MAX);
    a->rename[a->n_rename++] = v;
    return CLI_OK;
}

static int apply_command_opt(struct parse *p, enum cli_opt_id id, const char *const *vals)
{
    struct cli_args *a = p->a;
    char err[ARGS_ERR_MAX];
    uint64_t n;
    switch (id) {
    case OPT_QUAT:
        return apply_orient(p, ARGS_ORIENT_QUAT, vals);
    case OPT_AXIS_ANGLE:
        return apply_orient(p, ARGS_ORIENT_AXIS_ANGLE, vals);
    case OPT_ROTVEC:
        return apply_orient(p, ARGS_ORIENT_ROTVEC, vals);
    case OPT_EULER3:
        return apply_orient(p, ARGS_ORIENT_EULER, vals);
    case OPT_ORDER:
        p->order_given = true;
        if (!args_euler_order("--order", vals[0], a->orient.order, err, sizeof err))
            return usage(p, "%s", err);
        return CLI_OK;
    case OPT_SHOW_EULER:
        if (!args_euler_order("--euler", vals[0], a->show_euler, err, sizeof err))
            return usage(p, "%s", err);
        return CLI_OK;
    case OPT_DEG:
        a->deg = true;
        a->orient.deg = true;
        return CLI_OK;
    case OPT_MODE:
        return parse_mode(p, vals[0]);
    case OPT_TAU_MS:
        if (!args_parse_setting("--tau-ms", vals[0], MSG_TAU_MS_MAX, false, &a->smoothing.tau,
                                &a->smoothing.tau_ms, err, sizeof err))
            return usage(p, "%s", err);
        return CLI_OK;
    case OPT_DELAY_MS:
        if (!args_parse_setting("--delay-ms", vals[0], MSG_DELAY_MS_MAX, true, &a->smoothing.delay,
                                &a->smoothing.delay_ms, err, sizeof err))
            return usage(p, "%s", err);
        return CLI_OK;
    case OPT_SEQ:
        if (!args_parse_u64(vals[0], 0, UINT32_MAX, &n))
            return usage(p, "--seq: \"%.48s\" is not a number in 0..4294967295", vals[0]);
        a->has_seq = true;
        a->seq = (uint32_t)n;
        return CLI_OK;
    case OPT_LOCAL:
        a->local = true;
        return CLI_OK;
    case OPT_TELEPORT:
        a->teleport = true;
        return CLI_OK;
    case OPT_HZ:
        if (parse_positive(p, "--hz", vals[0], MSG_HZ_MAX, &a->hz) != CLI_OK)
            return CLI_EUSAGE;
        if (a->hz < MSG_HZ_MIN) /* the daemon's floor for a subscription's rate */
            return usage(p, "--hz: \"%.48s\" is below %g", vals[0], MSG_HZ_MIN);
        return CLI_OK;
    case OPT_COUNT:
        if (!args_parse_u64(vals[0], 1, UINT64_MAX, &n))
            return usage(p, "--count: \"%.48s\" is not a positive integer", vals[0]);
        a->count = n;
        return CLI_OK;
    case OPT_DURATION:
        return parse_positive(p, "--duration", vals[0], 1e7, &a->duration);
    case OPT_AXIS:
        for (int i = 0; i < 3; i++) {
            double *dst = i == 0 ? &a->axis.x : i == 1 ? &a->axis.y : &a->axis.z;
            if (!args_parse_double(vals[i], dst))
                return usage(p, "--axis: \"%.48s\" is not a finite decimal number", vals[i]);
        }
        return CLI_OK;
    case OPT_DPS:
        if (!args_parse_double(vals[0], &a->dps))
            return usage(p, "--dps: \"%.48s\" is not a finite decimal number", vals[0]);
        return CLI_OK;
    case OPT_POS:
        return apply_vec3(p, "--pos", vals);
    case OPT_TRANSLATE:
        return apply_vec3(p, "--translate", vals);
    case OPT_PARENT:
        return apply_tree_move(p, vals[0]);
    case OPT_DETACH:
        return apply_tree_move(p, NULL);
    case OPT_VELOCITY:
        a->velocity = true;
        return CLI_OK;
    case OPT_FOLLOW:
        a->follow = true;
        return CLI_OK;
    case OPT_SPEED:
        if (parse_positive(p, "--speed", vals[0], 1000, &a->speed) != CLI_OK)
            return CLI_EUSAGE;
        if (a->speed < 0.001) /* slower would stretch a recording past any timer */
            return usage(p, "--speed: \"%.48s\" is below 0.001", vals[0]);
        return CLI_OK;
    case OPT_LOOP:
        a->loop = true;
        return CLI_OK;
    case OPT_RENAME:
        return apply_rename(p, vals[0]);
    case OPT_CONFIG:
        a->show_config = true;
        return CLI_OK;
    default:
        break;
    }
    return usage(p, "internal: unhandled option");
}

/* One token that starts with '-': a global option, or one of the command's. */
static int parse_option(struct parse *p, int argc, char **argv, int *i)
{
    char name[64];
    const char *arg = argv[*i];
    const char *eq = strncmp(arg, "--", 2) == 0 ? strchr(arg, '=') : NULL;
    size_t len = eq ? (size_t)(eq - arg) : strlen(arg);
    if (len >= sizeof name)
        return usage(p, "unknown option \"%.48s\"", arg);
    memcpy(name, arg, len);
    name[len] = '\0';

    const struct cli_opt *o = find_opt(global_opts, N_ELEMS(global_opts), name, ~UINT64_C(0));
    bool global = o != NULL;
    if (!o && p->a->cmd)
        o = find_opt(command_opts, N_ELEMS(command_opts), name, p->a->cmd->options);
    if (!o) {
        if (!p->a->cmd && is_any_command_opt(name))
            return usage(p, "%s must follow a command", name);
        if (p->a->cmd)
            return usage(p, "%s is not an option of %s", name, p->a->cmd->name);
        return usage(p, "unknown option %s", name);
    }

    const char *vals[4] = {"", "", "", ""}; /* the table gives each option its nargs values */
    int have = 0;
    if (eq) {
        if (o->nargs != 1)
            return usage(p, "%s does not take \"=value\"", name);
        vals[have++] = eq + 1;
    }
    while (have < o->nargs) {
        if (*i + 1 >= argc)
            return usage(p, "%s needs %d value%s", name, o->nargs, o->nargs > 1 ? "s" : "");
        vals[have++] = argv[++*i];
    }
    return global ? apply_global(p, o->id, vals[0]) : apply_command_opt(p, o->id, vals);
}

static bool looks_like_number(const char *s)
{
    double v;
    return args_parse_double(s, &v);
}

static void set_defaults(struct cli_args *a)
{
    memset(a, 0, sizeof *a);
    a->host = CLI_DEFAULT_HOST;
    a->port = CLI_DEFAULT_PORT;
    a->timeout_ms = CLI_DEFAULT_TIMEOUT_MS;
    a->speed = 1.0;
    memcpy(a->orient.order, "ZYX", 4);
}

/* $ORIENT_PORT, once the command line is read and a command will run without -p: a bad value
 * is an error only where it would be used (not for --help, --version or with -p). */
static int apply_env_port(struct parse *p, const char *env_port)
{
    uint64_t n;
    if (p->port_given || !env_port || !*env_port)
        return CLI_OK;
    if (!args_parse_u64(env_port, 1, 65535, &n))
        return usage(p, "ORIENT_PORT=\"%.48s\" is not a port number (1..65535)", env_port);
    p->a->port = (uint16_t)n;
    return CLI_OK;
}

/* The checks that need the whole command line. */
static int check_complete(struct parse *p)
{
    struct cli_args *a = p->a;
    const struct cli_command *c = a->cmd;
    if (a->npos < c->min_pos)
        return usage(p, "%s: missing argument; usage: orientctl %s", c->name, c->synopsis);
    /* The daemon's own check (proto/msg.h), before anything is sent. */
    for (int i = 0; i < c->n_names; i++) {
        const char *what = c->n_names == 1 ? "NAME" : i == 0 ? "FROM" : "TO"; /* tf FROM TO */
        if (strlen(a->pos[i]) > MSG_NAME_MAX)
            return usage(p, "%s is longer than %d bytes", what, MSG_NAME_MAX);
        if (!msg_name_valid(a->pos[i], strlen(a->pos[i])))
            return usage(p, "%s \"%.48s\" is not a name: 1 to %d bytes of A-Z a-z 0-9 _ . : / -",
                         what, a->pos[i], MSG_NAME_MAX);
    }
    if (c->options & BIT(OPT_QUAT)) {
        /* An update may leave the orientation as it is when it moves the object. */
        if (a->orient.form == ARGS_ORIENT_NONE && !a->has_p && !a->parent && !a->detach)
            return usage(p,
                         "%s needs an orientation (--quat, --axis-angle, --rotvec or --euler), "
                         "%s, --parent or --detach",
                         c->name, c->options & BIT(OPT_POS) ? "--pos" : "--translate");
        if (p->order_given && a->orient.form != ARGS_ORIENT_EULER)
            return usage(p, "--order goes with --euler");
    }
    if ((c->options & BIT(OPT_FOLLOW)) && !a->follow &&
        (a->hz > 0 || a->count > 0 || a->duration > 0))
        return usage(p, "--hz, --count and --duration go with --follow");
    if (c->options & BIT(OPT_AXIS)) {
        if (vec3_norm(a->axis) == 0.0)
            return usage(p, "spin needs --axis X Y Z with a non-zero axis");
        if (a->dps == 0.0)
            return usage(p, "spin needs --dps RATE (degrees per second, non-zero)");
    }
    return CLI_OK;
}

int cli_parse(int argc, char **argv, const struct cli_env *env, struct cli_args *out,
              FILE *out_stream, FILE *err_stream)
{
    struct parse p = {.a = out, .err = err_stream};
    static const struct cli_env none;
    const char *env_port;
    if (env == NULL)
        env = &none;
    env_port = env->port;
    set_defaults(out);
    if (env->host && *env->host) /* a default that -H replaces; resolving it checks it */
        out->host = env->host;
    if (env->key && *env->key) /* checked when used, like the others */
        out->key_name = env->key;
    if (env->key_file && *env->key_file)
        out->key_file = env->key_file;
    int rc = CLI_OK;
    bool opts_done = false;
    for (int i = 1; rc == CLI_OK && i < argc; i++) {
        const char *arg = argv[i];
        if (!opts_done && strcmp(arg, "--") == 0) {
            opts_done = true;
        } else if (!opts_done && arg[0] == '-' && arg[1] && !looks_like_number(arg)) {
            rc = parse_option(&p, argc, argv, &i);
        } else if (!out->cmd) {
            if (strcmp(arg, "help") == 0) {
                p.help = true;
                if (i + 1 < argc && !(out->cmd = find_command(argv[i + 1])))
                    return usage(&p, "unknown command \"%.48s\"", argv[i + 1]);
                break;
            }
            out->cmd = find_command(arg);
            if (!out->cmd)
                return usage(&p, "unknown command \"%.48s\"", arg);
        } else if (out->npos >= out->cmd->max_pos) {
            return usage(&p, "%s: too many arguments (\"%.48s\"); usage: orientctl %s",
                         out->cmd->name, arg, out->cmd->synopsis);
        } else {
            out->pos[out->npos++] = arg;
        }
    }
    if (rc != CLI_OK)
        return rc;
    if (p.help) {
        if (out->cmd)
            print_command_help(out_stream, out->cmd);
        else
            print_general_help(out_stream);
        out->cmd = NULL;
        return CLI_OK;
    }
    if (p.version) {
        fprintf(out_stream, "orientctl %s\n", ORIENT_VERSION);
        out->cmd = NULL;
        return CLI_OK;
    }
    if (!out->cmd)
        return usage(&p, "no command given");
    rc = check_complete(&p);
    return rc == CLI_OK ? apply_env_port(&p, env_port) : rc;
}

int cli_run(const struct cli_args *args)
{
    return args->cmd->run(args);
}

/* The key the options name, from its file: the line of that name, or the only line when no
 * name is given. CLI_OK with *entry filled, or CLI_EUSAGE after saying why. */
static int load_key(const struct cli_args *a, struct keyfile_entry *entry)
{
    struct keyfile_entry *e;
    size_t n;
    char err[KEYFILE_ERR_MAX];
    if (a->key_file == NULL) {
        fprintf(stderr, "orientctl: --key %s needs --key-file FILE (or $ORIENT_KEY_FILE)\n",
                a->key_name);
        return CLI_EUSAGE;
    }
    if (keyfile_load(a->key_file, &e, &n, err, sizeof err) != 0) {
        fprintf(stderr, "orientctl: --key-file %s\n", err);
        return CLI_EUSAGE;
    }
    int rc = CLI_EUSAGE;
    for (size_t i = 0; i < n; i++) {
        if (a->key_name ? strcmp(e[i].name, a->key_name) == 0 : n == 1) {
            *entry = e[i];
            rc = CLI_OK;
        }
    }
    if (rc != CLI_OK)
        fprintf(stderr, "orientctl: --key-file %s: %s\n", a->key_file,
                a->key_name ? "no key of that name" : "holds several keys: name one with --key");
    keyfile_free(e, n);
    return rc;
}

int cli_connect(const struct cli_args *a, struct conn *c)
{
    struct keyfile_entry key;
    bool keyed = a->key_name != NULL || a->key_file != NULL;
    if (keyed) {
        int rc = load_key(a, &key);
        if (rc != CLI_OK) {
            memset(c, 0, sizeof *c); /* conn_close has nothing to close */
            return rc;
        }
    }
    int rc = conn_open(c, a->host, a->port, a->timeout_ms);
    if (rc != 0) {
        report_open_failed(c, a->host, a->port, rc);
        sodium_memzero(&key, sizeof key);
        return CLI_ENOREPLY;
    }
    report_trace(c, &a->verbose);
    if (keyed) {
        conn_set_key(c, key.name, key.secret);
        sodium_memzero(&key, sizeof key);
    }
    return CLI_OK;
}
