/* proto/msg.c: the codec's tables (error codes, ops and their shapes, modes, spaces) and the
 * rules both sides share (names). Parsing is in msg_parse.c and msg_reply.c, encoding in
 * msg_encode.c and msg_frame.c. */
#include "msg.h"

#include <string.h>

static const char *const msg_err_names[MSG_ERR_COUNT] = {"ok",
#define MSG_X_NAME(e, s, d) s,
                                                         MSG_ERRORS(MSG_X_NAME)
#undef MSG_X_NAME
};

static const char *const msg_err_descriptions[MSG_ERR_COUNT] = {"success",
#define MSG_X_DESC(e, s, d) d,
                                                                MSG_ERRORS(MSG_X_DESC)
#undef MSG_X_DESC
};

static const char *const msg_op_names[MSG_OP_COUNT] = {"none",
#define MSG_X_NAME(e, s, shape, ch) s,
                                                       MSG_OPS(MSG_X_NAME)
#undef MSG_X_NAME
};

static const enum msg_shape msg_op_shapes[MSG_OP_COUNT] = {MSG_SHAPE_NONE,
#define MSG_X_SHAPE(e, s, shape, ch) MSG_SHAPE_##shape,
                                                           MSG_OPS(MSG_X_SHAPE)
#undef MSG_X_SHAPE
};

static const bool msg_op_challenged[MSG_OP_COUNT] = {false,
#define MSG_X_CHALLENGED(e, s, shape, ch) ch,
                                                     MSG_OPS(MSG_X_CHALLENGED)
#undef MSG_X_CHALLENGED
};

static const char *const msg_reply_op_names[MSG_REPLY_COUNT] = {"none",
#define MSG_X_NAME(e, s) s,
                                                                MSG_REPLY_OPS(MSG_X_NAME)
#undef MSG_X_NAME
};

const char *msg_err_name(enum msg_err code)
{
    if ((unsigned)code >= MSG_ERR_COUNT)
        return "internal";
    return msg_err_names[code];
}

const char *msg_err_description(enum msg_err code)
{
    if ((unsigned)code >= MSG_ERR_COUNT)
        return msg_err_descriptions[MSG_ERR_INTERNAL];
    return msg_err_descriptions[code];
}

bool msg_err_from_name(const char *s, size_t len, enum msg_err *out)
{
    for (unsigned i = 1; i < MSG_ERR_COUNT; i++) {
        if (strlen(msg_err_names[i]) == len && memcmp(msg_err_names[i], s, len) == 0) {
            *out = (enum msg_err)i;
            return true;
        }
    }
    return false;
}

enum msg_shape msg_op_shape(enum msg_op op)
{
    return (unsigned)op < MSG_OP_COUNT ? msg_op_shapes[op] : MSG_SHAPE_NONE;
}

bool msg_op_may_be_challenged(enum msg_op op)
{
    return (unsigned)op < MSG_OP_COUNT && msg_op_challenged[op];
}

const char *msg_op_name(enum msg_op op)
{
    if ((unsigned)op >= MSG_OP_COUNT)
        return "none";
    return msg_op_names[op];
}

const char *msg_reply_op_name(enum msg_reply_op op)
{
    if ((unsigned)op >= MSG_REPLY_COUNT)
        return "none";
    return msg_reply_op_names[op];
}

const char *msg_mode_name(enum msg_mode mode)
{
    switch (mode) {
    case MSG_MODE_SNAP:
        return "snap";
    case MSG_MODE_FOLLOW:
        return "follow";
    case MSG_MODE_INTERP:
        return "interp";
    case MSG_MODE_DEFAULT:
        break;
    }
    return "default";
}

bool msg_mode_from_name(const char *s, size_t len, enum msg_mode *out)
{
    for (enum msg_mode m = MSG_MODE_SNAP; m <= MSG_MODE_INTERP; m++) {
        const char *name = msg_mode_name(m);
        if (strlen(name) == len && memcmp(name, s, len) == 0) {
            *out = m;
            return true;
        }
    }
    return false;
}

const char *msg_space_name(enum msg_space space)
{
    return space == MSG_SPACE_LOCAL ? "local" : "world";
}

bool msg_space_from_name(const char *s, size_t len, enum msg_space *out)
{
    for (enum msg_space sp = MSG_SPACE_WORLD; sp <= MSG_SPACE_LOCAL; sp++) {
        const char *name = msg_space_name(sp);
        if (strlen(name) == len && memcmp(name, s, len) == 0) {
            *out = sp;
            return true;
        }
    }
    return false;
}

/* 256-entry table: true for [A-Za-z0-9_.:/-]. One load per byte, no branches on ranges. */
static const bool msg_name_byte[256] = {
    ['-'] = 1, ['.'] = 1, ['/'] = 1, [':'] = 1, ['_'] = 1, ['0'] = 1, ['1'] = 1, ['2'] = 1,
    ['3'] = 1, ['4'] = 1, ['5'] = 1, ['6'] = 1, ['7'] = 1, ['8'] = 1, ['9'] = 1, ['A'] = 1,
    ['B'] = 1, ['C'] = 1, ['D'] = 1, ['E'] = 1, ['F'] = 1, ['G'] = 1, ['H'] = 1, ['I'] = 1,
    ['J'] = 1, ['K'] = 1, ['L'] = 1, ['M'] = 1, ['N'] = 1, ['O'] = 1, ['P'] = 1, ['Q'] = 1,
    ['R'] = 1, ['S'] = 1, ['T'] = 1, ['U'] = 1, ['V'] = 1, ['W'] = 1, ['X'] = 1, ['Y'] = 1,
    ['Z'] = 1, ['a'] = 1, ['b'] = 1, ['c'] = 1, ['d'] = 1, ['e'] = 1, ['f'] = 1, ['g'] = 1,
    ['h'] = 1, ['i'] = 1, ['j'] = 1, ['k'] = 1, ['l'] = 1, ['m'] = 1, ['n'] = 1, ['o'] = 1,
    ['p'] = 1, ['q'] = 1, ['r'] = 1, ['s'] = 1, ['t'] = 1, ['u'] = 1, ['v'] = 1, ['w'] = 1,
    ['x'] = 1, ['y'] = 1, ['z'] = 1,
};

bool msg_name_valid(const char *s, size_t len)
{
    if (s == NULL || len == 0 || len > MSG_NAME_MAX)
        return false;
    for (size_t i = 0; i < len; i++) {
        if (!msg_name_byte[(unsigned char)s[i]])
            return false;
    }
    return true;
}
