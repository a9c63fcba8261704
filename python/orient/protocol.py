"""orient.protocol: the rules of docs/PROTOCOL.md that a client applies before sending.

Limits (the numbers of proto/msg.h, which the tests compare against it), the compact JSON
encoding, the padding of requests that may be challenged, request signing (key, ctr, tag) and
the key file. Checks mirror the daemon's, each raising orient.Error with the code the daemon
would answer, so a fire-and-forget update that could never apply fails at the call instead of
in an error datagram nobody reads. Nothing here touches a socket.
"""
import hashlib
import json
import math
import os
import re
import stat
import threading
import time

from .errors import Error, KeyFileError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 47800            # MSG_DEFAULT_PORT
NAME_MAX = 64                   # MSG_NAME_MAX: names are 1..64 of [A-Za-z0-9_.:/-]
GLOB_MAX = 128                  # MSG_GLOB_MAX
FILTER_MAX = 16                 # MSG_FILTER_MAX: globs per filter
REQUEST_MAX = 65507             # MSG_REQUEST_MAX_DEFAULT: orientd's default --max-request
BATCH_MAX = 4096                # MSG_BATCH_MAX: items per batch datagram
SEQ_MAX = 4294967295            # MSG_SEQ_MAX
HZ_MIN, HZ_MAX = 0.1, 1000.0    # MSG_HZ_MIN, MSG_HZ_MAX
TAU_MS_MAX = 3600000            # MSG_TAU_MS_MAX: an object's own tau_ms is 0..3600000
DELAY_MS_MAX = 60000            # MSG_DELAY_MS_MAX: its own delay_ms is 0..60000, or "auto"
COOKIE_HEX_MAX = 64             # MSG_COOKIE_HEX_MAX
# A request that may be challenged is padded to this many bytes while the client has no
# cookie (MSG_PAD_MIN): the daemon answers an unproven address with at most 3 times the
# request's bytes (MSG_AMPLIFICATION), and a challenge needs about 111.
PAD_MIN = 48
AMPLIFICATION = 3
KEY_NAME_MAX = 32               # MSG_KEY_NAME_MAX
CTR_MAX = 9007199254740991      # MSG_CTR_MAX: 2^53 - 1, exact in every JSON library
SECRET_BYTES = 32               # AUTH_SECRET_BYTES
TAG_BYTES = 16                  # AUTH_TAG_BYTES

# The ops whose answer to an unproven address is a challenge (the last column of MSG_OPS).
CHALLENGED_OPS = frozenset(("get", "list", "stats", "subscribe", "unsubscribe", "lookup"))
MODES = ("snap", "follow", "interp")
FRAMES = ("world", "local")
SPACES = ("world", "local")
# The 24 Euler sequences: upper case intrinsic, lower case extrinsic.
ORDERS = frozenset(
    s for base in ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX",
                   "XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ")
    for s in (base, base.lower()))

_NAME_RE = re.compile(r"[A-Za-z0-9_.:/-]{1,%d}\Z" % NAME_MAX)
_KEY_NAME_RE = re.compile(r"[A-Za-z0-9_.-]{1,%d}\Z" % KEY_NAME_MAX)
_HEX64_RE = re.compile(r"[0-9a-fA-F]{64}\Z")


class _Unchanged:
    """The type of UNCHANGED (a sentinel with a readable repr for help())."""

    __slots__ = ()

    def __repr__(self):
        return "UNCHANGED"

    def __reduce__(self):
        return "UNCHANGED"


# The default of `parent`, `tau_ms` and `delay_ms`: send no such field, so the object keeps
# what it has. None sends null: for parent, detach; for tau_ms and delay_ms, back to the
# daemon's --smoothing-ms and --interp-delay-ms.
UNCHANGED = _Unchanged()


def dumps(msg):
    """msg (a dict) as compact JSON bytes; NaN and infinities are refused (ValueError), since
    JSON has no such numbers and orientd would answer bad_json."""
    return json.dumps(msg, separators=(",", ":"), allow_nan=False,
                      ensure_ascii=True).encode()


def pad(data, size=PAD_MIN):
    """data (compact JSON bytes of an object) with an ignored "pad" member making it at least
    size bytes, as msg_pad in proto/msg_encode.c does; returned unchanged when long enough."""
    if len(data) >= size:
        return data
    empty = data == b"{}"
    fixed = len(data) - 1 + (0 if empty else 1) + len(b'"pad":"') + 2
    fill = max(0, size - fixed)
    return data[:-1] + (b"" if empty else b",") + b'"pad":"' + b"x" * fill + b'"}'


# ---- Checks, each with the daemon's code -------------------------------------------------

def _local(code, detail):
    return Error(code, detail + " (checked before sending)", local=True)


def check_name(name, field="name"):
    """name, if it is a valid object name; else Error bad_type or bad_name."""
    if not isinstance(name, str):
        raise _local("bad_type", "%s must be a string" % field)
    if not _NAME_RE.match(name):
        raise _local("bad_name", "%s must be 1 to 64 of A-Z a-z 0-9 _ . : / -" % field)
    return name


def check_glob(glob):
    """glob, if orientd can take it (1..128 bytes of printable ASCII, no space)."""
    if not isinstance(glob, str):
        raise _local("bad_type", "a glob must be a string")
    if not 1 <= len(glob) <= GLOB_MAX or any(not 0x21 <= ord(c) <= 0x7e for c in glob):
        raise _local("bad_value", "a glob is 1 to 128 bytes of printable ASCII, no space")
    return glob


def filter_field(globs):
    """The "filter" value for a tuple of globs: None to leave it out (no globs, or only "*",
    which selects every name and costs nothing without a filter), a string for one glob, a
    list for several."""
    if isinstance(globs, str):
        globs = (globs,)
    globs = [check_glob(g) for g in globs]
    if not globs or all(g == "*" for g in globs):
        return None
    if len(globs) > FILTER_MAX:
        raise _local("bad_value", "a filter has at most 16 globs")
    return globs[0] if len(globs) == 1 else globs


def number(v, field):
    """v as a JSON number: an int when it is integral (shorter on the wire), else a float.
    Error bad_type for a non-number (bool included), non_finite for NaN or an infinity."""
    if isinstance(v, (bool, str, bytes)):
        raise _local("bad_type", "%s must be a number" % field)
    if not isinstance(v, (int, float)):
        try:
            v = float(v)    # numpy scalars and other number types
        except (TypeError, ValueError):
            raise _local("bad_type", "%s must be a number" % field) from None
    try:
        f = float(v)
    except OverflowError:       # an int beyond the doubles
        f = math.inf
    if not math.isfinite(f):
        raise _local("non_finite", "%s must be finite" % field)
    if f.is_integer() and abs(f) < 2 ** 53:
        return int(f)
    return f


def vector(v, n, field, code="bad_value"):
    """v (any sequence of n numbers) as a list of JSON numbers; a wrong length is code."""
    if isinstance(v, (str, bytes)) or not hasattr(v, "__iter__"):
        raise _local("bad_type", "%s must be an array of %d numbers" % (field, n))
    out = [number(c, field) for c in v]
    if len(out) != n:
        raise _local(code, "%s needs %d numbers" % (field, n))
    return out


def orientation(fields, q=None, axis=None, angle=None, rotvec=None, euler=None, order=None,
                deg=False, qname="q"):
    """Adds exactly one orientation form to fields (a dict); returns whether one was given.
    q is (w, x, y, z) or a mapping with keys w, x, y, z. Errors as the daemon's."""
    forms = sum(x is not None for x in (q, axis if axis is not None else angle, rotvec,
                                        euler if euler is not None else order))
    if forms > 1:
        raise _local("bad_orientation", "give one orientation: %s, axis and angle, rotvec, "
                     "or euler and order" % qname)
    if q is not None:
        if hasattr(q, "keys"):
            q = [q[k] for k in "wxyz"]
        qq = vector(q, 4, qname, "bad_orientation")
        if math.sqrt(sum(float(c) * float(c) for c in qq)) < 1e-9:
            raise _local("zero_quaternion", "%s has a norm below 1e-9" % qname)
        fields["q"] = qq
    elif axis is not None or angle is not None:
        if axis is None or angle is None:
            raise _local("missing_field", "axis and angle go together")
        fields["axis"] = vector(axis, 3, "axis", "bad_orientation")
        fields["angle"] = number(angle, "angle")
    elif rotvec is not None:
        fields["rotvec"] = vector(rotvec, 3, "rotvec", "bad_orientation")
    elif euler is not None or order is not None:
        if euler is None or order is None:
            raise _local("missing_field", "euler and order go together")
        if order not in ORDERS:
            raise _local("bad_order", "order is one of the 24 Euler sequences, e.g. ZYX")
        fields["euler"] = vector(euler, 3, "euler", "bad_orientation")
        fields["order"] = order
    else:
        return False
    if deg:
        fields["deg"] = True
    return True


def setting(v, field, limit, auto_ok=False):
    """The JSON value of an object's own smoothing setting (tau_ms, delay_ms): None (null: the
    daemon's), a number of ms in 0..limit (an int when integral), or, where auto_ok, "auto".
    Errors as the daemon's: another string is bad_value ("auto" for tau_ms bad_type), another
    type bad_type, a number out of range bad_value, NaN or an infinity non_finite."""
    if v is None:
        return None
    if isinstance(v, str):
        if auto_ok and v == "auto":
            return v
        if auto_ok:
            raise _local("bad_value", '%s is a number of ms, "auto" or None' % field)
        raise _local("bad_type", "%s must be a number or None" % field)
    ms = number(v, field)
    if not 0 <= ms <= limit:
        raise _local("bad_value", "%s is 0..%d" % (field, limit))
    return ms           # number() gives -0.0 as 0


def update_fields(op, name, parent, seq, t, mode, teleport, tau_ms=UNCHANGED,
                  delay_ms=UNCHANGED):
    """The fields every set and rotate shares, checked."""
    m = {"op": op, "name": check_name(name)}
    if parent is not UNCHANGED:
        m["parent"] = None if parent is None else check_name(parent, "parent")
    if seq is not None:
        if isinstance(seq, bool) or not isinstance(seq, int):
            raise _local("bad_type", "seq must be an integer")
        if not 0 <= seq <= SEQ_MAX:
            raise _local("bad_value", "seq is 0..4294967295")
        m["seq"] = seq
    if t is not None:
        m["t"] = number(t, "t")
    if mode is not None:
        if mode not in MODES:
            raise _local("bad_value", "mode is snap, follow or interp")
        m["mode"] = mode
    if tau_ms is not UNCHANGED:
        m["tau_ms"] = setting(tau_ms, "tau_ms", TAU_MS_MAX)
    if delay_ms is not UNCHANGED:
        m["delay_ms"] = setting(delay_ms, "delay_ms", DELAY_MS_MAX, auto_ok=True)
    if teleport:
        m["teleport"] = True
    return m


# ---- Authentication ----------------------------------------------------------------------

# Counters are per key, not per socket: the daemon keeps one replay window per key, so every
# request signed with a key in this process must have a counter above the last one, whichever
# Client or Subscription sends it. Guarded by the lock; this is the package's only shared state.
_counters = {}
_counters_lock = threading.Lock()


def next_counter(key_name):
    """The next ctr for key_name: the time in microseconds since 1970, strictly above the last
    one handed out for that key in this process (PROTOCOL.md "Authentication")."""
    with _counters_lock:
        now = time.time_ns() // 1000
        ctr = max(now, _counters.get(key_name, 0) + 1)
        _counters[key_name] = ctr
        return ctr


class Key:
    """A key's name and its 32-byte secret; signs requests."""

    __slots__ = ("name", "secret")

    def __init__(self, name, secret):
        if not isinstance(name, str) or not _KEY_NAME_RE.match(name):
            raise ValueError("a key name is 1 to 32 of A-Z a-z 0-9 _ . -")
        if isinstance(secret, str):
            if not _HEX64_RE.match(secret):
                raise ValueError("a secret is 64 hex digits (32 bytes)")
            secret = bytes.fromhex(secret)
        if not isinstance(secret, (bytes, bytearray)) or len(secret) != SECRET_BYTES:
            raise ValueError("a secret is 32 bytes")
        self.name = name
        self.secret = bytes(secret)

    def __repr__(self):
        return "Key(%r, <secret>)" % (self.name,)   # never print the secret

    def sign(self, msg, ctr=None):
        """msg (a dict) as the bytes of an authenticated request: "key", "ctr" and, last,
        "tag", the keyed BLAKE2b-128 of the bytes written with "tag":"" (PROTOCOL.md
        "Authentication")."""
        m = {k: v for k, v in msg.items() if k not in ("key", "ctr", "tag")}
        m["key"] = self.name
        m["ctr"] = next_counter(self.name) if ctr is None else ctr
        m["tag"] = ""
        body = dumps(m)
        assert body.endswith(b'"tag":""}')
        tag = hashlib.blake2b(body, key=self.secret, digest_size=TAG_BYTES).hexdigest()
        return body[:-2] + tag.encode() + b'"}'


def load_key_file(path, name=None):
    """The Key named `name` from the key file at path (orientd's --keys format,
    `NAME SECRET PERMISSION...` a line, '#' comments), or its only key when name is None.

    Raises KeyFileError for a file that cannot be opened, is not a regular file, may be read
    or written by group or others (chmod 600 it), has a malformed line or a duplicate name,
    or holds no key of that name (or several, with no name given)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    except OSError as e:
        raise KeyFileError("%s: %s" % (path, e.strerror)) from None
    st = os.fstat(fd)       # the file opened, not a name that may change meanwhile
    why = None
    if not stat.S_ISREG(st.st_mode):
        why = "not a regular file"
    elif st.st_mode & (stat.S_IRGRP | stat.S_IWGRP | stat.S_IROTH | stat.S_IWOTH):
        why = "readable or writable by group or others (chmod 600 it)"
    if why is not None:
        os.close(fd)
        raise KeyFileError("%s: %s" % (path, why))
    with os.fdopen(fd, "rb") as f:
        text = f.read().decode("utf-8", errors="replace")
    keys = {}
    for lineno, line in enumerate(text.split("\n"), 1):
        fields = line.split("#", 1)[0].split()
        if not fields:
            continue
        why = _key_line_problem(fields)
        if why is None and fields[0] in keys:
            why = "a duplicate name"
        if why is not None:
            raise KeyFileError("%s:%d: %s" % (path, lineno, why))
        keys[fields[0]] = fields[1]
    if name is not None:
        if name not in keys:
            raise KeyFileError("%s: no key of that name (%s)" % (path, name))
        return Key(name, keys[name])
    if len(keys) != 1:
        why = "holds several keys: name one" if keys else "holds no key"
        raise KeyFileError("%s: %s" % (path, why))
    (only, secret), = keys.items()
    return Key(only, secret)


def _key_line_problem(fields):
    """Why a key file line (split into fields) is malformed, or None."""
    if not _KEY_NAME_RE.match(fields[0]):
        return "the name must be 1 to 32 of A-Z a-z 0-9 _ . -"
    if len(fields) < 2 or not _HEX64_RE.match(fields[1]):
        return "the secret must be 64 hex digits (orientctl keygen prints a key line)"
    perms = fields[2:]
    if not perms:
        return "a key needs at least one permission (read:GLOB, write:GLOB or admin)"
    if len(perms) > 16:
        return "more than 16 permissions"
    for p in perms:
        if p == "admin":
            continue
        kind, _, glob = p.partition(":")
        if kind not in ("read", "write") or not glob:
            return "a permission is read:GLOB, write:GLOB or admin"
        if len(glob) > GLOB_MAX:
            return "a glob is at most 128 bytes"
    return None
