"""orient.errors: the exceptions of the orient package.

Every failure the daemon reports becomes an Error carrying the protocol's error code
(docs/PROTOCOL.md "Error codes"); a request with no answer becomes a Timeout. Mistakes the
package can see before sending (a name with a space, a NaN) raise the same Error with the code
the daemon would have answered, so callers handle both the same way.
"""

# The error codes of docs/PROTOCOL.md, in its order (MSG_ERRORS in proto/msg.h). The list is
# fixed except for additions; an unknown code from a newer daemon is passed through unchanged.
ERROR_CODES = (
    "bad_json", "not_object", "unknown_op", "missing_field", "bad_type", "bad_value",
    "bad_string", "bad_name", "bad_orientation", "non_finite", "zero_quaternion", "bad_order",
    "duplicate_key", "too_large", "stale", "unknown_name", "cycle", "too_deep",
    "too_many_objects", "too_many_subscribers", "rate_limited", "bad_cookie", "bad_auth",
    "replayed", "forbidden", "internal",
)


class Error(Exception):
    """An error reply from orientd, or a request refused before it was sent.

    Attributes:
        code: the protocol's error code, e.g. "unknown_name" ("timeout" for a Timeout).
        detail: a short text for people ("" when the daemon sent none); do not parse it.
        id: the id of the request it answers, when known, else None.
        local: True when the package refused the request itself and sent nothing.
    """

    def __init__(self, code, detail="", id=None, local=False):
        self.code = code
        self.detail = detail or ""
        self.id = id
        self.local = local
        super().__init__(code, self.detail)

    def __str__(self):
        if self.detail:
            return "%s: %s" % (self.code, self.detail)
        return self.code

    def __repr__(self):
        return "%s(%r, %r)" % (type(self).__name__, self.code, self.detail)


class Timeout(Error, TimeoutError):
    """No answer to a request after every attempt (code "timeout").

    A subclass of both orient.Error and the built-in TimeoutError, so either `except` catches
    it. The detail names the address and says whether the system reported it unreachable
    (ICMP port unreachable: nothing listens there).
    """

    def __init__(self, detail="", id=None):
        Error.__init__(self, "timeout", detail, id)


class KeyFileError(ValueError):
    """A key file that cannot be used: unreadable, readable or writable by group or others, a
    malformed line, a duplicate name, or no key of the name asked for. The message says
    "PATH:LINE: why" or "PATH: why", as orientd and orientctl do."""
