/* lib/errors.c: liborient's error values and their names (orient_strerror), and the mapping of
 * the daemon's codes (proto/msg.h) onto them. */
#include "client.h"

#include <string.h>
#include <uv.h>

/* The public table must be the codec's, in its order. */
_Static_assert((int)ORIENT_DPOS_END_ == (int)MSG_ERR_COUNT,
               "ORIENT_DAEMON_ERRORS and MSG_ERRORS differ");
#define ERRORS_X_SAME(name, code)                                                                  \
    _Static_assert((int)ORIENT_E##name == ORIENT_EDAEMON - (int)MSG_ERR_##name, #name);
ORIENT_DAEMON_ERRORS(ERRORS_X_SAME)
#undef ERRORS_X_SAME
/* ...and the library's own values libuv's. */
#define ERRORS_X_UV(name, value, text) _Static_assert((int)ORIENT_##name == (int)UV_##name, #name);
ORIENT_ERRNO_MAP(ERRORS_X_UV)
#undef ERRORS_X_UV

int client_err(enum msg_err code)
{
    if (code == MSG_OK)
        return 0;
    if (code <= MSG_OK || code >= MSG_ERR_COUNT)
        return ORIENT_EINTERNAL;
    return ORIENT_EDAEMON - (int)code;
}

ORIENT_EXTERN const char *orient_err_code(int err)
{
    if (err > ORIENT_EDAEMON_FIRST || err < ORIENT_EDAEMON_LAST)
        return NULL;
    return msg_err_name((enum msg_err)(ORIENT_EDAEMON - err));
}

/* "code: description" of each daemon error, built once at compile time. */
static const char *const daemon_texts[] = {
#define ERRORS_X_TEXT(e, s, d) s ": " d,
    MSG_ERRORS(ERRORS_X_TEXT)
#undef ERRORS_X_TEXT
};

ORIENT_EXTERN const char *orient_strerror(int err)
{
    if (err == 0)
        return "success";
    if (err <= ORIENT_EDAEMON_FIRST && err >= ORIENT_EDAEMON_LAST)
        return daemon_texts[ORIENT_EDAEMON - 1 - err];
    switch (err) {
#define ERRORS_X_CASE(name, value, text)                                                           \
    case ORIENT_##name:                                                                            \
        return text;
        ORIENT_ERRNO_MAP(ERRORS_X_CASE)
#undef ERRORS_X_CASE
    default:
        break;
    }
    /* uv_strerror allocates (and leaks) for a code it does not know: ask its name first. */
    char name[64];
    uv_err_name_r(err, name, sizeof name);
    return strncmp(name, "Unknown", 7) == 0 ? "unknown error" : uv_strerror(err);
}
