"""tests/integration/harness.py: start a real orientd, talk to it over loopback UDP, stop it.

Shared by the daemon's integration tests (tests/integration) and the client's
(tests/integration/cli, which imports it and never edits it). Python 3 standard library only.
Every wait has a deadline; nothing sleeps for a fixed time.

Stable API
----------
ORIENTD                       path of the orientd under test: $ORIENTD, else build/daemon/orientd
REPO                          the repository root
Daemon(*args, ready_timeout=10, env=None, family=None)
    Starts `orientd --port 0 *args` (add --bind ::1 for IPv6), reads its first stdout line
    `orientd listening on udp://HOST:PORT`. Attributes: host ('127.0.0.1' or '::1'), port,
    addr (host, port), family (socket.AF_INET/AF_INET6), proc, listening_line.
    With --http-port in args (PORT or auto; not off or 0, either as two arguments or as
    --http-port=VALUE), it also reads the second line `orientd serving http://HOST:PORT/` within
    the same ready_timeout, and sets http_port, http_url ('http://HOST:PORT/', IPv6 in
    brackets), ws_url ('ws://HOST:PORT/ws') and serving_line; all four are None otherwise.
    .client(**kw) -> Client connected to it.
    .stop(timeout=10, sig=SIGTERM) -> stderr text; raises AssertionError unless the exit status
        is 0 and stderr holds no sanitizer report (ASan, LSan, UBSan).
    .stderr_text() -> stderr so far (complete after stop).
    .alive() -> True while the process runs.
    Context manager: `with Daemon() as d:` stops (and checks) on exit.
Client(addr, family=None, bind_port=0)
    A UDP socket. Counters: sent_bytes, recv_bytes, sent_datagrams, recv_datagrams.
    .send(msg) -> bytes sent; msg is a dict (JSON-encoded compactly), str or bytes.
    .recv(timeout=1.0) -> (dict or None if not JSON, raw bytes) or None on timeout.
    .recv_json(timeout=1.0) -> dict or None on timeout (non-JSON datagrams are skipped).
    .drain(timeout=0.0) -> how many queued datagrams it discarded.
    .request(msg, timeout=1.0) -> the first reply that is not a state frame (dict), or None.
        If msg has an "id", waits for the reply with that id. State frames that arrive
        meanwhile are kept, in order, for recv()/frames() (other replies are dropped).
    .handshake(msg, timeout=1.0) -> reply: sends msg (padded so the challenge may be sent), and
        if the answer is a challenge, sends it again with the cookie. Returns the final reply.
    .cookie() -> a fresh cookie for this socket's address (from the challenge that a padded
        subscribe without a cookie gets; it does not subscribe).
    .stats() -> dict of the stats reply (through the handshake).
    .subscribe(filter=None, hz=None, timeout=1.0, **extra) -> the subscribed reply (handshake).
    .unsubscribe(timeout=1.0) -> the ack.
    .frames(n=None, duration=None, timeout=2.0, until=None) -> list of complete Frame objects,
        parts assembled; stops after n frames, after duration seconds, or when until(frame) is
        true; returns what it has when timeout passes without a datagram.
    .close()
Frame: tick, t, full, parts, objects {name: [w,x,y,z]}, removed [names], datagrams [raw bytes]
FrameAssembler: .add(reply_dict, raw) -> Frame when all parts of a tick are in, else None
pad(msg, size=PAD_MIN) -> msg with a "pad" field so its JSON is at least size bytes
wait_until(pred, timeout=5.0, interval=0.005) -> the first truthy value of pred(), or None
load_malformed(path=None) -> [(code, description, datagram bytes)] from tests/fuzz/malformed.txt
Quaternion helpers (w-first lists): qmul, qconj, qnorm, qnormalize, qangle, qslerp,
    axis_angle(axis, angle) -> q
"""
import collections
import json
import math
import os
import re
import select
import signal
import socket
import subprocess
import tempfile
import time

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ORIENTD = os.environ.get("ORIENTD") or os.path.join(REPO, "build", "daemon", "orientd")



def _msg_h(name):
    """An integer limit of the codec, read from proto/msg.h: the one source of the protocol's
    rules, so the harness cannot drift from what the daemon and orientctl compile in."""
    with open(os.path.join(REPO, "proto", "msg.h"), encoding="utf-8") as f:
        m = re.search(r"^#define %s\s+(\d+)\s*$" % name, f.read(), re.M)
    assert m, name + " is not in proto/msg.h"
    return int(m.group(1))


# The amplification factor (RFC 9000 section 8) and the size a request that may be challenged
# is padded to (msg_pad in proto/msg.h).
AMPLIFICATION = _msg_h("MSG_AMPLIFICATION")
PAD_MIN = _msg_h("MSG_PAD_MIN")

_LISTEN_RE = re.compile(r"^orientd listening on udp://(\[([0-9a-fA-F:.]+)\]|([0-9.]+)):(\d+)$")
_SERVING_RE = re.compile(r"^orientd serving http://(\[([0-9a-fA-F:.]+)\]|([0-9.]+)):(\d+)/$")
_SANITIZER_MARKS = ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:",
                    "SUMMARY: UndefinedBehaviorSanitizer", "SUMMARY: AddressSanitizer")


def wait_until(pred, timeout=5.0, interval=0.005):
    """Calls pred until it returns something truthy (returned) or timeout seconds pass (None)."""
    deadline = time.monotonic() + timeout
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() >= deadline:
            return None
        time.sleep(interval)


def pad(msg, size=PAD_MIN):
    """msg (a dict) with a "pad" field making its compact JSON at least size bytes: a request
    that may be answered with a challenge must be big enough for the challenge to fit 3x (the
    rule of msg_pad in proto/msg.h, which orientctl and bench/ use)."""
    m = dict(msg)
    n = len(_encode(m))
    if n < size:
        m["pad"] = "x" * max(0, size - n - 9)
    return m


def _encode(msg):
    if isinstance(msg, bytes):
        return msg
    if isinstance(msg, str):
        return msg.encode()
    return json.dumps(msg, separators=(",", ":")).encode()


def _http_wanted(args):
    """True if args (orientd's) turn HTTP on: --http-port PORT|auto, or --http-port=..., the
    last one winning, as the daemon reads them; off and 0 leave it off."""
    value = None
    for i, a in enumerate(args):
        if a == "--http-port" and i + 1 < len(args):
            value = args[i + 1]
        elif a.startswith("--http-port="):
            value = a.split("=", 1)[1]
    return value is not None and value != "off" and value.strip("0") != ""


class Daemon:
    """One orientd process on an ephemeral port (see the module docstring)."""

    def __init__(self, *args, ready_timeout=10.0, env=None, family=None):
        self.args = [ORIENTD, "--port", "0"] + [str(a) for a in args]
        if family == socket.AF_INET6 and "--bind" not in args:
            self.args += ["--bind", "::1"]
        self._err = tempfile.TemporaryFile()
        e = dict(os.environ)
        # Leak checks at exit are the point of the SIGTERM test; keep them on everywhere.
        e.setdefault("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=0")
        e.setdefault("UBSAN_OPTIONS", "print_stacktrace=1")
        if env:
            e.update(env)
        self.proc = subprocess.Popen(self.args, stdout=subprocess.PIPE, stderr=self._err,
                                     stdin=subprocess.DEVNULL, env=e)
        self._stopped = False
        self._final_stderr = ""
        self._out = b""  # stdout read but not yet taken as a line
        deadline = time.monotonic() + ready_timeout
        line = self._read_line(ready_timeout)
        m = _LISTEN_RE.match(line or "")
        if not m:
            self.proc.kill()
            self.proc.wait()
            raise AssertionError("orientd did not announce itself: %r; stderr: %s"
                                 % (line, self.stderr_text()))
        self.listening_line = line
        self.host = m.group(2) or m.group(3)
        self.port = int(m.group(4))
        self.family = socket.AF_INET6 if m.group(2) else socket.AF_INET
        self.addr = (self.host, self.port)
        self.http_port = self.http_url = self.ws_url = self.serving_line = None
        if _http_wanted(self.args):
            line = self._read_line(deadline - time.monotonic())
            m = _SERVING_RE.match(line or "")
            if not m:
                self.proc.kill()
                self.proc.wait()
                raise AssertionError("orientd did not announce its HTTP port: %r; stderr: %s"
                                     % (line, self.stderr_text()))
            self.serving_line = line
            self.http_port = int(m.group(4))
            where = "%s:%d" % (m.group(1), self.http_port)  # the host as printed: [::1] bracketed
            self.http_url = "http://%s/" % where
            self.ws_url = "ws://%s/ws" % where

    def _read_line(self, timeout):
        """The next stdout line (without its newline), or None at the deadline; what follows
        it stays in self._out for the next call (both lines may come in one read)."""
        deadline = time.monotonic() + timeout
        fd = self.proc.stdout.fileno()
        while b"\n" not in self._out:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            r, _, _ = select.select([fd], [], [], left)
            if not r:
                return None
            chunk = os.read(fd, 4096)
            if not chunk:
                rest, self._out = self._out, b""
                return rest.decode(errors="replace") or None
            self._out += chunk
        line, self._out = self._out.split(b"\n", 1)
        return line.decode(errors="replace")

    def client(self, **kw):
        return Client(self.addr, family=self.family, **kw)

    def stderr_text(self):
        if self._err.closed:
            return self._final_stderr
        self._err.seek(0)
        return self._err.read().decode(errors="replace")

    def alive(self):
        return self.proc.poll() is None

    def stop(self, timeout=10.0, sig=signal.SIGTERM):
        """Signals orientd, waits for it, checks exit status 0 and no sanitizer report."""
        if self._stopped:
            return self.stderr_text()
        self._stopped = True
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            rc = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise AssertionError("orientd did not stop within %.1f s of signal %d" % (timeout, sig))
        finally:
            self.proc.stdout.close()
        err = self.stderr_text()
        self._final_stderr = err
        self._err.close()
        bad = [m for m in _SANITIZER_MARKS if m in err]
        if rc != 0 or bad:
            raise AssertionError("orientd exited %d%s; stderr:\n%s"
                                 % (rc, " with a sanitizer report" if bad else "", err[-6000:]))
        return err

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.stop()
        else:
            try:
                self.stop()
            except AssertionError:
                pass
        return False


class Frame:
    """A complete state frame: every part of one tick merged."""

    def __init__(self, tick, t, full, parts):
        self.tick, self.t, self.full, self.parts = tick, t, full, parts
        self.objects = {}  # name -> q
        self.entries = {}  # name -> the whole entry (q, and p, parent, omega, vel when sent)
        self.removed = []
        self.datagrams = []

    def __repr__(self):
        return "Frame(tick=%d, full=%s, %d objects, %d removed)" % (
            self.tick, self.full, len(self.objects), len(self.removed))


class FrameAssembler:
    """Collects the parts of state frames; a frame is complete when its n parts are in."""

    def __init__(self):
        self._pending = {}

    def add(self, reply, raw):
        tick = reply["tick"]
        i, n = reply["part"]
        f = self._pending.get(tick)
        if f is None:
            f = self._pending[tick] = (Frame(tick, reply["t"], reply["full"], n), set())
        frame, seen = f
        if i in seen:
            return None
        seen.add(i)
        frame.datagrams.append(raw)
        for o in reply.get("objects", []):
            frame.objects[o["name"]] = o["q"]
            frame.entries[o["name"]] = o
        frame.removed.extend(reply.get("removed", []))
        if len(seen) == n:
            del self._pending[tick]
            # parts of older ticks that never completed are lost for good
            for k in [k for k in self._pending if k < tick]:
                del self._pending[k]
            return frame
        return None


class Client:
    """A UDP client of orientd (see the module docstring)."""

    def __init__(self, addr, family=None, bind_port=0):
        self.addr = tuple(addr)
        if family is None:
            family = socket.AF_INET6 if ":" in self.addr[0] else socket.AF_INET
        self.family = family
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.sock.bind(("::1" if family == socket.AF_INET6 else "127.0.0.1", bind_port))
        self.sent_bytes = self.recv_bytes = 0
        self.sent_datagrams = self.recv_datagrams = 0
        self._assembler = FrameAssembler()
        self._next_id = 1
        # state frames that arrived while request() waited for its reply, oldest first
        self._stash = collections.deque(maxlen=100000)

    def close(self):
        self.sock.close()

    def __enter__(self):
        return self

    def __exit__(self, *a):
        self.close()
        return False

    def send(self, msg):
        data = _encode(msg)
        self.sock.sendto(data, self.addr)
        self.sent_bytes += len(data)
        self.sent_datagrams += 1
        return len(data)

    def recv(self, timeout=1.0):
        if self._stash:
            return self._stash.popleft()
        return self._recv_sock(timeout)

    def _recv_sock(self, timeout):
        r, _, _ = select.select([self.sock], [], [], max(0.0, timeout))
        if not r:
            return None
        raw, _ = self.sock.recvfrom(65536)
        self.recv_bytes += len(raw)
        self.recv_datagrams += 1
        try:
            return json.loads(raw), raw
        except ValueError:
            return None, raw

    def recv_json(self, timeout=1.0):
        deadline = time.monotonic() + timeout
        while True:
            got = self.recv(deadline - time.monotonic())
            if got is None:
                return None
            if got[0] is not None:
                return got[0]

    def drain(self, timeout=0.0):
        """Discards whatever is queued (waiting at most timeout for the first datagram)."""
        n = 0
        while self.recv(timeout) is not None:
            n += 1
            timeout = 0.0
        return n

    def request(self, msg, timeout=1.0):
        self.send(msg)
        want = msg.get("id") if isinstance(msg, dict) else None
        deadline = time.monotonic() + timeout
        while True:
            got = self._recv_sock(deadline - time.monotonic())
            if got is None:
                return None
            r = got[0]
            if r is None:
                continue
            if r.get("op") == "state":
                # kept for recv()/frames(): a request in the middle of a stream loses no frame
                self._stash.append(got)
                continue
            if want is not None and r.get("id") != want:
                continue
            return r

    def handshake(self, msg, timeout=1.0):
        msg = pad(msg)
        r = self.request(msg, timeout)
        if r is not None and r.get("op") == "challenge":
            m = dict(msg)
            m["cookie"] = r["cookie"]
            r = self.request(m, timeout)
        return r

    def cookie(self, timeout=1.0):
        r = self.request(pad({"op": "subscribe", "id": "cookie"}), timeout)
        assert r is not None and r.get("op") == "challenge", r
        return r["cookie"]

    def stats(self, timeout=1.0):
        r = self.handshake({"op": "stats", "id": "stats-%d" % self._take_id()}, timeout)
        assert r is not None and r.get("op") == "stats", r
        return r

    def subscribe(self, filter=None, hz=None, timeout=1.0, **extra):
        m = {"op": "subscribe", "id": "sub-%d" % self._take_id()}
        if filter is not None:
            m["filter"] = filter
        if hz is not None:
            m["hz"] = hz
        m.update(extra)
        return self.handshake(m, timeout)

    def unsubscribe(self, timeout=1.0):
        """Ends this socket's subscription: it needs a proven address (the cookie handshake)."""
        return self.handshake({"op": "unsubscribe", "id": "unsub-%d" % self._take_id()}, timeout)

    def _take_id(self):
        self._next_id += 1
        return self._next_id

    def frames(self, n=None, duration=None, timeout=2.0, until=None):
        out = []
        end = time.monotonic() + duration if duration is not None else None
        while n is None or len(out) < n:
            now = time.monotonic()
            wait = timeout if end is None else min(timeout, end - now)
            if end is not None and now >= end:
                break
            got = self.recv(wait)
            if got is None:
                if end is not None and time.monotonic() < end:
                    continue
                break
            r, raw = got
            if r is None or r.get("op") != "state":
                continue
            f = self._assembler.add(r, raw)
            if f is not None:
                out.append(f)
                if until is not None and until(f):
                    break
        return out


def load_malformed(path=None):
    """The codec's malformed-datagram table: [(code, description, datagram bytes)]."""
    path = path or os.path.join(REPO, "tests", "fuzz", "malformed.txt")
    cases = []
    with open(path, "rb") as f:
        for line in f.read().split(b"\n"):
            if not line or line.startswith(b"#"):
                continue
            code, desc, data = line.split(b"\t", 2)
            cases.append((code.decode(), desc.decode(), _unescape(data)))
    return cases


def _unescape(s):
    out = bytearray()
    i = 0
    while i < len(s):
        c = s[i:i + 1]
        if c == b"\\" and s[i + 1:i + 2] == b"x":
            out.append(int(s[i + 2:i + 4], 16))
            i += 4
        elif c == b"\\" and s[i + 1:i + 2] == b"\\":
            out += b"\\"
            i += 2
        elif c == b"\\" and s[i + 1:i + 2] == b"{":
            j = s.index(b"}", i)
            out += s[j + 1:j + 2] * int(s[i + 2:j])
            i = j + 2
        else:
            out += c
            i += 1
    return bytes(out)


# ---- Quaternions, w-first lists ----------------------------------------------------------

def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return [aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw]


def qconj(q):
    return [q[0], -q[1], -q[2], -q[3]]


def qnorm(q):
    return math.sqrt(sum(c * c for c in q))


def qnormalize(q):
    n = qnorm(q)
    return [c / n for c in q]


def qangle(a, b):
    """Rotation angle between two orientations, in [0, pi]; q and -q alike. atan2 of the
    relative rotation's vector and scalar parts: exact near 0, where acos(dot) loses 1e-8."""
    r = qmul(qconj(qnormalize(a)), qnormalize(b))
    v = math.sqrt(r[1] * r[1] + r[2] * r[2] + r[3] * r[3])
    return 2.0 * math.atan2(v, abs(r[0]))


def qrotate(q, v):
    """v rotated by unit q: the vector part of q (0, v) q*."""
    r = qmul(qmul(q, [0.0] + list(v)), qconj(q))
    return r[1:]


def pose_mul(a, b):
    """Pose a then b in a's frame, poses as (q, p): (qa qb, pa + rotate(qa, pb))."""
    return qmul(a[0], b[0]), [x + y for x, y in zip(a[1], qrotate(a[0], b[1]))]


def pose_inv(a):
    c = qconj(a[0])
    return c, [-x for x in qrotate(c, a[1])]


def axis_angle(axis, angle):
    n = math.sqrt(sum(c * c for c in axis))
    s = math.sin(angle / 2) / n
    return [math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s]


def qslerp(a, b, t):
    d = sum(x * y for x, y in zip(a, b))
    if d < 0:
        b, d = [-c for c in b], -d
    if d > 0.9995:
        return qnormalize([x + t * (y - x) for x, y in zip(a, b)])
    th = math.acos(d)
    sa, sb = math.sin((1 - t) * th) / math.sin(th), math.sin(t * th) / math.sin(th)
    return [sa * x + sb * y for x, y in zip(a, b)]
