"""tests/integration/cli/clitest.py: what the orientctl tests share: running orientctl (the
build's binary from $ORIENTCTL) in the foreground or background, ports where nothing answers,
and parsing orientctl's documented human output. The daemon side is tests/integration's
harness (imported, never edited). Python 3 standard library only; every wait has a deadline.
"""
import json
import os
import select
import signal
import socket
import subprocess
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))  # tests/integration: harness.py

import harness  # noqa: E402  (after the path is set)

ORIENTCTL = os.environ.get("ORIENTCTL") or os.path.join(harness.REPO, "build", "client",
                                                        "orientctl")
SANITIZER_MARKS = ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:",
                   "SUMMARY: UndefinedBehaviorSanitizer")


class Result:
    """One finished orientctl run: rc, out, err (text), elapsed seconds."""

    def __init__(self, rc, out, err, elapsed):
        self.rc, self.out, self.err, self.elapsed = rc, out, err, elapsed

    def lines(self):
        return [l for l in self.out.split("\n") if l]

    def __repr__(self):
        return "Result(rc=%r, out=%r, err=%r)" % (self.rc, self.out[-2000:], self.err[-2000:])


def child_env(extra):
    """The environment orientctl runs in: no ORIENT_HOST/PORT leaking in, leak checks on."""
    e = dict(os.environ)
    e.pop("ORIENT_HOST", None)
    e.pop("ORIENT_PORT", None)
    e.setdefault("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=0")
    e.setdefault("UBSAN_OPTIONS", "print_stacktrace=1")
    if extra:
        e.update(extra)
    return e


def check_clean(test, err):
    """Fails test if err holds a sanitizer report."""
    for m in SANITIZER_MARKS:
        test.assertNotIn(m, err, "sanitizer report from orientctl:\n" + err[-4000:])


def run(*args, env=None, timeout=20.0):
    """Runs orientctl with args to completion; returns a Result."""
    t0 = time.monotonic()
    p = subprocess.run([ORIENTCTL] + [str(a) for a in args], stdin=subprocess.DEVNULL,
                       capture_output=True, env=child_env(env), timeout=timeout)
    return Result(p.returncode, p.stdout.decode(errors="replace"),
                  p.stderr.decode(errors="replace"), time.monotonic() - t0)


class Background:
    """orientctl running in the background (watch, monitor, spin): read its lines with a
    deadline, signal it, collect the rest."""

    def __init__(self, *args, env=None):
        self.proc = subprocess.Popen([ORIENTCTL] + [str(a) for a in args],
                                     stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, env=child_env(env))
        self._buf = b""
        self.lines = []

    def read_lines(self, n, timeout=5.0):
        """Waits until n lines in all have been read (or timeout); returns every line so far."""
        deadline = time.monotonic() + timeout
        fd = self.proc.stdout.fileno()
        while len(self.lines) < n:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            r, _, _ = select.select([fd], [], [], left)
            if not r:
                break
            chunk = os.read(fd, 65536)
            if not chunk:
                break
            self._buf += chunk
            *done, self._buf = self._buf.split(b"\n")
            self.lines += [l.decode(errors="replace") for l in done]
        return self.lines

    def signal(self, sig=signal.SIGINT):
        self.proc.send_signal(sig)

    def finish(self, timeout=10.0):
        """Waits for exit; returns a Result with every line (read ones included)."""
        t0 = time.monotonic()
        try:
            out, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate()
            raise AssertionError("orientctl did not exit within %.1f s; stderr: %s"
                                 % (timeout, err.decode(errors="replace")))
        rest = (self._buf + out).decode(errors="replace")
        text = "\n".join(self.lines + [rest]) if self.lines else rest
        return Result(self.proc.returncode, text, err.decode(errors="replace"),
                      time.monotonic() - t0)

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        for f in (self.proc.stdout, self.proc.stderr):
            if not f.closed:
                f.close()


class Silent:
    """A UDP socket that receives and never answers: orientctl must time out (exit 3) against
    it, and it tells whether anything was sent at all."""

    def __init__(self, family=socket.AF_INET):
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        self.sock.bind(("::1" if family == socket.AF_INET6 else "127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]

    def received(self):
        """The datagrams that arrived so far (without waiting)."""
        got = []
        while select.select([self.sock], [], [], 0)[0]:
            got.append(self.sock.recv(65536))
        return got

    def close(self):
        self.sock.close()


class Relay:
    """A UDP relay between one client and orientd that drops the state frames whose tick
    drop(tick) selects: frames lost on the way, as a subscriber would see them. Requests pass
    through upstream(bytes) -> bytes when given (to tamper with them). Everything else passes
    both ways. Runs in a thread until close(); .dropped lists the dropped ticks, .forwarded
    the forwarded ones."""

    def __init__(self, daemon_addr, drop=lambda tick: False, upstream=None):
        self.down = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the client's side
        self.down.bind(("127.0.0.1", 0))
        self.port = self.down.getsockname()[1]
        self.up = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the daemon's side
        self.up.connect(tuple(daemon_addr))
        self.drop, self.dropped, self.forwarded = drop, [], []
        self.upstream = upstream or (lambda data: data)
        self.client = None
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop:
            r, _, _ = select.select([self.down, self.up], [], [], 0.05)
            if self.down in r:
                data, self.client = self.down.recvfrom(65536)
                self.up.send(self.upstream(data))
            if self.up in r:
                data = self.up.recv(65536)
                if self.client is not None and not self._drops(data):
                    self.down.sendto(data, self.client)

    def _drops(self, data):
        try:
            m = json.loads(data)
        except ValueError:
            return False
        if m.get("op") != "state":
            return False
        if self.drop(m["tick"]):
            self.dropped.append(m["tick"])
            return True
        self.forwarded.append(m["tick"])
        return False

    def close(self):
        self._stop = True
        self._thread.join(5)
        self.down.close()
        self.up.close()


class FakeDaemon:
    """A scripted stand-in for orientd on a loopback port, for replies a real one never sends
    (numbers out of range, a list cursor that vanishes). answer(request) gives the datagrams to
    send back: str or bytes, as is, so that JSON which Python cannot write (1e999) can be sent;
    "{id}" in a str is replaced by the request's id. It does no cookie handshake. Runs in a
    thread until close(); .requests lists every request received (parsed), in order."""

    def __init__(self, answer):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.answer, self.requests, self.errors = answer, [], []
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop:
            if not select.select([self.sock], [], [], 0.05)[0]:
                continue
            data, addr = self.sock.recvfrom(65536)
            try:
                req = json.loads(data)
                self.requests.append(req)
                for reply in self.answer(req):
                    if isinstance(reply, str):
                        reply = reply.replace("{id}", json.dumps(req.get("id"))).encode()
                    self.sock.sendto(reply, addr)
            except Exception as e:  # noqa: BLE001  (reported by ops(), never lost in the thread)
                self.errors.append(repr(e))

    def ops(self, op):
        """The requests received with this op."""
        return [r for r in self.requests if r.get("op") == op]

    def close(self):
        self._stop = True
        self._thread.join(5)
        self.sock.close()
        assert not self.errors, self.errors

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def free_port():
    """A UDP port where nothing listens (bound, read, released): sends there are refused."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def parse_keys(text):
    """orientctl get's output: {key: [values...]} from 'key value...' lines."""
    out = {}
    for line in text.split("\n"):
        if line.strip():
            k, *v = line.split()
            out[k] = v
    return out


def floats(vals):
    return [float(v) for v in vals]


def euler_to_quat(seq, angles):
    """scipy's convention: upper-case intrinsic, lower-case extrinsic (w-first quaternion)."""
    axes = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}
    qs = [harness.axis_angle(axes[c.lower()], a) for c, a in zip(seq, angles)]
    if seq.isupper():  # intrinsic: q0 q1 q2
        return harness.qmul(harness.qmul(qs[0], qs[1]), qs[2])
    return harness.qmul(harness.qmul(qs[2], qs[1]), qs[0])  # extrinsic: q2 q1 q0


# ---- Poses: (q, p) pairs, q w-first, composed like orientd's tree (daemon/tree.h) ------------

def qrotate(q, v):
    """v rotated by q: q v q*."""
    r = harness.qmul(harness.qmul(harness.qnormalize(q), [0.0] + list(v)),
                     harness.qconj(harness.qnormalize(q)))
    return r[1:]


def compose(parent, local):
    """The world pose of a child whose parent's world pose is `parent`: (q_p q_l,
    p_p + rotate(q_p, p_l))."""
    (pq, pp), (lq, lp) = parent, local
    r = qrotate(pq, lp)
    return harness.qmul(pq, lq), [a + b for a, b in zip(pp, r)]


def relative(a, b):
    """The pose of b in the frame of a (both world poses): what lookup answers."""
    (aq, ap), (bq, bp) = a, b
    inv = harness.qconj(harness.qnormalize(aq))
    return harness.qmul(inv, bq), qrotate(inv, [y - x for x, y in zip(ap, bp)])


def close(a, b, eps):
    """True if the vectors a and b differ by less than eps in every component."""
    return len(a) == len(b) and all(abs(x - y) < eps for x, y in zip(a, b))
