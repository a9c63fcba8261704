"""python/tests/support.py: what the orient package's tests share.

The real orientd comes from tests/integration/harness.py (imported, never edited): Daemon
starts $ORIENTD on a free loopback port. Added here: a UDP relay that can drop, hold back and
reorder datagrams between a client and the daemon; a scripted fake daemon for frames a real
one only sends by chance; a silent port; key files. Standard library only; every wait has a
deadline.
"""
import json
import os
import select
import socket
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
PYTHON_DIR = os.path.dirname(HERE)
REPO = os.path.dirname(PYTHON_DIR)
sys.path.insert(0, PYTHON_DIR)                              # orient, without PYTHONPATH too
sys.path.insert(0, os.path.join(REPO, "tests", "integration"))  # harness

import harness  # noqa: E402
import orient  # noqa: E402

Daemon = harness.Daemon
wait_until = harness.wait_until


def client(d, **kw):
    """An orient.Client of daemon d (timeouts short: a lost test fails fast)."""
    kw.setdefault("timeout", 0.5)
    return orient.Client(d.host, d.port, **kw)


class Relay:
    """A UDP relay between clients and orientd (or a fake), one upstream socket per client
    socket, so the daemon sees each client's own source as it would directly.

    up(msg, raw) and down(msg, raw) decide the fate of each datagram (msg parsed, or None):
    return a list of datagrams to pass on now (the datagram itself, nothing to drop it, or
    held ones too to reorder). They run in the relay's thread; .log lists (direction, msg)
    of everything that reached the relay. close() stops it."""

    def __init__(self, target, up=None, down=None):
        self.target = tuple(target)
        self.up = up or (lambda msg, raw: [raw])
        self.down = down or (lambda msg, raw: [raw])
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.port = self.front.getsockname()[1]
        self.addr = ("127.0.0.1", self.port)
        self._back = {}      # client address -> upstream socket
        self._client_of = {}  # upstream socket -> client address
        self.log = []
        self._lock = threading.Lock()
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def ops(self, direction, op):
        with self._lock:
            return [m for d, m in self.log if d == direction and m and m.get("op") == op]

    def _run(self):
        while not self._stop:
            socks = [self.front] + list(self._client_of)
            r, _, _ = select.select(socks, [], [], 0.02)
            for s in r:
                try:
                    data, addr = s.recvfrom(65536)
                except OSError:
                    continue
                msg = _parse(data)
                if s is self.front:
                    back = self._back.get(addr)
                    if back is None:
                        back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                        back.connect(self.target)
                        self._back[addr] = back
                        self._client_of[back] = addr
                    with self._lock:
                        self.log.append(("up", msg))
                    for out in self.up(msg, data):
                        try:
                            back.send(out)
                        except OSError:
                            pass
                else:
                    with self._lock:
                        self.log.append(("down", msg))
                    for out in self.down(msg, data):
                        self.front.sendto(out, self._client_of[s])

    def close(self):
        self._stop = True
        self._thread.join(5)
        self.front.close()
        for s in self._client_of:
            s.close()


def _parse(data):
    try:
        m = json.loads(data)
        return m if isinstance(m, dict) else None
    except ValueError:
        return None


class FakeDaemon:
    """A scripted stand-in for orientd: it does the cookie handshake like the real one (a
    challenge for a subscribe without its cookie, bad_cookie for a wrong one), answers
    subscribe with `subscribed` (expires as given) and unsubscribe with an ack, and sends
    the subscriber whatever frames the test pushes, exactly in that order. restart() makes
    it forget its cookie, as a restarted orientd does. .requests lists what it received."""

    def __init__(self, expires=10, hz=10, every=6):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.host, self.port = self.sock.getsockname()
        self.expires, self.hz, self.every = expires, hz, every
        self.cookie = "c0ffee%02d" % 1
        self.generation = 1
        self.subscriber = None
        self.requests = []
        self._lock = threading.Lock()
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def restart(self):
        with self._lock:
            self.generation += 1
            self.cookie = "c0ffee%02d" % self.generation
            self.subscriber = None

    def ops(self, op):
        with self._lock:
            return [r for r in self.requests if r.get("op") == op]

    def _reply(self, addr, msg, req):
        if "id" in req:
            msg["id"] = req["id"]
        self.sock.sendto(json.dumps(msg, separators=(",", ":")).encode(), addr)

    def _run(self):
        while not self._stop:
            if not select.select([self.sock], [], [], 0.02)[0]:
                continue
            try:
                data, addr = self.sock.recvfrom(65536)
            except OSError:
                continue
            req = _parse(data) or {}
            with self._lock:
                self.requests.append(req)
                cookie = self.cookie
            op = req.get("op")
            if op not in ("subscribe", "unsubscribe"):
                self._reply(addr, {"op": "error", "code": "unknown_op"}, req)
            elif "cookie" not in req:
                self._reply(addr, {"op": "challenge", "cookie": cookie}, req)
            elif req["cookie"] != cookie:
                self._reply(addr, {"op": "error", "code": "bad_cookie"}, req)
            elif op == "subscribe":
                with self._lock:
                    self.subscriber = addr
                self._reply(addr, {"op": "subscribed", "expires": self.expires, "hz": self.hz,
                                   "every": self.every}, req)
            else:
                with self._lock:
                    self.subscriber = None
                self._reply(addr, {"op": "ack"}, req)

    def push(self, *frames):
        """Sends frames (dicts, or bytes as they are) to the subscriber, in order."""
        with self._lock:
            to = self.subscriber
        assert to is not None, "nobody is subscribed"
        for f in frames:
            self.sock.sendto(f if isinstance(f, bytes) else
                             json.dumps(f, separators=(",", ":")).encode(), to)

    def close(self):
        self._stop = True
        self._thread.join(5)
        self.sock.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def frame(tick, objects=(), removed=(), full=False, part=(0, 1), t=None):
    """A state frame datagram as orientd writes it; objects are (name, q) or (name, q, p) or
    dicts."""
    objs = []
    for o in objects:
        if isinstance(o, dict):
            objs.append(o)
        else:
            e = {"name": o[0], "q": list(o[1])}
            if len(o) > 2:
                e["p"] = list(o[2])
            objs.append(e)
    return {"op": "state", "tick": tick, "t": t if t is not None else tick / 60.0,
            "full": full, "part": list(part), "objects": objs, "removed": list(removed)}


class Silent:
    """A UDP port that receives and never answers."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]

    def received(self):
        got = []
        while select.select([self.sock], [], [], 0)[0]:
            got.append(self.sock.recv(65536))
        return got

    def close(self):
        self.sock.close()


def free_port():
    """A UDP port nothing listens on (bound, read, released)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def key_line(name, secret, *perms):
    return "%s %s %s\n" % (name, secret.hex(), " ".join(perms))


def write_key_file(path, text, mode=0o600):
    """Writes a key file with mode (created with it: never readable by others meanwhile)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, mode)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(path, mode)
    return path


def deadline_loop(timeout):
    """Yields until timeout seconds pass (for polling loops with a deadline)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        yield end - time.monotonic()
