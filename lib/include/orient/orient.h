/* orient/orient.h: liborient, the C client of orientd (docs/PROTOCOL.md is the wire contract).
 *
 * A client is one UDP socket to one orientd. It publishes poses (orient_set, orient_rotate,
 * orient_delete, batches of them in one datagram), asks for one (orient_get, orient_lookup:
 * blocking, up to the timeout), and subscribes: the state frames that follow are assembled by
 * tick into a world of poses that orient_find, orient_foreach and the change callback read.
 * The cookie handshake, request padding, signing with a key, ids, retries, renewals, parts,
 * keyframes and deltas, removals and daemon restarts are done inside.
 *
 * Loop-agnostic and non-blocking. The library never starts a thread and never blocks, except in
 * the calls marked BLOCKING, which wait at most the client's timeout (orient_options.timeout_ms)
 * per request, and orient_poll, which waits at most its timeout_ms. Progress (receiving,
 * renewing, assembling) happens only inside a call into the client: call orient_poll(c, 0)
 * once per frame of a game loop, or wait for orient_fd(c) to be readable (poll, epoll, select)
 * or orient_timeout(c) to pass and then call orient_poll(c, 0); <orient/orient_uv.h> does that
 * on a libuv loop.
 *
 * Errors are negative ints, 0 is success (a few calls return a count >= 0): libuv's codes
 * where they fit (ORIENT_EINVAL is UV_EINVAL, ...), and the daemon's error codes as
 * ORIENT_E<CODE> in [ORIENT_EDAEMON_LAST, ORIENT_EDAEMON_FIRST]. orient_strerror names any of
 * them; orient_last_detail gives the daemon's own words for the last error reply.
 *
 * Threads: a client may be used from one thread at a time (no call may overlap another on the
 * same client); different clients are independent. Callbacks run inside the call that
 * delivers them (orient_poll, or a BLOCKING call), on the caller's thread; they must not close
 * the client.
 *
 * Memory: orient_open allocates the client and orient_close frees it with everything it owns.
 * Strings and arrays passed in are copied before the call returns. Pointers handed out (the
 * world's poses, names, their parent strings) are borrowed: valid until the next call that runs
 * the client (orient_poll, a BLOCKING call, orient_subscribe, orient_close). */
#ifndef ORIENT_ORIENT_H
#define ORIENT_ORIENT_H

#include <stddef.h>
#include <stdint.h>

#include "quat.h" /* quaternion mathematics: quat, vec3, quat_mul, quat_slerp, ... */

#ifdef __cplusplus
extern "C" {
#endif

/* Symbols of the shared library: only the orient_* functions here (and quat.h's) are exported. */
#define ORIENT_EXTERN __attribute__((visibility("default")))

/* ---- Version and limits ---------------------------------------------------------------- */

/* The library's version; the shared library's soname carries the major number. */
#define ORIENT_VERSION_MAJOR 0
#define ORIENT_VERSION_MINOR 1
#define ORIENT_VERSION_PATCH 0
/* "0.1.0": the version of the library actually linked. */
ORIENT_EXTERN const char *orient_version(void);

/* Object names: 1..64 bytes of [A-Za-z0-9_.:/-] (anything else is ORIENT_EBAD_NAME, caught
 * before sending). */
#define ORIENT_NAME_MAX 64
/* Globs per subscription (each 1..128 bytes of printable ASCII, fnmatch syntax). */
#define ORIENT_GLOBS_MAX 16
/* orientd's port unless told otherwise. */
#define ORIENT_DEFAULT_PORT "47800"
/* The default timeout of a BLOCKING call's request (ms): loopback answers in well under 1 ms,
 * a LAN in a few; a lost datagram is resent within this time. */
#define ORIENT_TIMEOUT_MS_DEFAULT 1000
/* The largest batch datagram (bytes): orientd's default --max-request, the largest UDP
 * datagram. Over the internet use about 1200 (orient_options.batch_bytes): a fragmented
 * datagram is lost whole when one fragment is. */
#define ORIENT_BATCH_BYTES_DEFAULT 65507
/* A key's secret is 32 bytes (64 hex digits in a key file). */
#define ORIENT_SECRET_BYTES 32
/* The ranges of an object's own smoothing settings (orient_update.tau_ms and delay_ms, in ms):
 * those of the daemon's --smoothing-ms and --interp-delay-ms. */
#define ORIENT_TAU_MS_MAX   3600000
#define ORIENT_DELAY_MS_MAX 60000

/* ---- Errors ---------------------------------------------------------------------------- */

/* X(NAME, value, text): the errors of the library itself. The values are libuv's (on Linux,
 * minus errno); other libuv errors (a socket's) may come back as they are, and orient_strerror
 * names them too. */
#define ORIENT_ERRNO_MAP(X)                                                                        \
    X(EINVAL, -22, "invalid argument")                                                             \
    X(ENOMEM, -12, "out of memory")                                                                \
    X(ETIMEDOUT, -110, "no answer from orientd within the timeout")                                \
    X(ECONNREFUSED, -111, "orientd is not listening there (port unreachable)")                     \
    X(EAGAIN, -11, "the socket's send buffer is full; the datagram was not sent")                  \
    X(ENOENT, -2, "no such object in the world state")                                             \
    X(EMSGSIZE, -90, "the request does not fit one datagram")                                      \
    X(EPROTO, -71, "orientd answered something unexpected")                                        \
    X(ENOTCONN, -107, "not subscribed")                                                            \
    X(EALREADY, -114, "a batch is already open")                                                   \
    X(EAI_NONAME, -3008, "unknown host")

enum {
#define ORIENT_X_ENUM(name, value, text) ORIENT_##name = (value),
    ORIENT_ERRNO_MAP(ORIENT_X_ENUM)
#undef ORIENT_X_ENUM
};

/* X(NAME, wire code): the daemon's error codes (PROTOCOL.md "Error codes"), in the order of its
 * table, as ORIENT_E<NAME> = ORIENT_EDAEMON - position (from 1): ORIENT_EBAD_JSON is -5001. A
 * code this library does not know (a newer daemon's) comes back as ORIENT_EINTERNAL. */
#define ORIENT_EDAEMON (-5000)
#define ORIENT_DAEMON_ERRORS(X)                                                                    \
    X(BAD_JSON, "bad_json")                                                                        \
    X(NOT_OBJECT, "not_object")                                                                    \
    X(UNKNOWN_OP, "unknown_op")                                                                    \
    X(MISSING_FIELD, "missing_field")                                                              \
    X(BAD_TYPE, "bad_type")                                                                        \
    X(BAD_VALUE, "bad_value")                                                                      \
    X(BAD_STRING, "bad_string")                                                                    \
    X(BAD_NAME, "bad_name")                                                                        \
    X(BAD_ORIENTATION, "bad_orientation")                                                          \
    X(NON_FINITE, "non_finite")                                                                    \
    X(ZERO_QUATERNION, "zero_quaternion")                                                          \
    X(BAD_ORDER, "bad_order")                                                                      \
    X(DUPLICATE_KEY, "duplicate_key")                                                              \
    X(TOO_LARGE, "too_large")                                                                      \
    X(STALE, "stale")                                                                              \
    X(UNKNOWN_NAME, "unknown_name")                                                                \
    X(CYCLE, "cycle")                                                                              \
    X(TOO_DEEP, "too_deep")                                                                        \
    X(TOO_MANY_OBJECTS, "too_many_objects")                                                        \
    X(TOO_MANY_SUBSCRIBERS, "too_many_subscribers")                                                \
    X(RATE_LIMITED, "rate_limited")                                                                \
    X(BAD_COOKIE, "bad_cookie")                                                                    \
    X(BAD_AUTH, "bad_auth")                                                                        \
    X(REPLAYED, "replayed")                                                                        \
    X(FORBIDDEN, "forbidden")                                                                      \
    X(INTERNAL, "internal")

/* The position of each code in the table (from 1), then the error values. */
enum orient_daemon_pos_ {
    ORIENT_DPOS_NONE_ = 0,
#define ORIENT_X_ENUM(name, code) ORIENT_DPOS_##name,
    ORIENT_DAEMON_ERRORS(ORIENT_X_ENUM)
#undef ORIENT_X_ENUM
        ORIENT_DPOS_END_
};
enum {
#define ORIENT_X_ENUM(name, code) ORIENT_E##name = ORIENT_EDAEMON - ORIENT_DPOS_##name,
    ORIENT_DAEMON_ERRORS(ORIENT_X_ENUM)
#undef ORIENT_X_ENUM
};
/* The daemon's codes are the ints in [ORIENT_EDAEMON_LAST, ORIENT_EDAEMON_FIRST]. */
#define ORIENT_EDAEMON_FIRST (ORIENT_EDAEMON - 1)
#define ORIENT_EDAEMON_LAST  (ORIENT_EDAEMON - (ORIENT_DPOS_END_ - 1))

/* A static English text for any error value: the library's, the daemon's (its wire code and
 * what it means, e.g. "unknown_name: a name (or parent, from, to) that does not exist"), libuv's;
 * "success" for 0, "unknown error" otherwise. Never NULL; thread-safe. */
ORIENT_EXTERN const char *orient_strerror(int err);
/* The daemon's wire code for an ORIENT_E<CODE> ("unknown_name"), NULL for any other value. */
ORIENT_EXTERN const char *orient_err_code(int err);

/* ---- Types ----------------------------------------------------------------------------- */

typedef struct orient_client orient_client;

/* orient_pose.flags: which fields mean something. */
enum {
    ORIENT_POSE_P = 1 << 0,        /* p is given (received: the frame carried a position) */
    ORIENT_POSE_PARENT = 1 << 1,   /* parent is given: a name, or NULL for a root */
    ORIENT_POSE_VELOCITY = 1 << 2, /* omega and vel are given (received: the object moves) */
    ORIENT_POSE_NO_Q = 1 << 3      /* orient_set only: leave the orientation as it is */
};

/* A pose. q is a unit quaternion [w,x,y,z], scalar first (scipy's as_quat() is x,y,z,w);
 * p a position in metres; omega an angular velocity (rad/s, axis times speed) and vel a linear
 * one (m/s). Received poses are world poses (or local ones with ORIENT_SUB_LOCAL), with parent
 * the parent's name or NULL for a root (in world deltas the last one known), p the origin
 * when the frame carried none, omega and vel zero unless ORIENT_POSE_VELOCITY. */
typedef struct orient_pose {
    double q[4];
    double p[3];
    const char *parent; /* NUL-terminated; borrowed (see Memory above) */
    double omega[3];
    double vel[3];
    unsigned flags; /* ORIENT_POSE_* */
} orient_pose;

/* The smoothing mode an update asks for (PROTOCOL.md "Modes"); DEFAULT: the object's, else the
 * daemon's --mode. */
enum orient_mode {
    ORIENT_MODE_DEFAULT = 0,
    ORIENT_MODE_SNAP,
    ORIENT_MODE_FOLLOW,
    ORIENT_MODE_INTERP
};

/* One of an object's own smoothing settings (PROTOCOL.md "set": "tau_ms" and "delay_ms"):
 * follow's time constant tau, and interp's delay. Like the mode they stay with the object until
 * an update changes them. */
enum orient_setting {
    ORIENT_SETTING_VALUE = 0, /* its own number of milliseconds (tau_ms, delay_ms) */
    ORIENT_SETTING_DAEMON,    /* none of its own: the daemon's --smoothing-ms or
                                 --interp-delay-ms (sent as null: back to the daemon's) */
    ORIENT_SETTING_AUTO       /* delay only: the adaptive delay ("auto") */
};

/* orient_update.flags. */
enum {
    ORIENT_UPDATE_SEQ = 1 << 0,      /* seq is given: late and repeated updates are dropped */
    ORIENT_UPDATE_T = 1 << 1,        /* t is given: the sender's clock (s), for interp mode */
    ORIENT_UPDATE_TELEPORT = 1 << 2, /* jump: the broadcast pose becomes the target at once */
    ORIENT_UPDATE_LOCAL = 1 << 3,    /* orient_rotate: in the object's own axes, not its frame's */
    ORIENT_UPDATE_DP = 1 << 4,       /* orient_rotate: dp is a translation (m) */
    ORIENT_UPDATE_ACK = 1 << 5,      /* BLOCKING: wait for the daemon's ack (or error) */
    ORIENT_UPDATE_TAU = 1 << 6,      /* tau and tau_ms are given: the object's own follow tau */
    ORIENT_UPDATE_DELAY = 1 << 7     /* delay and delay_ms are given: its own interp delay */
};

/* What an update asks for beyond the pose; NULL where one is taken means all zero. Without
 * ORIENT_UPDATE_TAU (ORIENT_UPDATE_DELAY) the object keeps the tau (delay) it has. */
struct orient_update {
    unsigned flags; /* ORIENT_UPDATE_* */
    uint32_t seq;   /* with ORIENT_UPDATE_SEQ: per name and sender, +1 per update (RFC 1982) */
    double t;       /* with ORIENT_UPDATE_T: seconds, any origin, finite */
    enum orient_mode mode;
    double dp[3]; /* with ORIENT_UPDATE_DP (orient_rotate) */
    /* With ORIENT_UPDATE_TAU: tau VALUE (the zero value), tau_ms in 0..ORIENT_TAU_MS_MAX
     * (follow's time constant for this object; 0 reaches the target at the next tick), or DAEMON
     * (back to the daemon's); AUTO is ORIENT_EINVAL. */
    enum orient_setting tau;
    double tau_ms;
    /* With ORIENT_UPDATE_DELAY: delay VALUE, delay_ms in 0..ORIENT_DELAY_MS_MAX (interp's delay
     * for this object), AUTO (the adaptive delay) or DAEMON (back to the daemon's). */
    enum orient_setting delay;
    double delay_ms;
};

/* How orient_open sets the client up: orient_options_init fills the defaults, then change what
 * you need (fields may be added in later versions: always start from orient_options_init). */
struct orient_options {
    unsigned timeout_ms; /* per request of a BLOCKING call; default ORIENT_TIMEOUT_MS_DEFAULT */
    /* Authentication (PROTOCOL.md "Authentication"): sign every request with a key, either
     * key_name with its 32-byte key_secret, or a key file (readable by its owner only) with
     * key_name naming the key (NULL: the file must hold exactly one). All NULL: unsigned. */
    const char *key_name;
    const uint8_t *key_secret;
    const char *key_file;
    size_t batch_bytes; /* largest batch datagram; default ORIENT_BATCH_BYTES_DEFAULT */
};

/* orient_subscribe_ex flags. */
enum {
    ORIENT_SUB_LOCAL = 1 << 0,    /* local poses, each with its parent, instead of world poses */
    ORIENT_SUB_VELOCITY = 1 << 1, /* frames carry omega and vel of moving objects */
    /* The raw tap instead of frames (PROTOCOL.md "tap"; admin with --keys): every update the
     * daemon applies, the moment it applies it, to orient_on_tap's callback. The world stays
     * empty. Alone: with hz or another flag it is ORIENT_EINVAL; a daemon that does not tap
     * (an older one) is ORIENT_EPROTO. */
    ORIENT_SUB_TAP = 1 << 2
};

/* A tap entry's kind, and orient_tap_entry.flags. */
enum orient_tap_kind { ORIENT_TAP_SET = 1, ORIENT_TAP_ROTATE, ORIENT_TAP_DELETE };
enum {
    ORIENT_TAP_P = 1 << 0,        /* p is given (the object has a position) */
    ORIENT_TAP_SEQ = 1 << 1,      /* the sender sent seq */
    ORIENT_TAP_T = 1 << 2,        /* the sender sent t */
    ORIENT_TAP_TELEPORT = 1 << 3, /* the update teleported */
    ORIENT_TAP_KEY = 1 << 4       /* it was signed: key names the key */
};

/* One update the daemon applied, as a tap tells it. For SET and ROTATE: q and p are the local
 * target it made (a rotate's composition; a set of them reproduces it), parent the parent after
 * it (NULL: a root), mode the object's, tau and delay its own smoothing settings after it
 * (VALUE with tau_ms, delay_ms; AUTO; DAEMON where it has none of its own: a set of them, DAEMON
 * as such, reproduces its settings too). seq and t as the sender sent them; at the sample time
 * and arrival the arrival, both on the daemon's clock (s); source "host:port"; dropped: entries
 * the daemon's --tap-rate lost just before this one. Strings are borrowed for the call. */
typedef struct orient_tap_entry {
    enum orient_tap_kind kind;
    const char *name;
    double q[4];
    double p[3];
    const char *parent;
    enum orient_mode mode;
    unsigned flags; /* ORIENT_TAP_* */
    uint32_t seq;
    double t, at, arrival;
    const char *source;
    const char *key;
    uint64_t dropped;
    enum orient_setting tau, delay; /* DAEMON for a DELETE */
    double tau_ms, delay_ms;        /* with VALUE (ms); 0 otherwise */
} orient_tap_entry;

/* One object as the daemon holds it now (orient_get_info; PROTOCOL.md "get"). Local poses are
 * in the parent's frame (the world's for a root). From a daemon older than the objects' own
 * smoothing, tau_ms and delay_ms are NaN too. */
typedef struct orient_object_info {
    /* what orient_get gives: the broadcast world pose, parent (borrowed, see Memory) and world
     * velocities (flags ORIENT_POSE_P | ORIENT_POSE_PARENT | ORIENT_POSE_VELOCITY) */
    orient_pose world;
    double q[4], p[3];             /* the broadcast (smoothed) local pose */
    double target[4], target_p[3]; /* the target local pose: what updates last made */
    uint32_t children;             /* objects whose parent it is */
    double age;                    /* seconds since its last update */
    uint64_t updates;              /* updates applied to it */
    enum orient_mode mode;         /* its mode (DEFAULT only if the daemon did not say) */
    double tau_ms; /* follow's time constant in effect: its own, or --smoothing-ms */
    /* interp's delay in effect now (ms): its own, --interp-delay-ms, or with delay_auto where
     * the adaptive delay stands at the moment */
    double delay_ms;
    int delay_auto; /* non-zero: the delay adapts (its own "auto", or --interp-delay-ms auto) */
    /* with delay_auto, once measured: the estimator's sample interval and arrival spread (ms);
     * NaN otherwise */
    double interval_ms, spread_ms;
} orient_object_info;

/* One assembled state frame, as orient_frame_cb is told of it. */
typedef struct orient_frame {
    uint64_t tick;    /* the daemon's tick */
    double t;         /* the daemon's clock at that tick (s) */
    int full;         /* a keyframe */
    int complete;     /* every part arrived (a complete keyframe resets the world) */
    unsigned parts;   /* parts in all */
    unsigned missing; /* parts lost: their objects kept their previous state */
    size_t objects;   /* entries applied */
    size_t removed;   /* objects removed by it */
} orient_frame;

/* Counters of a client since orient_open (orient_counters). */
typedef struct orient_counters {
    uint64_t frames;      /* frames assembled and applied (complete or given up) */
    uint64_t parts_lost;  /* parts of given-up frames that never came */
    uint64_t frames_lost; /* frames whose tick never came at all (gaps larger than `every`) */
    uint64_t late;        /* datagrams that came after a newer frame was applied */
    uint64_t stale;       /* datagrams older than the last complete keyframe, ignored */
    uint64_t renewals;    /* subscription renewals sent */
    uint64_t restarts;    /* daemon restarts seen (its ticks started over) */
    uint64_t errors;      /* error datagrams that answered nothing (a bounced update, ...) */
} orient_counters;

/* A frame was applied to the world (called from orient_poll, for each frame in tick order). */
typedef void (*orient_frame_cb)(orient_client *c, const orient_frame *f, void *data);
/* An object of the world changed (pose: its new state) or was removed (pose NULL). name and
 * pose are borrowed for the call. Called for each change as its frame is applied. */
typedef void (*orient_change_cb)(orient_client *c, const char *name, const orient_pose *pose,
                                 void *data);
/* A tap entry arrived (called from orient_poll, in the order they came). */
typedef void (*orient_tap_cb)(orient_client *c, const orient_tap_entry *e, void *data);
/* orient_foreach's visitor: return 0 to go on, anything else to stop (orient_foreach returns
 * it). */
typedef int (*orient_visit_cb)(const char *name, const orient_pose *pose, void *data);

/* ---- Lifecycle ------------------------------------------------------------------------- */

/* Fills o with the defaults. */
ORIENT_EXTERN void orient_options_init(struct orient_options *o);

/* Opens a client of the orientd at host (a name, an IPv4 or IPv6 address, "[::1]" accepted;
 * NULL: "127.0.0.1") and port (a number as text; NULL: ORIENT_DEFAULT_PORT). opt may be NULL
 * (the defaults). Resolving the name may block as getaddrinfo does. Sends nothing. Returns the
 * client, or NULL with *err (err may be NULL) set: ORIENT_EINVAL (a bad port, key or option),
 * ORIENT_EAI_NONAME and other resolver errors, ORIENT_ENOMEM, a socket error. A key file that
 * cannot be used is ORIENT_EINVAL. */
ORIENT_EXTERN orient_client *orient_open(const char *host, const char *port,
                                         const struct orient_options *opt, int *err);

/* Closes the client: unsubscribes if subscribed (one datagram, no wait), frees everything,
 * wipes the key. Accepts NULL. After orient_uv_start, call orient_uv_stop first. */
ORIENT_EXTERN void orient_close(orient_client *c);

/* ---- Publishing ------------------------------------------------------------------------ */

/* Sets the object's target pose (creating it if new): q (normalized by the daemon) unless
 * ORIENT_POSE_NO_Q, p with ORIENT_POSE_P, a move in the tree with ORIENT_POSE_PARENT (attach
 * to pose->parent, or detach with NULL, keeping the world pose). omega and vel are not sent
 * (the daemon derives them). u may be NULL. Sends one datagram and returns 0 (fire and forget:
 * the daemon answers only errors, which orient_poll counts in errors), or with
 * ORIENT_UPDATE_ACK waits for the answer (BLOCKING) and returns 0 or the daemon's error
 * (ORIENT_ESTALE, ORIENT_EUNKNOWN_NAME for a parent that does not exist, ...). Bad input is
 * caught before anything is sent: ORIENT_EBAD_NAME for a name (or parent), ORIENT_EINVAL for a
 * NULL argument or a mode or setting that is not one (tau AUTO), ORIENT_ENON_FINITE for a NaN or
 * infinite number, ORIENT_EBAD_VALUE for a tau_ms or delay_ms out of its range,
 * ORIENT_EZERO_QUATERNION, ORIENT_EMISSING_FIELD for nothing to set (ORIENT_POSE_NO_Q alone:
 * the smoothing settings go with a pose, as mode does). In a batch (orient_batch_begin) the
 * update joins the batch instead (no ack of its own). */
ORIENT_EXTERN int orient_set(orient_client *c, const char *name, const orient_pose *pose,
                             const struct orient_update *u);

/* Composes the delta rotation dq [w,x,y,z] onto the object's target: in the frame its pose is
 * in (target = dq * target), or in its own axes with ORIENT_UPDATE_LOCAL (target * dq); dq
 * may be NULL for a translation alone (ORIENT_UPDATE_DP, u->dp in metres). Returns as
 * orient_set. Without ORIENT_UPDATE_SEQ a resent rotate composes twice: UDP does not resend by
 * itself, and neither does this call. */
ORIENT_EXTERN int orient_rotate(orient_client *c, const char *name, const double dq[4],
                                const struct orient_update *u);

/* Deletes the object (its children become roots where they are). Fire and forget: returns 0
 * once sent, or ORIENT_EBAD_NAME, ORIENT_EINVAL. In a batch, joins the batch. */
ORIENT_EXTERN int orient_delete(orient_client *c, const char *name);

/* Opens a batch: the orient_set, orient_rotate and orient_delete calls that follow are
 * collected and sent together, in order, as one datagram each time one is full
 * (orient_options.batch_bytes) and at orient_batch_end: one game tick, one datagram. flags may
 * be ORIENT_UPDATE_ACK: each batch datagram then waits for its ack (BLOCKING), and
 * orient_batch_end returns the first item's failure. Returns 0, or ORIENT_EALREADY if a batch
 * is open. */
ORIENT_EXTERN int orient_batch_begin(orient_client *c, unsigned flags);

/* Sends what the batch holds (nothing if empty) and closes it. Returns the number of items
 * sent (>= 0), or a negative error: a send that failed (ORIENT_EAGAIN: the socket buffer is
 * full), with ORIENT_UPDATE_ACK the daemon's code for the first item that failed (all others
 * still applied). ORIENT_EINVAL if no batch is open. */
ORIENT_EXTERN int orient_batch_end(orient_client *c);

/* ---- Asking (BLOCKING) ----------------------------------------------------------------- */

/* The object's pose as the daemon broadcasts it now: its world pose with its parent, world
 * velocities (ORIENT_POSE_P | ORIENT_POSE_PARENT | ORIENT_POSE_VELOCITY). out->parent points
 * into the client (see Memory). BLOCKING. 0, ORIENT_EUNKNOWN_NAME, ORIENT_ETIMEDOUT,
 * ORIENT_EFORBIDDEN, ... */
ORIENT_EXTERN int orient_get(orient_client *c, const char *name, orient_pose *out);

/* Everything the daemon says of the object (orient_object_info): its poses, place in the tree,
 * motion, mode, and the smoothing in effect. out->world.parent points into the client (see
 * Memory). BLOCKING. 0, ORIENT_EINVAL (out or name NULL), ORIENT_EBAD_NAME,
 * ORIENT_EUNKNOWN_NAME, ORIENT_ETIMEDOUT, ORIENT_EFORBIDDEN, ... */
ORIENT_EXTERN int orient_get_info(orient_client *c, const char *name, orient_object_info *out);

/* The pose of `to` in the frame of `from`, as tf2's lookupTransform (q and p; flags
 * ORIENT_POSE_P). BLOCKING. 0, ORIENT_EUNKNOWN_NAME, ORIENT_ETIMEDOUT, ... */
ORIENT_EXTERN int orient_lookup(orient_client *c, const char *from, const char *to,
                                orient_pose *out);

/* Measures the round trip to the daemon (rtt_s, may be NULL) and reads its clock (daemon_t, s;
 * may be NULL). BLOCKING. 0 or ORIENT_ETIMEDOUT, ORIENT_ECONNREFUSED. */
ORIENT_EXTERN int orient_ping(orient_client *c, double *rtt_s, double *daemon_t);

/* ---- Subscribing ----------------------------------------------------------------------- */

/* Subscribes to the objects whose names match any of the n globs (n 0: every object; at most
 * ORIENT_GLOBS_MAX) at hz frames a second (0: the daemon's tick rate; else 0.1..1000). Replaces
 * any earlier subscription of this client and empties the world. BLOCKING until the daemon
 * grants it: 0, or ORIENT_EINVAL (a bad glob, n or hz), ORIENT_ETOO_MANY_SUBSCRIBERS,
 * ORIENT_EFORBIDDEN, ORIENT_ETIMEDOUT. From then on orient_poll renews it before it expires,
 * at once when nothing has arrived for a while (3 frame intervals, at least 0.5 s), and after a
 * daemon restart, without the caller doing anything. */
ORIENT_EXTERN int orient_subscribe(orient_client *c, const char *const *globs, size_t n, double hz);
/* As orient_subscribe, with ORIENT_SUB_* flags (local poses, velocities, or the raw tap). */
ORIENT_EXTERN int orient_subscribe_ex(orient_client *c, const char *const *globs, size_t n,
                                      double hz, unsigned flags);

/* Ends the subscription: one unsubscribe, not waited for; the world stays as it was. 0 or
 * ORIENT_ENOTCONN. */
ORIENT_EXTERN int orient_unsubscribe(orient_client *c);

/* The descriptor to wait on for readability (poll, epoll, select; never read it yourself):
 * readable when orient_poll has something to do. Together with orient_timeout. Stays the same
 * for the client's life. */
ORIENT_EXTERN int orient_fd(orient_client *c);

/* Milliseconds until orient_poll has work that no datagram announces (a renewal, a frame to
 * give up on); -1 for none. */
ORIENT_EXTERN int orient_timeout(orient_client *c);

/* Does the client's work: receives what arrived, renews, answers challenges, assembles frames
 * by tick and applies them to the world (calling the frame and change callbacks). Waits at
 * most timeout_ms (0: never waits; -1: until a frame) for at least one frame (or tap entry),
 * and returns the number of frames applied, or of tap entries delivered (>= 0). A renewal the
 * daemon refused (ORIENT_EFORBIDDEN after a key change, ORIENT_ETOO_MANY_SUBSCRIBERS after a
 * restart) is returned once as a negative error; it is tried again a second later. Assembly: a
 * tick's parts are applied together, in tick order; a part still missing when a newer frame is
 * complete, or after 2 frame intervals (at least 0.2 s), is given up: its objects keep their
 * previous state, and it is counted (parts_lost). A late datagram changes only the objects no newer
 * frame described; a complete keyframe is the whole world (objects it does not list are removed).
 */
ORIENT_EXTERN int orient_poll(orient_client *c, int timeout_ms);

/* Calls cb for each frame applied (NULL: none). */
ORIENT_EXTERN void orient_on_frame(orient_client *c, orient_frame_cb cb, void *data);
/* Calls cb for each object changed or removed (NULL: none). */
ORIENT_EXTERN void orient_on_change(orient_client *c, orient_change_cb cb, void *data);
/* Calls cb for each entry of a tap (ORIENT_SUB_TAP; NULL: none). */
ORIENT_EXTERN void orient_on_tap(orient_client *c, orient_tap_cb cb, void *data);

/* ---- The world state (the subscriber's) ------------------------------------------------ */

/* The object's pose as the frames last described it, or NULL if the world has none of that
 * name. Borrowed (see Memory). O(1). */
ORIENT_EXTERN const orient_pose *orient_find(orient_client *c, const char *name);

/* Calls cb for each object of the world, in no particular order; returns 0, or the first
 * non-zero value cb returned (it stops there). cb must not call into the client. */
ORIENT_EXTERN int orient_foreach(orient_client *c, orient_visit_cb cb, void *data);

/* The number of objects in the world. */
ORIENT_EXTERN size_t orient_count(orient_client *c);

/* The object's pose extrapolated dt seconds past its frame with its velocities (subscribe with
 * ORIENT_SUB_VELOCITY): q turned by omega * dt on the left, p + vel * dt; without velocities
 * the pose as it is. 0, ORIENT_ENOENT (no such object), ORIENT_EINVAL (dt not finite). */
ORIENT_EXTERN int orient_predict(orient_client *c, const char *name, double dt, orient_pose *out);

/* ---- Diagnostics ----------------------------------------------------------------------- */

/* Fills out with the client's counters. */
ORIENT_EXTERN void orient_counters_get(orient_client *c, orient_counters *out);

/* The daemon's detail text of the last error reply this client received ("" if none): for
 * people, not to parse. Borrowed until the next call into the client. */
ORIENT_EXTERN const char *orient_last_detail(orient_client *c);

#ifdef __cplusplus
}
#endif

#endif /* ORIENT_ORIENT_H */
