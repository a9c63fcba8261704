/* proto/msg.h: the orientd wire codec, shared by orientd and orientctl.
 *
 * One JSON object per UDP datagram (docs/PROTOCOL.md is the reference). This header owns the
 * limits, the error codes, the typed request, the request parser, the reply encoders, the
 * state-frame writer and the reply parser. Nothing here does I/O or keeps global state.
 *
 * Memory: every function writes into storage the caller owns. The parsers use cJSON's tree
 * internally and free it before returning; nothing they fill points into it. The encoders and
 * the frame writer never allocate.
 *
 * Encoders return the exact number of bytes written (never NUL-terminated), or 0 when the message
 * does not fit in cap; the buffer's contents are then unspecified. Exact lengths matter: the
 * daemon's amplification rule compares them with the request's size. */
#ifndef ORIENT_MSG_H
#define ORIENT_MSG_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "quat.h"

/* ---- Limits ---------------------------------------------------------------------------- */
/* Each limit is a plain integer literal where it can be, so that MSG_STR(limit) puts the same
 * number in the error details (msg_parse.c) that the check uses. */

/* The daemon's UDP port unless told otherwise (orientd --port, orientctl -p). */
#define MSG_DEFAULT_PORT 47800
/* Object names: 1..64 bytes of [A-Za-z0-9_.:/-]. Short enough to keep a frame entry small and
 * the store's keys inline; the charset never needs JSON escaping, so frames copy names raw. */
#define MSG_NAME_MAX 64
/* A string id is at most 32 bytes (decoded); a client only needs it to match replies. */
#define MSG_ID_MAX 32
/* An id kept as JSON text, ready to echo: a string id with every byte escaped as \u00XX plus
 * its quotes, or a number (at most 24 characters as %.17g). */
#define MSG_ID_JSON_MAX (2 + 6 * MSG_ID_MAX)
/* Globs per list/subscribe filter, and bytes per glob: a handful of patterns covers any real
 * selection, and a bounded filter keeps struct msg_request fixed-size (no allocation). */
#define MSG_FILTER_MAX 16
#define MSG_GLOB_MAX   128
/* Single-byte elements per glob (a literal, '?' or a [set]; '*' is not one): each consumes one
 * byte of a name, so a glob with more than MSG_NAME_MAX of them could never match. The bound
 * keeps a compiled glob's automaton to 65 states (proto/glob.h). */
#define MSG_GLOB_ELEMENTS_MAX 64
/* A cookie is a hex string; the daemon's keyed hash is at most 32 bytes (64 hex digits). */
#define MSG_COOKIE_HEX_MAX 64
/* Error details are short static strings; a parsed reply keeps at most this many bytes. */
#define MSG_DETAIL_MAX 120
/* Request size: default limit, and the largest a UDP datagram over IPv4 can carry. The default
 * is that largest datagram, so that a batch with a game's whole tick fits (200 set items with a
 * position are about 25,000 bytes); work per request still grows only with its bytes. */
#define MSG_REQUEST_MAX_DEFAULT 65507
#define MSG_DATAGRAM_MAX        65507
/* Members of one object the parser checks for duplicates; a request needs about 12 (a 4096-byte
 * datagram could hold 682 of "\"a\":0,"); more is too_large. */
#define MSG_MEMBERS_MAX 1024
/* Frame payload: 1200 bytes fits every path's MTU (QUIC's assumption, RFC 9000 14.1). The
 * minimum leaves room for one part header plus the largest entry: a 64-byte name and parent, a
 * position and both velocities with the widest numbers (msg_frame.c checks it). */
#define MSG_PAYLOAD_DEFAULT 1200
#define MSG_PAYLOAD_MIN     1024
/* Parts of one frame: "part":[i,n] reserves 8 digits for n so it can be patched in place. 2^24 - 1:
 * a full frame of a million objects (about 70,000 parts of 1,200 bytes) and far more fit. */
#define MSG_PARTS_MAX 16777215
/* An object's own smoothing ("tau_ms" and "delay_ms" in set and rotate): follow's time constant
 * and interp's delay, in milliseconds, the ranges of --smoothing-ms and --interp-delay-ms. */
#define MSG_TAU_MS_MAX   3600000
#define MSG_DELAY_MS_MAX 60000
/* seq is an unsigned 32-bit serial number (RFC 1982): 0..MSG_SEQ_MAX. */
#define MSG_SEQ_MAX 4294967295
/* A subscribe's hz: at least MSG_HZ_MIN (a frame every 10 s; a slower group would make the daemon
 * keep its removed names for longer than it is worth: removed.h), at most MSG_HZ_MAX; the daemon
 * also caps it at its tick rate. */
#define MSG_HZ_MIN 0.1
#define MSG_HZ_MAX 1000
/* The longest subscription a daemon grants (--sub-timeout's ceiling, s); a client renews a
 * longer "expires" from the network as if it were this long. */
#define MSG_SUB_TIMEOUT_MAX_S 86400
/* The transform tree: an object has at most this many ancestors (a root has none), so that
 * composing a world pose is bounded and a chain of parents is never a cycle in disguise. */
#define MSG_DEPTH_MAX 32
/* Items of one batch: the array the daemon parses them into holds this many; the request size
 * limit binds first (a 65,507-byte datagram holds at most 2,426 of the smallest items). */
#define MSG_BATCH_MAX 4096
/* The bytes of the smallest batch item with its comma, {"op":"delete","name":"a"}, : a request
 * of n bytes holds at most n / MSG_BATCH_ITEM_MIN items. */
#define MSG_BATCH_ITEM_MIN 27
/* Positions and velocities in frames are written with this many decimals (an error below
 * 5e-10 m, m/s or rad/s); numbers too large for fixed point keep 17 significant digits. */
#define MSG_POS_DECIMALS 9
/* A quaternion whose norm is below this is zero_quaternion; an axis this short with a non-zero
 * angle is bad_orientation (its direction would be noise). */
#define MSG_ZERO_NORM 1e-9

/* The amplification rule (RFC 9000 section 8): to an address that has not proven it receives
 * there, the daemon sends at most this many times the bytes of the request it answers. */
#define MSG_AMPLIFICATION 3
/* So that the answer to a request can be a challenge, a client pads any request that may be
 * challenged (an ignored "pad" field, msg_pad) to at least this many bytes while it has no
 * cookie: a challenge with a 64-digit cookie and a short numeric id is about 111 bytes, and
 * 3 x 48 = 144 leaves room for ids of up to 40 characters. */
#define MSG_PAD_MIN 48

/* Authenticated requests (proto/auth.h): a key name is 1..32 of [A-Za-z0-9_.-]; the counter is
 * an integer 1..2^53-1 (exact in every JSON library); the tag is 32 lower-case hex digits. */
#define MSG_KEY_NAME_MAX 32
#define MSG_CTR_MAX      9007199254740991
#define MSG_TAG_HEX      32
/* The one detail of every bad_auth, whatever failed: the reply says no more than its code. */
#define MSG_AUTH_FAILED "authentication failed (key, ctr, cookie and the tag last: PROTOCOL.md)"

/* A limit as a string literal, for details: MSG_STR(MSG_NAME_MAX) is "64". */
#define MSG_STR(x)  MSG_STR_(x)
#define MSG_STR_(x) #x

/* ---- Error codes ----------------------------------------------------------------------- */

/* X(ENUM, "wire name", "when it is sent"): the one table of error codes (docs/PROTOCOL.md lists
 * them all; test_msg_doc checks it). msg_parse_request produces every code up to too_large, and
 * bad_cookie for a malformed cookie; the daemon produces the others from its own state. */
#define MSG_ERRORS(X)                                                                              \
    X(BAD_JSON, "bad_json", "the datagram is not one valid JSON value, or has trailing bytes")     \
    X(NOT_OBJECT, "not_object", "the JSON value is not an object")                                 \
    X(UNKNOWN_OP, "unknown_op", "op names no known request")                                       \
    X(MISSING_FIELD, "missing_field",                                                              \
      "a required field is absent (op, name, an orientation, angle of axis, order of euler)")      \
    X(BAD_TYPE, "bad_type", "a field has the wrong JSON type")                                     \
    X(BAD_VALUE, "bad_value", "a field is out of range or not one of its allowed values")          \
    X(BAD_STRING, "bad_string", "a string contains \\u0000 or invalid UTF-8")                      \
    X(BAD_NAME, "bad_name", "a name is empty, longer than 64 bytes or has a forbidden byte")       \
    X(BAD_ORIENTATION, "bad_orientation",                                                          \
      "more than one orientation, wrong arity, or a zero axis with a non-zero angle")              \
    X(NON_FINITE, "non_finite", "a number is infinite (1e999) or not a number")                    \
    X(ZERO_QUATERNION, "zero_quaternion", "a quaternion's norm is below 1e-9")                     \
    X(BAD_ORDER, "bad_order", "order is not one of the 24 Euler sequences")                        \
    X(DUPLICATE_KEY, "duplicate_key", "an object has the same key twice")                          \
    X(TOO_LARGE, "too_large", "the datagram exceeds the request size limit")                       \
    X(STALE, "stale", "seq is not newer than the last applied one (RFC 1982)")                     \
    X(UNKNOWN_NAME, "unknown_name", "a name (or parent, from, to) that does not exist")            \
    X(CYCLE, "cycle", "the parent is the object itself or one of its descendants")                 \
    X(TOO_DEEP, "too_deep", "the object would have more than 32 ancestors")                        \
    X(TOO_MANY_OBJECTS, "too_many_objects", "a set would exceed the daemon's object limit")        \
    X(TOO_MANY_SUBSCRIBERS, "too_many_subscribers", "the subscriber limit is reached")             \
    X(RATE_LIMITED, "rate_limited", "the source exceeds its update rate")                          \
    X(BAD_COOKIE, "bad_cookie", "the cookie is malformed, expired or for another address")         \
    X(BAD_AUTH, "bad_auth", "the key is unknown, or key, ctr and tag are incomplete or wrong")     \
    X(REPLAYED, "replayed", "an authenticated request's counter was used before, or is too old")   \
    X(FORBIDDEN, "forbidden", "the key (or an anonymous request) may not do this to this name")    \
    X(INTERNAL, "internal", "the daemon could not complete the request (e.g. out of memory)")

enum msg_err {
    MSG_OK = 0,
#define MSG_X_ENUM(e, s, d) MSG_ERR_##e,
    MSG_ERRORS(MSG_X_ENUM)
#undef MSG_X_ENUM
        MSG_ERR_COUNT
};

/* The wire name of an error code ("bad_json"); "ok" for MSG_OK, "internal" out of range. */
const char *msg_err_name(enum msg_err code);
/* The one-line description of when a code is sent (the table above). */
const char *msg_err_description(enum msg_err code);
/* The code with this wire name (len bytes, no NUL needed); false if none. */
bool msg_err_from_name(const char *s, size_t len, enum msg_err *out);

/* ---- Enumerations ---------------------------------------------------------------------- */

/* The fields a request carries beyond op, id and cookie, which the parser reads and the request
 * encoder writes. An op declares its shape in MSG_OPS, so a new op of an existing shape needs no
 * change to either. */
enum msg_shape {
    MSG_SHAPE_NONE = 0,  /* nothing else: stats, ping, unsubscribe */
    MSG_SHAPE_NAME,      /* name: get, delete */
    MSG_SHAPE_SET,       /* name, an orientation, p, parent, seq, t, teleport, mode */
    MSG_SHAPE_ROTATE,    /* as SET with a delta and dp, plus the space of both ("frame") */
    MSG_SHAPE_LIST,      /* filter, after */
    MSG_SHAPE_SUBSCRIBE, /* filter, hz, space, velocity */
    MSG_SHAPE_LOOKUP,    /* from, to */
    MSG_SHAPE_BATCH      /* items: set, rotate and delete requests without their envelope */
};

/* Request ops, X(ENUM, "wire name", SHAPE, may be challenged): the one table of ops (the
 * parser, the encoder, the stats reply and test_msg_doc walk it). "May be challenged": its
 * answer may be bigger than 3 times a short request, so a client without a cookie pads it
 * (msg_op_may_be_challenged). MSG_OP_NONE: op absent or unreadable. */
#define MSG_OPS(X)                                                                                 \
    X(SET, "set", SET, false)                                                                      \
    X(ROTATE, "rotate", ROTATE, false)                                                             \
    X(GET, "get", NAME, true)                                                                      \
    X(LIST, "list", LIST, true)                                                                    \
    X(DELETE, "delete", NAME, false)                                                               \
    X(STATS, "stats", NONE, true)                                                                  \
    X(PING, "ping", NONE, false)                                                                   \
    X(SUBSCRIBE, "subscribe", SUBSCRIBE, true)                                                     \
    X(UNSUBSCRIBE, "unsubscribe", NONE, true)                                                      \
    X(LOOKUP, "lookup", LOOKUP, true)                                                              \
    X(BATCH, "batch", BATCH, false)

enum msg_op {
    MSG_OP_NONE = 0,
#define MSG_X_ENUM(e, s, shape, ch) MSG_OP_##e,
    MSG_OPS(MSG_X_ENUM)
#undef MSG_X_ENUM
        MSG_OP_COUNT
};
/* "set", ...; "none" for MSG_OP_NONE or out of range. */
const char *msg_op_name(enum msg_op op);
/* The op's shape; MSG_SHAPE_NONE for MSG_OP_NONE or out of range. */
enum msg_shape msg_op_shape(enum msg_op op);

/* Reply and frame ops (daemon to client). */
#define MSG_REPLY_OPS(X)                                                                           \
    X(ACK, "ack")                                                                                  \
    X(ERROR, "error")                                                                              \
    X(OBJECT, "object")                                                                            \
    X(NAMES, "names")                                                                              \
    X(STATS, "stats")                                                                              \
    X(PONG, "pong")                                                                                \
    X(SUBSCRIBED, "subscribed")                                                                    \
    X(CHALLENGE, "challenge")                                                                      \
    X(STATE, "state")                                                                              \
    X(TRANSFORM, "transform")                                                                      \
    X(TAP, "tap")

enum msg_reply_op {
    MSG_REPLY_NONE = 0,
#define MSG_X_ENUM(e, s) MSG_REPLY_##e,
    MSG_REPLY_OPS(MSG_X_ENUM)
#undef MSG_X_ENUM
        MSG_REPLY_COUNT
};
const char *msg_reply_op_name(enum msg_reply_op op);

/* Smoothing mode of a set/rotate. MSG_MODE_DEFAULT: the field was absent (daemon's --mode). */
enum msg_mode { MSG_MODE_DEFAULT = 0, MSG_MODE_SNAP, MSG_MODE_FOLLOW, MSG_MODE_INTERP };
/* "snap", "follow", "interp"; "default" for MSG_MODE_DEFAULT. */
const char *msg_mode_name(enum msg_mode mode);
/* The mode named by len bytes at s ("snap", "follow" or "interp"; never "default"), for the
 * daemon's --mode, the parser and orientctl alike. False (out untouched) for anything else. */
bool msg_mode_from_name(const char *s, size_t len, enum msg_mode *out);

/* The space a rotate's delta is expressed in (the wire field "frame"): world, the frame the
 * object's pose is in (its parent's; the world for a root): target = delta * target, p += dp;
 * local, the object's own axes: target = target * delta, p += rotate(target, dp) (quat_mul
 * order). Also the space of a subscription's frames (the wire field "space"): world poses, or
 * local poses with their parents. */
enum msg_space { MSG_SPACE_WORLD = 0, MSG_SPACE_LOCAL };
/* "world" or "local". */
const char *msg_space_name(enum msg_space space);
/* The space named by len bytes at s; false (out untouched) for anything but world and local. */
bool msg_space_from_name(const char *s, size_t len, enum msg_space *out);

/* Which ORIENTATION form a request used (informational; q is always filled: the identity for
 * NONE, a set or rotate that gives only a position, a translation or a parent). */
enum msg_orient_form {
    MSG_ORIENT_NONE = 0,
    MSG_ORIENT_Q,       /* "q":[w,x,y,z] */
    MSG_ORIENT_Q_NAMED, /* "q":{"w":..,"x":..,"y":..,"z":..} */
    MSG_ORIENT_AXIS_ANGLE,
    MSG_ORIENT_ROTVEC,
    MSG_ORIENT_EULER
};

/* ---- Small value types ----------------------------------------------------------------- */

/* A request id as JSON text, echoed verbatim in the reply: a number (e.g. 17) or a quoted,
 * escaped string (e.g. "a\"b"). len == 0: no id. */
struct msg_id {
    char text[MSG_ID_JSON_MAX + 1]; /* NUL-terminated for convenience */
    uint8_t len;
};

/* A glob of a filter, matched with glob_match (proto/glob.h: fnmatch(3) syntax, flags 0, so '*'
 * also matches '/'). */
struct msg_glob {
    char text[MSG_GLOB_MAX + 1]; /* NUL-terminated, ready for glob_match */
    uint8_t len;
};

/* ---- Requests -------------------------------------------------------------------------- */

/* One of an object's own smoothing settings, as a set or rotate gives it. */
enum msg_setting {
    MSG_SETTING_KEEP = 0, /* absent: the object keeps what it has (a new object: the daemon's) */
    MSG_SETTING_DAEMON,   /* null: back to the daemon's flag */
    MSG_SETTING_VALUE,    /* a number of milliseconds */
    MSG_SETTING_AUTO      /* "auto": the adaptive delay (delay_ms only) */
};

/* An object's own smoothing: "tau_ms" (follow's time constant: VALUE, DAEMON or KEEP) and
 * "delay_ms" (interp's delay: VALUE, AUTO, DAEMON or KEEP). The numbers are used with VALUE only,
 * in 0..MSG_TAU_MS_MAX and 0..MSG_DELAY_MS_MAX. */
struct msg_smoothing {
    enum msg_setting tau, delay;
    double tau_ms, delay_ms;
};

/* What an update does to its object's place in the transform tree (the wire field "parent"). */
enum msg_parent {
    MSG_PARENT_KEEP = 0, /* absent: the parent stays (a new object is a root) */
    MSG_PARENT_NONE,     /* null: detach; the object becomes a root and keeps its world pose */
    MSG_PARENT_NAME      /* a name: attach under that object, keeping the world pose */
};

/* One set, rotate or delete: the fields of such a request, or one item of a batch. For get only
 * name is used. Every string is NUL-terminated. */
struct msg_update {
    enum msg_op op;         /* SET, ROTATE or DELETE (GET for a get's name) */
    enum msg_err err;       /* a batch item that did not parse: its code; MSG_OK otherwise */
    const char *err_detail; /* ...and its static detail */
    char name[MSG_NAME_MAX + 1];
    size_t name_len;
    /* the orientation (rotate: the delta), normalized, w-first; identity if form is NONE */
    enum msg_orient_form form;
    quat q;
    bool has_p; /* set: "p", the position in the parent's frame; rotate: "dp", a translation */
    vec3 p;
    enum msg_parent parent;
    char parent_name[MSG_NAME_MAX + 1]; /* MSG_PARENT_NAME */
    size_t parent_len;
    bool has_seq;
    uint32_t seq;
    bool has_t;
    double t; /* sender's clock, seconds, finite */
    bool teleport;
    enum msg_mode mode;
    struct msg_smoothing smoothing; /* "tau_ms", "delay_ms" */
    enum msg_space space;           /* rotate only (the wire field "frame") */
};

/* A parsed request. Fields not used by op are zero, except filters[] past n_filters (not
 * cleared, to keep the per-datagram cost down). */
struct msg_request {
    enum msg_op op;
    struct msg_id id;
    bool ack; /* set, rotate, batch: answer with an ack */

    /* set, rotate, delete: the update; get: u.name */
    struct msg_update u;

    /* lookup: the pose of `to` in the frame of `from` */
    char from[MSG_NAME_MAX + 1];
    size_t from_len;
    char to[MSG_NAME_MAX + 1];
    size_t to_len;

    /* batch: the items, in the array given to msg_parse_request (items_cap of them). An item
     * that does not parse has its err set; the batch is still MSG_OK, so that the valid items
     * apply. */
    struct msg_update *items;
    size_t items_cap;
    size_t n_items;

    /* list (filter, after) and subscribe (filter, hz, space, velocity, cookie) */
    size_t n_filters; /* 0: everything */
    struct msg_glob filters[MSG_FILTER_MAX];
    bool has_after;
    char after[MSG_NAME_MAX + 1];
    size_t after_len;
    bool has_hz;
    double hz;                /* in [MSG_HZ_MIN, MSG_HZ_MAX] */
    enum msg_space sub_space; /* the wire field "space" */
    bool velocity;            /* frames carry omega and vel */
    bool tap; /* subscribe: every applied update as it arrives instead of frames (no hz, space
                 or velocity then) */
    char cookie[MSG_COOKIE_HEX_MAX + 1]; /* lower- or upper-case hex digits, as sent */
    size_t cookie_len;                   /* 0: no cookie */

    /* any op: authentication (proto/auth.h); the tag itself is read from the raw bytes */
    bool has_auth; /* key, ctr and tag were all present and well-formed */
    char key[MSG_KEY_NAME_MAX + 1];
    size_t key_len;
    uint64_t ctr; /* 1..MSG_CTR_MAX */
};

/* Parses one datagram of len bytes (NOT NUL-terminated; never read past len). A datagram longer
 * than max_len is too_large and nothing of it is parsed. A batch's items go into items (the
 * caller's array of items_cap; out->items points at it): more items, or no array (NULL, 0), is
 * too_large. Returns MSG_OK and fills *out, or an error code with a static detail string in
 * *detail (may be NULL). On error, out->op and out->id are still set when they could be read, so
 * the reply can echo the id. Never crashes; allocates only cJSON's tree and frees it before
 * returning. Plain requests take a fast path (proto/msg_fast.h): a set, rotate or batch of the
 * usual fields is read in one pass straight into *out, other plain ones build the same tree
 * without cJSON; the result is the same either way. */
enum msg_err msg_parse_request(const char *buf, size_t len, size_t max_len, struct msg_request *out,
                               struct msg_update *items, size_t items_cap, const char **detail);

/* Memory for the fast path, for requests of up to max_len bytes (32 bytes per byte of max_len:
 * 2 MiB for the largest datagram), so that every plain request of that size, a batch of 4096
 * items too, takes it. The owner frees it with msg_parse_arena_free (NULL is accepted). NULL if
 * malloc fails. */
struct msg_parse_arena;
struct msg_parse_arena *msg_parse_arena_new(size_t max_len);
void msg_parse_arena_free(struct msg_parse_arena *a);

/* msg_parse_request with the caller's arena a (from msg_parse_arena_new(max_len or more); NULL:
 * the small one on the stack). The daemon's per-datagram call. */
enum msg_err msg_parse_request_in(struct msg_parse_arena *a, const char *buf, size_t len,
                                  size_t max_len, struct msg_request *out, struct msg_update *items,
                                  size_t items_cap, const char **detail);

/* msg_parse_request through cJSON alone: the reference the fast paths are tested against. */
enum msg_err msg_parse_request_reference(const char *buf, size_t len, size_t max_len,
                                         struct msg_request *out, struct msg_update *items,
                                         size_t items_cap, const char **detail);

/* Encodes a request (the client's side): op, id, and the fields that op uses; a set/rotate
 * carries its orientation as "q":[w,x,y,z] unless its form is NONE, a batch its items[0..n_items)
 * (each item's op and fields, no envelope). mode DEFAULT, space WORLD, parent KEEP, n_filters 0
 * and absent flags are left out. Returns the bytes written, or 0 if it does not fit. */
size_t msg_encode_request(char *buf, size_t cap, const struct msg_request *req);

/* Grows the JSON object of n bytes in buf (it may end in whitespace) to at least min bytes with
 * a "pad" field, which the daemon ignores: what the amplification rule asks of a client that
 * wants an answer bigger than 3 times a tiny request (MSG_PAD_MIN). Returns the new length, or
 * n unchanged when it is long enough already, does not end in '}', or min does not fit cap. */
size_t msg_pad(char *buf, size_t n, size_t cap, size_t min);

/* True for the ops whose answer may be bigger than 3 times a short request (MSG_OPS), so that a
 * client without a cookie should pad them (msg_pad). */
bool msg_op_may_be_challenged(enum msg_op op);

/* ---- Replies (daemon to client) -------------------------------------------------------- */
/* id may be NULL or empty (len 0): the "id" field is then left out. Each returns the bytes
 * written, or 0 if the reply does not fit in cap. */

/* {"op":"ack","id":..,"seq":..}; seq only when has_seq. */
size_t msg_encode_ack(char *buf, size_t cap, const struct msg_id *id, bool has_seq, uint32_t seq);

/* A batch item that was not applied: its index in "items" and why. */
struct msg_batch_failure {
    uint32_t index;
    enum msg_err code;
};
/* The ack of a batch: {"op":"ack","applied":A,"failures":N,"failed":[[i,"code"],..],"id":..},
 * "failed" listing the first of the n failures (in item order) that fit cap, "failures"
 * counting them all; so the reply never exceeds cap, however many failed. 0 if not even the
 * reply without failures fits. */
size_t msg_encode_batch_ack(char *buf, size_t cap, const struct msg_id *id, uint32_t applied,
                            const struct msg_batch_failure *failed, size_t n);

/* {"op":"error","code":"..","detail":"..","id":..}; detail may be NULL (then left out); it is
 * JSON-escaped. */
size_t msg_encode_error(char *buf, size_t cap, enum msg_err code, const char *detail,
                        const struct msg_id *id);

/* The get reply. Names must be valid names (they are copied unescaped). Local poses are in the
 * parent's frame (the world for a root); velocities are world velocities. */
struct msg_object_info {
    const char *name;
    size_t name_len;
    quat q;        /* broadcast (smoothed) local orientation */
    vec3 p;        /* broadcast local position */
    quat target;   /* target local orientation */
    vec3 target_p; /* target local position */
    quat world_q;  /* broadcast world pose */
    vec3 world_p;
    const char *parent; /* NULL for a root */
    size_t parent_len;
    uint32_t children; /* objects whose parent this is */
    vec3 omega, vel;   /* world angular (rad/s) and linear (m/s) velocity; 0 when settled */
    double age;        /* seconds since the last update */
    uint64_t updates;  /* updates applied */
    enum msg_mode mode;
    double tau_ms;   /* follow's time constant in effect (its own, or --smoothing-ms) */
    double delay_ms; /* interp's delay in effect now (the adapted one when auto) */
    bool delay_auto; /* the delay adapts (its own "auto", or --interp-delay-ms auto) */
    double interval_ms, spread_ms; /* auto: the estimator's (delay.h); NaN until measured */
};
/* {"op":"object","name":N,"q":[..],"p":[..],"target":[..],"target_p":[..],"world_q":[..],
 *  "world_p":[..],"parent":P|null,"children":c,"omega":[..],"vel":[..],"age":s,"updates":n,
 *  "mode":"..","tau_ms":T,"delay_ms":D,"delay":"auto"|"fixed","interval_ms":I,"spread_ms":S,
 *  "id":..}: interval_ms and spread_ms only when auto and measured. */
size_t msg_encode_object(char *buf, size_t cap, const struct msg_object_info *obj,
                         const struct msg_id *id);

/* The list reply, built incrementally so the daemon can walk its store in any order:
 * begin, add names until one does not fit, then end with more = false, or with more = true and
 * the cursor "next" (msg_names_end_next): the client asks again with "after" = next. The writer
 * always keeps room for the longest "next", so ending never fails once begun. */
struct msg_names_writer {
    char *buf;
    size_t cap, len;
    size_t count; /* names added */
    const struct msg_id *id;
    bool ok;
};
/* Starts {"op":"names","names":[ in buf. id is borrowed until msg_names_end. */
void msg_names_begin(struct msg_names_writer *w, char *buf, size_t cap, const struct msg_id *id);
/* Appends one valid name (copied unescaped). False if it would not leave room for the end;
 * nothing is then added. */
bool msg_names_add(struct msg_names_writer *w, const char *name, size_t len);
/* Closes with ],"more":B,"id":..}. Returns the total bytes, or 0 if even an empty reply did not
 * fit cap. */
size_t msg_names_end(struct msg_names_writer *w, bool more);
/* Closes with ],"more":true,"next":"NAME","id":..}: next (a valid name, copied unescaped) is
 * where the following page starts, passed back as "after". Same returns as msg_names_end. */
size_t msg_names_end_next(struct msg_names_writer *w, const char *next, size_t next_len);

/* One entry of the stats reply: a counter, a gauge, a text or a switch (the version, the
 * settings), or the start/end of a nested object (e.g. "rejected":{"bad_json":3}). key and text
 * are JSON-escaped; BEGIN/END must nest properly. */
enum msg_stat_kind {
    MSG_STAT_U64,
    MSG_STAT_F64,
    MSG_STAT_STR,
    MSG_STAT_BOOL,
    MSG_STAT_BEGIN,
    MSG_STAT_END
};
struct msg_stat {
    const char *key; /* NUL-terminated; unused for END */
    enum msg_stat_kind kind;
    union {
        uint64_t u;
        double d;      /* non-finite values are written as null */
        const char *s; /* NUL-terminated UTF-8; NULL is written as null */
        bool b;
    } v;
};
/* {"op":"stats",<key>:<value>...,"id":..}: the daemon chooses the counters. */
size_t msg_encode_stats(char *buf, size_t cap, const struct msg_stat *stats, size_t n,
                        const struct msg_id *id);

/* {"op":"pong","id":..,"t":T}; t is the daemon's clock in seconds. */
size_t msg_encode_pong(char *buf, size_t cap, double t, const struct msg_id *id);

/* {"op":"subscribed","expires":s,"hz":h,"every":k,"id":..}: the subscription lasts `expires`
 * seconds unless renewed; frames come at `hz`, one every `every` ticks. */
size_t msg_encode_subscribed(char *buf, size_t cap, double expires, double hz, uint32_t every,
                             const struct msg_id *id);

/* {"op":"subscribed","expires":s,"tap":true,"rate":r,"id":..}: a tap lasts `expires` seconds
 * unless renewed and gets at most `rate` entries a second (more are dropped and counted). */
size_t msg_encode_tap_subscribed(char *buf, size_t cap, double expires, double rate,
                                 const struct msg_id *id);

/* One update a tap saw applied, as the daemon applied it. Strings are borrowed, valid names or
 * NULL where optional. */
struct msg_tap_info {
    enum msg_op kind; /* MSG_OP_SET, MSG_OP_ROTATE or MSG_OP_DELETE */
    const char *name;
    size_t name_len;
    /* set and rotate: the target the update made, in the parent's frame (the composed one for a
     * rotate: a set of it reproduces the update), its parent (NULL: a root) and mode */
    quat q;
    bool has_p; /* the object has a position */
    vec3 p;
    const char *parent;
    size_t parent_len;
    enum msg_mode mode;
    struct msg_smoothing smoothing; /* the object's own settings (KEEP where it has none) */
    bool teleport;
    bool has_seq;
    uint32_t seq;
    bool has_t;
    double t;           /* the sender's clock, as sent */
    double at;          /* the sample's time on the daemon clock (t mapped, or the arrival) */
    double arrival;     /* the daemon clock when the datagram arrived */
    const char *source; /* the sender's address, "127.0.0.1:5000" or "[::1]:5000" */
    size_t source_len;
    const char *key; /* the key that signed it; NULL: none */
    size_t key_len;
    uint64_t dropped; /* entries this tap lost to its rate since the previous one sent */
};
/* {"op":"tap","kind":"set","name":N,"q":[..],"p":[..],"parent":P|null,"mode":M,"tau_ms":T,
 *  "delay_ms":D|"auto","teleport":true,"seq":S,"t":T,"at":A,"arrival":R,"source":"..","key":K,
 *  "dropped":D}: p only with a position, tau_ms and delay_ms only where the object has its own,
 * teleport, seq, t, key and dropped only when set; a delete has kind, name, at (its arrival),
 * arrival, source and key. Numbers are written exactly (integers as such, anything else with
 * %.17g, -0 with its sign), so a replay reproduces the recording to the last bit. */
size_t msg_encode_tap(char *buf, size_t cap, const struct msg_tap_info *e);

/* {"op":"challenge","cookie":"hex","id":..}; cookie is hex digits (not escaped). */
size_t msg_encode_challenge(char *buf, size_t cap, const char *cookie, size_t cookie_len,
                            const struct msg_id *id);

/* The lookup reply: the pose of `to` in the frame of `from` at the daemon's time t (the
 * broadcast local poses composed at the moment of the reply: a snap update since the last tick
 * shows here before any frame carries it). */
struct msg_transform_info {
    const char *from, *to; /* valid names */
    size_t from_len, to_len;
    quat q;
    vec3 p;
    double t;
};
/* {"op":"transform","from":F,"to":T,"q":[..],"p":[..],"t":t,"id":..} */
size_t msg_encode_transform(char *buf, size_t cap, const struct msg_transform_info *tf,
                            const struct msg_id *id);

/* ---- State frames (hot path) ----------------------------------------------------------- */
/* A frame is split into parts, each a complete JSON object of at most `payload` bytes:
 *   {"op":"state","tick":K,"t":T,"full":B,"part":[i,n],"objects":[ENTRY,..],"removed":[N,..]}
 *   ENTRY = {"name":N,"q":[w,x,y,z]} with, when present, "p":[x,y,z], "parent":P or null,
 *           "omega":[x,y,z] and "vel":[x,y,z], in that order
 * Part i is written at arena + i * payload, its length in part_len[i]. Add every object first,
 * then every removed name. Quaternion components are written with 10 decimals (error < 1e-10),
 * positions and velocities with MSG_POS_DECIMALS. No allocation, no printf: one frame is encoded
 * per tick per subscriber group. */

/* One object of a frame: what it carries beyond name and q is the caller's choice (the daemon:
 * p for objects with a position or a parent, parent as the subscription's space asks, the
 * velocities when asked for and moving). */
struct msg_frame_entry {
    const char *name; /* valid name, copied unescaped */
    size_t name_len;
    quat q; /* written as given, w-first */
    bool has_p;
    vec3 p;
    enum msg_parent parent; /* KEEP: no "parent" member; NONE: "parent":null; NAME */
    const char *parent_name;
    size_t parent_len;
    bool has_velocity;
    vec3 omega, vel;
};

struct msg_frame_writer {
    char *arena;
    size_t payload;
    size_t max_parts;
    size_t *part_len;
    size_t nparts;       /* parts started */
    size_t len;          /* bytes in the current part */
    size_t count;        /* entries in the current array of the current part */
    size_t part_entries; /* entries (objects and removed) in the current part */
    size_t n_objects, n_removed;
    bool in_removed; /* the current part's objects array is closed */
    bool ok;
    char head[128]; /* the part header up to "part":[ , reused for every part */
    size_t head_len;
};

/* Starts a frame. arena holds max_parts * payload bytes, part_len max_parts entries; both are
 * borrowed until msg_frame_end. payload must be >= MSG_PAYLOAD_MIN, max_parts in
 * 1..MSG_PARTS_MAX. t is the daemon's clock in seconds. */
void msg_frame_begin(struct msg_frame_writer *w, char *arena, size_t payload, size_t max_parts,
                     size_t *part_len, uint64_t tick, double t, bool full);
/* Adds one object. False when the arena is full (max_parts used), or an entry is invalid (a
 * name of 0 or more than MSG_NAME_MAX bytes); the frame so far stays valid. */
bool msg_frame_add(struct msg_frame_writer *w, const struct msg_frame_entry *e);
/* msg_frame_add of {"name":N,"q":[..]} alone. */
bool msg_frame_add_object(struct msg_frame_writer *w, const char *name, size_t len, quat q);
/* Adds one removed name, after all objects. False when the arena is full. */
bool msg_frame_add_removed(struct msg_frame_writer *w, const char *name, size_t len);
/* Closes the last part and writes n into every part. Returns the number of parts (>= 1: an
 * empty frame is one part with empty arrays), or 0 if msg_frame_begin's arguments were invalid. */
size_t msg_frame_end(struct msg_frame_writer *w);

/* ---- Reply parsing (client side, tests) ------------------------------------------------ */

/* A parsed reply or frame; fields not used by op are zero. */
struct msg_reply {
    enum msg_reply_op op;
    struct msg_id id;
    bool has_seq;
    uint32_t seq; /* ack */
    enum msg_err code;
    char detail[MSG_DETAIL_MAX + 1]; /* error (truncated if longer) */
    char name[MSG_NAME_MAX + 1];     /* object */
    size_t name_len;
    quat q, target;   /* object, transform; not normalized */
    vec3 p, target_p; /* object, transform */
    quat world_q;     /* object */
    vec3 world_p;
    bool has_parent;
    char parent[MSG_NAME_MAX + 1]; /* object; empty for a root */
    size_t parent_len;
    uint32_t children;
    vec3 omega, vel;
    double age;
    uint64_t updates;
    enum msg_mode mode;
    /* object: tau_ms, delay_ms in effect, delay_auto, interval_ms and spread_ms (NaN if absent);
     * a tap entry: smoothing */
    double tau_ms, delay_ms, interval_ms, spread_ms;
    bool delay_auto;
    struct msg_smoothing smoothing;
    char from[MSG_NAME_MAX + 1], to[MSG_NAME_MAX + 1]; /* transform */
    bool has_applied;                                  /* the ack of a batch */
    uint32_t applied, failures; /* ...its items applied, and failed (all, listed or not) */
    size_t n_failed;            /* ...failures listed in "failed" */
    double t;                   /* pong, state, transform */
    double expires, hz;
    uint32_t every;                      /* subscribed */
    char cookie[MSG_COOKIE_HEX_MAX + 1]; /* challenge */
    size_t cookie_len;
    bool more;                   /* names */
    size_t n_names;              /* names */
    char next[MSG_NAME_MAX + 1]; /* names: the cursor to send as "after"; empty if absent */
    size_t next_len;
    uint64_t tick; /* state */
    bool full;
    uint32_t part, parts;
    size_t n_objects, n_removed;
    /* subscribed to a tap (with expires), and a tap entry (with name, q, p, has_parent, parent,
     * mode, has_seq and seq above) */
    bool tap;
    double tap_rate;
    struct {
        enum msg_op kind; /* MSG_OP_SET, MSG_OP_ROTATE or MSG_OP_DELETE */
        bool has_p, teleport, has_t, has_key;
        double t, at, arrival;
        char source[64];
        char key[MSG_KEY_NAME_MAX + 1];
        uint64_t dropped;
    } entry;
};

/* Callbacks for the arrays of a reply (each may be NULL). Strings are valid during the call. */
struct msg_reply_handlers {
    void *ctx;
    void (*name)(void *ctx, const char *name, size_t len);         /* names reply */
    void (*object)(void *ctx, const struct msg_frame_entry *e);    /* state frame */
    void (*removed)(void *ctx, const char *name, size_t len);      /* state frame */
    void (*failure)(void *ctx, uint32_t index, enum msg_err code); /* batch ack */
    /* stats reply; nested objects give keys joined with '.', e.g. "rejected.bad_json"; null
     * comes as NaN */
    void (*stat)(void *ctx, const char *key, double value);
    /* stats reply: the strings ("version", "settings.mode") and the booleans (as "true" or
     * "false"), keys as for stat */
    void (*stat_text)(void *ctx, const char *key, const char *value);
};

/* Parses a reply or frame of len bytes (not NUL-terminated), calling h's handlers for its
 * arrays. Returns MSG_OK, or an error code (with *detail) for a malformed one. */
enum msg_err msg_parse_reply(const char *buf, size_t len, struct msg_reply *out,
                             const struct msg_reply_handlers *h, const char **detail);

/* ---- Rules shared by both sides -------------------------------------------------------- */

/* True if len bytes at s are a valid glob: 1..MSG_GLOB_MAX bytes of printable ASCII without
 * spaces, with at most MSG_GLOB_ELEMENTS_MAX single-byte elements. Else false, and *why (when
 * why is not NULL) a static reason. For the parser, and for the globs of key files. */
bool msg_glob_valid(const char *s, size_t len, const char **why);

/* True if len bytes at s are a valid name: 1..MSG_NAME_MAX of [A-Za-z0-9_.:/-]. */
bool msg_name_valid(const char *s, size_t len);

/* RFC 1982 serial arithmetic on 32 bits: true if a is newer than b, i.e. a != b and
 * (a - b) mod 2^32 < 2^31, so 0 is newer than 0xFFFFFFFF. Exactly 2^31 apart is undefined in the
 * RFC (section 3.2) and counts as not newer in either direction. Inline: the daemon checks it per
 * update. */
static inline bool msg_seq_newer(uint32_t a, uint32_t b)
{
    uint32_t d = a - b; /* unsigned: well defined on wrap */
    return d != 0 && d < UINT32_C(0x80000000);
}

#endif /* ORIENT_MSG_H */
