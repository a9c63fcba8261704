"""WebSocket and HTTP (--http-port): one protocol on two transports. A WebSocket subscriber and a
UDP subscriber of one group get byte-identical frames; sets cross from one transport to the
other; requests answer alike, never challenged over WebSocket; a reader that stops is closed
(4001) with the daemon's memory bounded, and one that lags gets keyframes only and then a full
frame of its own; --max-ws (1013); binary (1003), oversized (1009, also fragmented), bad UTF-8
(1007), a foreign Origin (1008), idleness (4002), paths that cannot upgrade; closing ends the
subscription; the daemon stops cleanly with connections open; the HTTP files.

Runs under Debian's /usr/bin/python3 with python3-websockets 10.4 (scripts/install-deps.sh).
Each test has its deadlines (asyncio.wait_for, await_until); nothing sleeps for a fixed time
where a condition can be waited for."""
import asyncio
import base64
import hashlib
import json
import os
import re
import socket
import struct
import tempfile
import time
import unittest
import urllib.error
import urllib.request

import harness
from harness import Daemon, axis_angle, qangle

try:
    import websockets
    import websockets.exceptions
except ImportError:  # pragma: no cover: reported by skipUnless below
    websockets = None

NEED_WS = unittest.skipUnless(
    websockets is not None,
    "python3-websockets is not installed for this interpreter: run scripts/install-deps.sh "
    "(test_ws runs under Debian's /usr/bin/python3)")

THREE_JS = "/usr/share/javascript/three/build/three.module.js"
GUID = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11"  # RFC 6455 section 1.3


def encode(msg):
    if isinstance(msg, str):
        return msg
    return json.dumps(msg, separators=(",", ":"))


def run(coro, timeout=15.0):
    """Runs one test's coroutine on a fresh loop, failing it after timeout seconds."""
    return asyncio.run(asyncio.wait_for(coro, timeout))


async def await_until(pred, timeout=5.0, interval=0.01):
    """harness.wait_until for coroutines: the loop runs (websockets answers a close) meanwhile.
    pred is a plain function (a UDP stats request is fast); its first truthy value, or None."""
    deadline = time.monotonic() + timeout
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() >= deadline:
            return None
        await asyncio.sleep(interval)


def connect(d, path="/ws", origin=None):
    """A websockets connection to d (no keepalive pings of its own: idleness is the daemon's)."""
    url = d.ws_url if path == "/ws" else d.ws_url[:-len("/ws")] + path
    return websockets.connect(url, origin=origin, max_size=None, max_queue=None,
                              ping_interval=None, open_timeout=5, close_timeout=2)


def own_origin(d):
    """The Origin of a page this orientd served: http://HOST:PORT."""
    return d.http_url.rstrip("/")


async def closed(ws, timeout=3.0):
    """(code, reason) of the close frame the daemon sent, once ws has closed."""
    await asyncio.wait_for(ws.wait_closed(), timeout)
    return ws.close_code, ws.close_reason


def rss_kib(pid):
    with open("/proc/%d/status" % pid, encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise AssertionError("no VmRSS for %d" % pid)


def ws_stats(c):
    return c.stats()["ws"]


class WS:
    """One websockets connection speaking the protocol: requests, frames, stashed frames."""

    def __init__(self, ws):
        self.ws = ws
        self.assembler = harness.FrameAssembler()
        self.stash = []  # (dict, raw bytes) of state frames that came while request() waited
        self.sent_bytes = 0
        self.recv_bytes = 0

    async def send(self, msg):
        text = encode(msg)
        await self.ws.send(text)
        self.sent_bytes += len(text.encode())

    async def recv(self, timeout=2.0):
        """(dict, raw bytes) of the next message, or None after timeout."""
        if self.stash:
            return self.stash.pop(0)
        try:
            text = await asyncio.wait_for(self.ws.recv(), max(0.0, timeout))
        except asyncio.TimeoutError:
            return None
        assert isinstance(text, str), "a binary message from the daemon: %r" % text[:80]
        raw = text.encode()
        self.recv_bytes += len(raw)
        return json.loads(text), raw

    async def request(self, msg, timeout=2.0):
        """The reply with msg's id (state frames meanwhile are kept for frames())."""
        await self.send(msg)
        want = msg.get("id")
        deadline = time.monotonic() + timeout
        kept = []
        try:
            while True:
                try:
                    text = await asyncio.wait_for(self.ws.recv(),
                                                  max(0.0, deadline - time.monotonic()))
                except asyncio.TimeoutError:
                    return None
                raw = text.encode()
                self.recv_bytes += len(raw)
                r = json.loads(text)
                if r.get("op") in ("state", "tap"):
                    kept.append((r, raw))
                    continue
                if want is None or r.get("id") == want:
                    return r
        finally:
            self.stash.extend(kept)

    async def frames(self, n=None, duration=None, timeout=2.0, until=None):
        """As harness.Client.frames: complete frames, parts assembled."""
        out = []
        end = time.monotonic() + duration if duration is not None else None
        while n is None or len(out) < n:
            now = time.monotonic()
            if end is not None and now >= end:
                break
            got = await self.recv(timeout if end is None else min(timeout, end - now))
            if got is None:
                if end is not None and time.monotonic() < end:
                    continue
                break
            r, raw = got
            if r.get("op") != "state":
                continue
            f = self.assembler.add(r, raw)
            if f is not None:
                out.append(f)
                if until is not None and until(f):
                    break
        return out


class RawWS:
    """A WebSocket client on a bare TCP socket, for what websockets will not do: send bytes that
    are not UTF-8 as text, or stop reading with a tiny receive buffer. Synchronous; every read
    has a deadline."""

    def __init__(self, d, path="/ws", origin=None, rcvbuf=None, timeout=5.0):
        self.sock = socket.socket(d.family, socket.SOCK_STREAM)
        if rcvbuf is not None:  # before connect: the window it offers stays small
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.sock.settimeout(timeout)
        self.sock.connect((d.host, d.http_port))
        key = base64.b64encode(os.urandom(16)).decode()
        host = ("[%s]:%d" if d.family == socket.AF_INET6 else "%s:%d") % (d.host, d.http_port)
        head = ["GET %s HTTP/1.1" % path, "Host: " + host, "Upgrade: websocket",
                "Connection: Upgrade", "Sec-WebSocket-Key: " + key, "Sec-WebSocket-Version: 13"]
        if origin is not None:
            head.append("Origin: " + origin)
        self.sock.sendall(("\r\n".join(head) + "\r\n\r\n").encode())
        self._buf = b""
        deadline = time.monotonic() + timeout
        while b"\r\n\r\n" not in self._buf:
            self._fill(deadline)
        response, self._buf = self._buf.split(b"\r\n\r\n", 1)
        lines = response.decode("latin-1").split("\r\n")
        self.status = int(lines[0].split()[1])
        self.headers = dict((k.strip().lower(), v.strip())
                            for k, v in (ln.split(":", 1) for ln in lines[1:] if ":" in ln))
        want = base64.b64encode(hashlib.sha1((key + GUID).encode()).digest()).decode()
        if self.status == 101 and self.headers.get("sec-websocket-accept") != want:
            raise AssertionError("bad Sec-WebSocket-Accept: %r" % self.headers)

    def _fill(self, deadline):
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError("no data from the daemon in time")
        self.sock.settimeout(left)
        chunk = self.sock.recv(65536)
        if not chunk:
            raise EOFError("the daemon closed the TCP connection")
        self._buf += chunk

    def _take(self, n, deadline):
        while len(self._buf) < n:
            self._fill(deadline)
        out, self._buf = self._buf[:n], self._buf[n:]
        return out

    def send_frame(self, opcode, payload, fin=True):
        """One client frame (masked, as RFC 6455 requires)."""
        mask = os.urandom(4)
        n = len(payload)
        head = bytes([(0x80 if fin else 0) | opcode])
        if n < 126:
            head += bytes([0x80 | n])
        elif n < 65536:
            head += bytes([0x80 | 126]) + struct.pack("!H", n)
        else:
            head += bytes([0x80 | 127]) + struct.pack("!Q", n)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self.sock.sendall(head + mask + masked)

    def send_text(self, msg):
        self.send_frame(0x1, msg if isinstance(msg, bytes) else encode(msg).encode())

    def recv_frame(self, timeout=3.0):
        """(fin, opcode, payload) of the next frame the daemon sent."""
        deadline = time.monotonic() + timeout
        b0, b1 = self._take(2, deadline)
        n = b1 & 0x7F
        if n == 126:
            n = struct.unpack("!H", self._take(2, deadline))[0]
        elif n == 127:
            n = struct.unpack("!Q", self._take(8, deadline))[0]
        mask = self._take(4, deadline) if b1 & 0x80 else None
        payload = self._take(n, deadline)
        if mask is not None:
            payload = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        return bool(b0 & 0x80), b0 & 0x0F, payload

    def recv_message(self, timeout=3.0):
        """(opcode, payload) of the next message (fragments joined), or of a control frame."""
        deadline = time.monotonic() + timeout
        fin, op, payload = self.recv_frame(timeout)
        while not fin and op < 0x8:
            fin, cont, more = self.recv_frame(max(0.0, deadline - time.monotonic()))
            assert cont == 0x0, "a fragment continued by opcode %d" % cont
            payload += more
        return op, payload

    def close_status(self, timeout=3.0):
        """(code, reason) of the daemon's close frame, skipping the messages before it."""
        deadline = time.monotonic() + timeout
        while True:
            op, payload = self.recv_message(max(0.0, deadline - time.monotonic()))
            if op == 0x8:
                code = struct.unpack("!H", payload[:2])[0] if len(payload) >= 2 else None
                return code, payload[2:].decode(errors="replace")

    def close(self):
        self.sock.close()

    def __enter__(self):
        return self

    def __exit__(self, *a):
        self.close()
        return False


def parts_by_tick(frames):
    """{tick: (full, the raw parts in part order)}."""
    out = {}
    for f in frames:
        raws = sorted(f.datagrams, key=lambda raw: json.loads(raw)["part"][0])
        out[f.tick] = (f.full, tuple(raws))
    return out


# ---- a. one group, two transports, the same bytes ------------------------------------------

@NEED_WS
class SameFrames(unittest.TestCase):
    N = 20  # long names with positions: frames of several parts of --payload-size 1024

    @staticmethod
    def name(i):
        return "same/object-%02d-%s" % (i, "n" * 40)

    @staticmethod
    def pose(i, k):
        return axis_angle([0, 0, 1], 0.05 * k + 0.1 * i), [i * 0.5, 1.25, -k * 0.01]

    def batch(self, k):
        items = []
        for i in range(self.N):
            q, p = self.pose(i, k)
            items.append({"op": "set", "name": self.name(i), "q": q, "p": p})
        return {"op": "batch", "items": items, "ack": True, "id": "b%d" % k}

    def test_a_ws_and_a_udp_subscriber_of_one_group_get_the_same_keyframe_and_delta_bytes(self):
        with Daemon("--tick-hz", "50", "--mode", "snap", "--keyframe-ms", "200",
                    "--payload-size", "1024", "--http-port", "auto") as d, \
                d.client() as u, d.client() as s:
            r = s.request(self.batch(0))
            self.assertEqual((r["op"], r["applied"]), ("ack", self.N), r)
            self.assertEqual(u.subscribe()["op"], "subscribed")
            first_udp = u.frames(n=1)
            self.assertEqual(len(first_udp), 1, "no frame over UDP")

            async def body():
                async with connect(d) as raw:
                    w = WS(raw)
                    r = await w.request({"op": "subscribe", "id": "ws-sub"})
                    self.assertEqual((r["op"], r["expires"], r["every"], r["hz"]),
                                     ("subscribed", 0, 1, 50), r)
                    first_ws = await w.frames(n=1)
                    self.assertEqual(len(first_ws), 1, "no frame over WebSocket")
                    # Both first frames are full (the group's, and the joiner's own), with the
                    # poses that were set and nothing else: nothing has moved since.
                    fu, fw = first_udp[0], first_ws[0]
                    self.assertTrue(fu.full and fw.full, (fu, fw))
                    self.assertGreater(len(fw.datagrams), 1, "a frame of one part tests less")
                    self.assertEqual(fw.entries, fu.entries)
                    self.assertEqual(sorted(fw.objects), sorted(self.name(i)
                                                                for i in range(self.N)))
                    for i in range(self.N):
                        q, p = self.pose(i, 0)
                        e = fw.entries[self.name(i)]
                        self.assertLess(qangle(e["q"], q), 1e-6)
                        for a, b in zip(e["p"], p):
                            self.assertAlmostEqual(a, b, places=6)
                    # Now everything moves every tick, for about a second, on both streams.
                    joined = fw.tick

                    def udp_side():
                        got = []
                        end = time.monotonic() + 1.2
                        k = 1
                        while time.monotonic() < end:
                            s.send(self.batch(k))
                            k += 1
                            got += u.frames(duration=0.02)
                        got += u.frames(duration=0.2)  # the last ticks of the WebSocket's window
                        return got

                    udp_frames, ws_frames = await asyncio.gather(
                        asyncio.to_thread(udp_side), w.frames(duration=1.4))
                    return joined, udp_frames, ws_frames

            joined, udp_frames, ws_frames = run(body())
            by_udp = {t: v for t, v in parts_by_tick(udp_frames).items() if t > joined}
            by_ws = {t: v for t, v in parts_by_tick(ws_frames).items() if t > joined}
            common = sorted(set(by_udp) & set(by_ws))
            self.assertGreater(len(common), 30, "too few ticks seen on both: %d" % len(common))
            # Each transport saw every tick of the other's window (loopback loses nothing here).
            lo, hi = common[0], common[-1]
            self.assertEqual(sorted(t for t in by_udp if lo <= t <= hi), common)
            self.assertEqual(sorted(t for t in by_ws if lo <= t <= hi), common)
            moving = keyframes = 0
            for t in common:
                self.assertEqual(by_ws[t], by_udp[t], "tick %d differs" % t)
                full, raws = by_udp[t]
                keyframes += full
                moving += (not full) and any(json.loads(x)["objects"] for x in raws)
            self.assertGreater(keyframes, 1, "no common keyframe (--keyframe-ms 200)")
            self.assertGreater(moving, 20, "too few deltas that carry poses")


# ---- b. requests on either transport ---------------------------------------------------------

@NEED_WS
class Requests(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = Daemon("--tick-hz", "50", "--mode", "snap", "--http-port", "auto")
        cls.c = cls.d.client()

    @classmethod
    def tearDownClass(cls):
        cls.c.close()
        cls.d.stop()

    def test_sets_over_ws_with_ack_are_seen_by_a_udp_subscriber(self):
        d = self.d
        with d.client() as u:
            self.assertEqual(u.subscribe(filter="b/ws/*")["op"], "subscribed")
            q = axis_angle([1, 0, 0], 0.75)

            async def body():
                async with connect(d) as raw:
                    w = WS(raw)
                    r = await w.request({"op": "set", "name": "b/ws/1", "q": q, "p": [1, 2, 3],
                                         "ack": True, "id": "s1"})
                    self.assertEqual(r, {"op": "ack", "id": "s1"})
                    r = await w.request({"op": "set", "name": "b/ws/2", "q": q, "seq": 7,
                                         "ack": True, "id": 2})
                    self.assertEqual(r, {"op": "ack", "id": 2, "seq": 7})
                    r = await w.request({"op": "set", "name": "b/ws/2", "q": q, "seq": 6,
                                         "ack": True, "id": 3})
                    self.assertEqual((r["op"], r["code"], r["id"]), ("error", "stale", 3), r)
                    r = await w.request({"op": "set", "name": "bad name", "q": q, "id": 4})
                    self.assertEqual((r["op"], r["id"]), ("error", 4), r)

            run(body())
            fs = u.frames(until=lambda f: {"b/ws/1", "b/ws/2"} <= set(f.objects), duration=3)
            seen = {}
            for f in fs:
                seen.update(f.entries)
            self.assertIn("b/ws/1", seen)
            self.assertIn("b/ws/2", seen)
            self.assertLess(qangle(seen["b/ws/1"]["q"], q), 1e-6)
            self.assertEqual(seen["b/ws/1"]["p"], [1, 2, 3])

    def test_sets_over_udp_are_seen_by_a_ws_subscriber(self):
        d, c = self.d, self.c
        q = axis_angle([0, 1, 0], 1.25)

        async def body():
            async with connect(d) as raw:
                w = WS(raw)
                # short and unpadded: over UDP this gets nothing (the 3x rule), here it is served
                r = await w.request({"op": "subscribe", "filter": "b/udp/*", "id": 1})
                self.assertEqual((r["op"], r["expires"]), ("subscribed", 0), r)
                first = await w.frames(n=1)
                self.assertTrue(first and first[0].full)
                self.assertNotIn("b/udp/x", first[0].objects)
                r = c.request({"op": "set", "name": "b/udp/x", "q": q, "p": [0, 0, 2.5],
                               "ack": True, "id": "u1"})
                self.assertEqual(r["op"], "ack")
                c.send({"op": "set", "name": "b/other", "q": q})  # outside the filter
                fs = await w.frames(until=lambda f: "b/udp/x" in f.objects, duration=3)
                self.assertTrue(fs and "b/udp/x" in fs[-1].objects, fs)
                e = fs[-1].entries["b/udp/x"]
                self.assertLess(qangle(e["q"], q), 1e-6)
                self.assertEqual(e["p"], [0, 0, 2.5])
                self.assertFalse(any("b/other" in f.objects for f in fs))

        run(body())

    def test_get_lookup_list_stats_ping_answer_as_over_udp(self):
        d, c = self.d, self.c
        c.request({"op": "set", "name": "b/req/base", "q": [1, 0, 0, 0], "p": [1, 0, 0],
                   "ack": True, "id": 1})
        c.request({"op": "set", "name": "b/req/tool", "q": axis_angle([0, 0, 1], 0.5),
                   "p": [0, 2, 0], "parent": "b/req/base", "ack": True, "id": 2})
        requests = [
            {"op": "get", "name": "b/req/tool", "id": "get"},
            {"op": "get", "name": "b/req/none", "id": "get-none"},
            {"op": "lookup", "from": "b/req/tool", "to": "b/req/base", "id": "lookup"},
            {"op": "list", "filter": "b/req/*", "id": "list"},
            {"op": "list", "filter": "[", "id": "list-bad"},
        ]
        varying = ("age", "t")  # the time of the answer

        def strip(r):
            return {k: v for k, v in r.items() if k not in varying}

        async def body():
            async with connect(d) as raw:
                w = WS(raw)
                for m in requests:
                    over_udp = c.handshake(m)
                    over_ws = await w.request(m)
                    self.assertIsNotNone(over_ws, m)
                    self.assertNotEqual(over_ws["op"], "challenge", m)
                    self.assertEqual(strip(over_ws), strip(over_udp), m)
                t0 = c.request({"op": "ping", "id": "p0"})["t"]
                pong = await w.request({"op": "ping", "id": "p1"})
                t1 = c.request({"op": "ping", "id": "p2"})["t"]
                self.assertEqual((pong["op"], pong["id"]), ("pong", "p1"))
                self.assertTrue(t0 <= pong["t"] <= t1, (t0, pong, t1))
                st_ws = await w.request({"op": "stats", "id": "st"})
                st_udp = c.stats()
                self.assertEqual(st_ws["op"], "stats")
                self.assertEqual(set(st_ws), set(st_udp))
                self.assertEqual(st_ws["ws"]["open"], 1)
                self.assertEqual(set(st_ws["ws"]), {"open", "accepted", "refused", "messages_in",
                                                    "bytes_in", "messages_out", "bytes_out",
                                                    "slow", "idle", "bad"})
                self.assertIn("frames_deferred", st_ws)

        run(body())

    def test_nothing_is_ever_challenged_over_ws_and_a_cookie_is_ignored(self):
        d = self.d

        async def body():
            async with connect(d) as raw:
                w = WS(raw)
                before = (await w.request({"op": "stats", "id": 0}))["challenges"]
                got = []
                for i, m in enumerate([{"op": "subscribe"}, {"op": "list"}, {"op": "stats"},
                                       {"op": "unsubscribe"}, {"op": "lookup", "from": "x",
                                                               "to": "y"},
                                       {"op": "subscribe", "cookie": "00" * 16},
                                       {"op": "subscribe", "tap": True}, {"op": "unsubscribe"}]):
                    m = dict(m, id=i + 1)
                    r = await w.request(m)
                    self.assertIsNotNone(r, m)
                    got.append(r["op"])
                self.assertEqual(got, ["subscribed", "names", "stats", "ack", "error",
                                       "subscribed", "subscribed", "ack"])
                after = (await w.request({"op": "stats", "id": 99}))["challenges"]
                self.assertEqual(after, before)

        run(body())

    def test_the_ws_counters_count_messages_and_bytes_both_ways(self):
        d, c = self.d, self.c
        before = ws_stats(c)
        msgs = [{"op": "ping", "id": i} for i in range(5)] + \
               [{"op": "get", "name": "nobody-%d" % i, "id": "g%d" % i} for i in range(3)]

        async def body():
            async with connect(d) as raw:
                w = WS(raw)
                for m in msgs:
                    self.assertIsNotNone(await w.request(m), m)
                return w.sent_bytes, w.recv_bytes

        sent, received = run(body())
        self.assertTrue(harness.wait_until(lambda: ws_stats(c)["open"] == before["open"]))
        after = ws_stats(c)
        diff = {k: after[k] - before[k] for k in after}
        self.assertEqual((diff["accepted"], diff["refused"], diff["bad"]), (1, 0, 0))
        self.assertEqual((diff["messages_in"], diff["bytes_in"]), (len(msgs), sent))
        self.assertEqual((diff["messages_out"], diff["bytes_out"]), (len(msgs), received))


# ---- c. readers that stop reading -----------------------------------------------------------

def moving_objects(c, n, prefix):
    """n objects with long names and positions that keep turning for the rest of the test
    (follow mode, a 100 s tau, half a turn away): every delta carries all of them."""
    for k in range(0, n, 100):
        items = [{"op": "set", "name": "%s/%04d/%s" % (prefix, i, "n" * 40),
                  "q": [1, 0, 0, 0], "p": [i, 1, 2], "mode": "follow", "tau_ms": 100000}
                 for i in range(k, min(n, k + 100))]
        r = c.request({"op": "batch", "items": items, "ack": True, "id": k})
        assert r is not None and r["applied"] == len(items), r
    for k in range(0, n, 100):  # then the targets, half a turn away: they move from now on
        items = [{"op": "set", "name": "%s/%04d/%s" % (prefix, i, "n" * 40),
                  "q": axis_angle([0, 0, 1], 3.0), "p": [i, 1, 2]}
                 for i in range(k, min(n, k + 100))]
        r = c.request({"op": "batch", "items": items, "ack": True, "id": k})
        assert r is not None and r["applied"] == len(items), r


@NEED_WS
class SlowReaders(unittest.TestCase):
    def test_a_peer_that_never_reads_is_closed_too_slow_and_memory_stays_bounded(self):
        # Every frame is full (--keyframe-ms 0), about 24 KB: the kernel's buffers fill in
        # about a second, then the 64 KiB queue. A peer that reads, in the same group, stays.
        with Daemon("--tick-hz", "100", "--keyframe-ms", "0", "--ws-queue", "65536",
                    "--http-port", "auto") as d, d.client() as c:
            moving_objects(c, 150, "slow")

            async def body():
                async with connect(d) as raw:
                    reader = WS(raw)
                    r = await reader.request({"op": "subscribe", "id": 1})
                    self.assertEqual(r["op"], "subscribed")
                    got = []
                    stop = []  # not task.cancel(): 3.11's wait_for may swallow a cancel

                    async def read_on():
                        while not stop:
                            got.extend(await reader.frames(n=1, timeout=0.2))

                    task = asyncio.ensure_future(read_on())
                    try:
                        self.assertTrue(await await_until(lambda: len(got) >= 3, 5))
                        size = sum(len(x) for x in got[-1].datagrams)
                        self.assertTrue(10000 < size < 32768, size)  # under half the queue
                        rss_before = rss_kib(d.proc.pid)
                        peak = [rss_before]
                        with RawWS(d, rcvbuf=4096) as mute:
                            self.assertEqual(mute.status, 101)
                            mute.send_text({"op": "subscribe", "id": 1})
                            t0 = time.monotonic()

                            def closed_slow():
                                peak[0] = max(peak[0], rss_kib(d.proc.pid))
                                w = ws_stats(c)
                                return w if w["slow"] == 1 and w["open"] == 1 else None

                            w = await await_until(closed_slow, timeout=15, interval=0.05)
                            self.assertIsNotNone(w, "the mute peer was not closed: %s"
                                                 % ws_stats(c))
                            took = time.monotonic() - t0
                        self.assertEqual(c.stats()["subscribers"], 1)  # the reader's
                        n = len(got)
                        self.assertTrue(await await_until(lambda: len(got) > n + 10, 5),
                                        "the reading peer stopped getting frames")
                        peak[0] = max(peak[0], rss_kib(d.proc.pid))
                        return rss_before, peak[0], took
                    finally:
                        stop.append(True)
                        await asyncio.wait_for(task, 2)

            before, peak, took = run(body(), timeout=30)
            self.assertLess(peak - before, 64 * 1024,
                            "RSS grew from %d to %d KiB in %.1f s" % (before, peak, took))
            w = ws_stats(c)
            self.assertEqual((w["slow"], w["idle"], w["bad"], w["open"]), (1, 0, 0, 0), w)

    def test_a_peer_that_lags_gets_keyframes_only_then_a_full_frame_and_stays(self):
        # Deltas about 12 KB, under a sixth of the 64 KiB queue, so a lagging peer always
        # skips deltas before a keyframe could fill its queue: frames_deferred must grow.
        with Daemon("--tick-hz", "100", "--keyframe-ms", "1000", "--ws-queue", "65536",
                    "--http-port", "auto") as d, d.client() as c:
            moving_objects(c, 100, "lag")
            with RawWS(d, rcvbuf=4096) as lag:
                self.assertEqual(lag.status, 101)
                lag.send_text({"op": "subscribe", "id": 1})
                def lagged_or_closed():
                    s = c.stats()
                    return s if s["frames_deferred"] > 0 or s["ws"]["open"] == 0 else None

                st = harness.wait_until(lagged_or_closed, timeout=20, interval=0.02)
                self.assertIsNotNone(st, "never lagged")
                self.assertEqual((st["ws"]["open"], st["ws"]["slow"]), (1, 0), st)
                # Read everything now: the stream has holes, and after each a full frame. The
                # kernel's buffers hold the frames from before the lag first.
                asm = harness.FrameAssembler()
                frames = []
                deadline = time.monotonic() + 15
                caught_up = False
                last_hole = None  # index in frames of the first frame after the latest hole
                while time.monotonic() < deadline and not caught_up:
                    op, payload = lag.recv_message(timeout=3)
                    self.assertEqual(op, 0x1, "closed: %r" % payload)
                    r = json.loads(payload)
                    if r.get("op") != "state":
                        continue
                    f = asm.add(r, payload)
                    if f is None:
                        continue
                    if frames and f.tick != frames[-1].tick + 1:
                        last_hole = len(frames)
                    frames.append(f)
                    tail = frames[-30:]
                    caught_up = last_hole is not None and len(frames) - last_hole > 30 and all(
                        b.tick == a.tick + 1 and not b.full for a, b in zip(tail, tail[1:]))
                self.assertIsNotNone(last_hole, "no deltas were skipped")
                self.assertTrue(caught_up, "no 30 deltas in a row after the lag")
                holes = [(a, b) for a, b in zip(frames, frames[1:]) if b.tick != a.tick + 1]
                self.assertTrue(holes, "no deltas were skipped")
                for a, b in holes:
                    self.assertGreater(b.tick, a.tick)
                    self.assertTrue(b.full, "a delta after the hole %d..%d" % (a.tick, b.tick))
                st = c.stats()
                self.assertEqual((st["ws"]["open"], st["ws"]["slow"]), (1, 0))
                # one subscriber: each frame deferred is one tick missing from its stream
                self.assertEqual(st["frames_deferred"], sum(b.tick - a.tick - 1 for a, b in holes))


# ---- d. --max-ws ---------------------------------------------------------------------------

@NEED_WS
class ConnectionLimit(unittest.TestCase):
    def test_connections_past_max_ws_are_closed_1013_and_slots_come_back(self):
        with Daemon("--max-ws", "4", "--http-port", "auto") as d, d.client() as c:
            async def answers(ws, i):
                try:
                    r = await WS(ws).request({"op": "ping", "id": i}, timeout=3)
                    return "open" if r and r["op"] == "pong" else r
                except websockets.exceptions.ConnectionClosed:
                    return await closed(ws)

            async def body():
                conns = await asyncio.gather(*(connect(d) for _ in range(10)))
                try:
                    got = await asyncio.gather(*(answers(ws, i) for i, ws in enumerate(conns)))
                    self.assertEqual(got.count("open"), 4, got)
                    self.assertEqual([g for g in got if g != "open"],
                                     [(1013, "too many connections")] * 6, got)
                    w = ws_stats(c)
                    self.assertEqual((w["open"], w["accepted"], w["refused"]), (4, 4, 6), w)
                    self.assertEqual(w["messages_in"], 4)  # the refused ones' pings: not read
                    # the 4 still work
                    still = [ws for ws, g in zip(conns, got) if g == "open"]
                    again = await asyncio.gather(*(answers(ws, 100 + i)
                                                   for i, ws in enumerate(still)))
                    self.assertEqual(again, ["open"] * 4)
                finally:
                    await asyncio.gather(*(ws.close() for ws in conns))
                self.assertTrue(await await_until(lambda: ws_stats(c)["open"] == 0))
                conns = await asyncio.gather(*(connect(d) for _ in range(4)))
                try:
                    got = await asyncio.gather(*(answers(ws, i) for i, ws in enumerate(conns)))
                    self.assertEqual(got, ["open"] * 4)
                finally:
                    await asyncio.gather(*(ws.close() for ws in conns))
                w = ws_stats(c)
                self.assertEqual((w["accepted"], w["refused"]), (8, 6), w)

            run(body(), timeout=20)


# ---- e. bad messages, origins, idleness, paths -------------------------------------------

def ping_of_size(n, id_="big"):
    """A ping request of exactly n bytes."""
    text = encode(harness.pad({"op": "ping", "id": id_}, n))
    assert len(text) == n
    return text


@NEED_WS
class BadMessages(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = Daemon("--max-request", "1024", "--http-port", "auto")
        cls.c = cls.d.client()

    @classmethod
    def tearDownClass(cls):
        cls.c.close()
        cls.d.stop()

    def expect_close(self, send, code, reason):
        """Opens a connection, lets send(ws) misbehave, returns after checking the close."""
        async def body():
            async with connect(self.d) as ws:
                await send(ws)
                with self.assertRaises(websockets.exceptions.ConnectionClosed):
                    await asyncio.wait_for(ws.recv(), 3)
                return await closed(ws)

        before = ws_stats(self.c)["bad"]
        self.assertEqual(run(body()), (code, reason))
        self.assertEqual(ws_stats(self.c)["bad"], before + 1)

    def test_a_binary_message_is_closed_1003(self):
        async def send(ws):
            await ws.send(encode({"op": "ping", "id": 1}).encode())
        self.expect_close(send, 1003, "text messages only")

    def test_a_message_over_max_request_is_closed_1009(self):
        async def send(ws):
            await ws.send(ping_of_size(1025))
        self.expect_close(send, 1009, "message too big")

    def test_a_fragmented_message_over_max_request_is_closed_1009(self):
        text = ping_of_size(1025)

        async def send(ws):
            async def fragments():
                for i in range(0, len(text), 200):
                    yield text[i:i + 200]
            await ws.send(fragments())
        self.expect_close(send, 1009, "message too big")

    def test_a_message_of_exactly_max_request_is_served_whole_or_in_fragments(self):
        text = ping_of_size(1024)

        async def body():
            async with connect(self.d) as raw:
                w = WS(raw)
                await raw.send(text)
                r, _ = await w.recv(3)
                self.assertEqual((r["op"], r["id"]), ("pong", "big"))

                async def fragments():
                    for i in range(0, len(text), 100):
                        yield text[i:i + 100]
                await raw.send(fragments())
                r, _ = await w.recv(3)
                self.assertEqual((r["op"], r["id"]), ("pong", "big"))
                # and a message after them is whole again
                r = await w.request({"op": "ping", "id": "after"})
                self.assertEqual(r["id"], "after")

        run(body())

    def test_text_that_is_not_utf8_is_closed_1007(self):
        with RawWS(self.d) as raw:
            self.assertEqual(raw.status, 101)
            raw.send_text(b"\xff\xfe")
            code, _ = raw.close_status()
            self.assertEqual(code, 1007)

    def test_utf8_split_across_fragments_is_fine(self):
        text = '{"op":"ping","id":"caf\u00e9"}'.encode()
        cut = text.index(b"\xc3") + 1  # between the two bytes of the e acute
        with RawWS(self.d) as raw:
            raw.send_frame(0x1, text[:cut], fin=False)
            raw.send_frame(0x0, text[cut:], fin=True)
            op, payload = raw.recv_message()
            self.assertEqual(op, 0x1, payload)
            r = json.loads(payload)
            self.assertEqual((r["op"], r["id"]), ("pong", "caf\u00e9"))

    def test_a_foreign_origin_is_closed_1008_and_the_own_one_or_none_is_served(self):
        d = self.d

        async def body():
            async with connect(d, origin="http://evil.example") as ws:
                self.assertEqual(await closed(ws), (1008, "origin not allowed"))
            for origin in (own_origin(d), None):
                async with connect(d, origin=origin) as raw:
                    r = await WS(raw).request({"op": "ping", "id": 1})
                    self.assertEqual(r["op"], "pong", origin)

        before = ws_stats(self.c)
        run(body())
        with RawWS(d, origin="http://evil.example") as raw:
            self.assertEqual(raw.status, 101)  # the handshake completes, then the close comes
            # sent at once, whether or not the close is on its way: a refused peer is not read
            raw.send_text({"op": "set", "name": "evil", "q": [1, 0, 0, 0]})
            self.assertEqual(raw.close_status(), (1008, "origin not allowed"))
        after = ws_stats(self.c)
        self.assertEqual((after["refused"] - before["refused"],
                          after["accepted"] - before["accepted"]), (2, 2))
        self.assertEqual(after["messages_in"] - before["messages_in"], 2)  # the two pings
        r = self.c.handshake({"op": "get", "name": "evil", "id": 1})
        self.assertEqual((r["op"], r["code"]), ("error", "unknown_name"), r)

    def test_paths_other_than_ws_cannot_upgrade(self):
        d = self.d

        async def body():
            for path in ("/nope", "/", "/ws/x", "/wsx", "/three/"):
                with self.assertRaises(websockets.exceptions.InvalidHandshake, msg=path):
                    async with connect(d, path=path):
                        pass

        before = ws_stats(self.c)["accepted"]
        run(body())
        self.assertEqual(ws_stats(self.c)["accepted"], before)


@NEED_WS
class Origins(unittest.TestCase):
    def test_http_origin_allows_exactly_the_listed_origin(self):
        with Daemon("--http-origin", "http://good.example", "--http-port", "auto") as d, \
                d.client() as c:
            async def outcome(origin):
                async with connect(d, origin=origin) as raw:
                    try:
                        r = await WS(raw).request({"op": "ping", "id": 1}, timeout=3)
                        return "served" if r and r["op"] == "pong" else r
                    except websockets.exceptions.ConnectionClosed:
                        return await closed(raw)

            async def body():
                refused = (1008, "origin not allowed")
                for origin, want in (("http://good.example", "served"),
                                     (None, "served"),
                                     ("http://evil.example", refused),
                                     ("https://good.example", refused),
                                     ("http://good.example:80", refused),
                                     ("http://good.example.evil", refused),
                                     (own_origin(d), refused)):
                    self.assertEqual(await outcome(origin), want, origin)

            run(body())
            w = ws_stats(c)
            self.assertEqual((w["accepted"], w["refused"]), (2, 5))


@NEED_WS
class Idle(unittest.TestCase):
    def test_a_silent_connection_is_closed_4002_and_a_talking_one_stays(self):
        with Daemon("--ws-idle", "1", "--http-port", "auto") as d, d.client() as c:
            async def body():
                async with connect(d) as silent, connect(d) as talker:
                    t0 = time.monotonic()
                    stop = asyncio.Event()

                    async def talk():
                        w = WS(talker)
                        i = 0
                        while not stop.is_set():
                            i += 1
                            r = await w.request({"op": "ping", "id": i})
                            self.assertEqual(r["op"], "pong")
                            try:
                                await asyncio.wait_for(stop.wait(), 0.25)
                            except asyncio.TimeoutError:
                                pass

                    task = asyncio.ensure_future(talk())
                    code = await closed(silent, timeout=3.5)
                    took = time.monotonic() - t0
                    self.assertEqual(code, (4002, "idle"))
                    self.assertGreaterEqual(took, 0.9, "closed before --ws-idle passed")
                    self.assertFalse(task.done(), task)  # talk() failed early otherwise
                    stop.set()
                    await task
                    r = await WS(talker).request({"op": "ping", "id": "last"})
                    self.assertEqual(r["op"], "pong", "the talking connection was closed")

            run(body())
            w = ws_stats(c)
            self.assertEqual((w["idle"], w["open"]), (1, 0))


@NEED_WS
class RateLimit(unittest.TestCase):
    def test_the_rate_limit_counts_each_connection_apart(self):
        # --rate-limit 20: a burst of one second's worth (20) per connection, then drops
        with Daemon("--rate-limit", "20", "--http-port", "auto") as d, d.client() as c:
            async def body():
                async with connect(d) as a, connect(d) as b:
                    for i in range(60):
                        await a.send(encode({"op": "ping", "id": i}))
                    wa, wb = WS(a), WS(b)
                    pongs, errors = 0, 0
                    while True:
                        got = await wa.recv(timeout=0.5)
                        if got is None:
                            break
                        pongs += got[0]["op"] == "pong"
                        errors += got[0].get("code") == "rate_limited"
                    self.assertLess(pongs, 30, "the flood was not limited")
                    self.assertGreaterEqual(pongs, 19)
                    self.assertGreaterEqual(errors, 1)
                    # the other connection, from the same host, has a bucket of its own
                    r = await wb.request({"op": "ping", "id": "b"})
                    self.assertEqual(r["op"], "pong")
                    return pongs

            pongs = run(body())
            s = c.stats()  # UDP, a third source: not limited by the two connections either
            self.assertGreaterEqual(s["rate_limited"], 60 - pongs - 1)


# ---- f. closing and stopping -------------------------------------------------------------

@NEED_WS
class Lifecycle(unittest.TestCase):
    def test_closing_a_connection_ends_its_subscription_and_its_tap(self):
        with Daemon("--tick-hz", "50", "--http-port", "auto") as d, d.client() as c, \
                d.client() as u:
            self.assertEqual(u.subscribe()["op"], "subscribed")
            base = c.stats()
            self.assertEqual((base["subscribers"], base["taps"]), (1, 0))

            def counts():
                st = c.stats()
                return st["subscribers"], st["taps"], st["groups"], st["ws"]["open"]

            async def body():
                async with connect(d) as raw:
                    w = WS(raw)
                    r = await w.request({"op": "subscribe", "filter": "x/*", "id": 1})
                    self.assertEqual(r["op"], "subscribed")
                    r = await w.request({"op": "subscribe", "tap": True, "id": 2})
                    self.assertEqual(r["op"], "subscribed")
                    self.assertEqual(counts(), (2, 1, 2, 1))
                self.assertTrue(await await_until(lambda: counts() == (1, 0, 1, 0)), counts())

            run(body())
            # a peer that just drops the TCP connection, without a close frame
            with RawWS(d) as raw:
                raw.send_text({"op": "subscribe", "id": 1})
                op, payload = raw.recv_message()
                self.assertEqual(json.loads(payload)["op"], "subscribed")
                self.assertEqual(counts()[:2], (2, 0))
            self.assertTrue(harness.wait_until(lambda: counts() == (1, 0, 1, 0)), counts())
            self.assertTrue(u.frames(n=2), "the UDP subscriber lost its frames")

    def stop_with_connections_open(self):
        """Stops a daemon while a subscriber streams and another connection is open: the
        (code, reason) each got, and the daemon's stderr (d.stop checked exit 0, no report)."""
        d = Daemon("--tick-hz", "100", "--http-port", "auto")
        try:
            with d.client() as c:
                moving_objects(c, 20, "stop")

            async def body():
                async with connect(d) as a, connect(d) as b:
                    w = WS(a)
                    self.assertEqual((await w.request({"op": "subscribe", "id": 1}))["op"],
                                     "subscribed")
                    self.assertTrue(await w.frames(n=3))
                    self.assertEqual((await WS(b).request({"op": "ping", "id": 1}))["op"],
                                     "pong")
                    err = await asyncio.to_thread(d.stop)
                    return [await closed(ws) for ws in (a, b)], err

            return run(body())
        finally:
            d.stop()

    def test_the_daemon_stops_cleanly_with_connections_open(self):
        codes, err = self.stop_with_connections_open()  # exit 0 and no sanitizer report
        self.assertIn("SIGTERM: stopping", err)
        self.assertTrue(all(code is not None for code, _ in codes), codes)  # both ended
        self.assertIn("closed; 0 connection(s)", err)  # every slot was given back

    def test_stopping_closes_connections_with_1001(self):
        codes, _ = self.stop_with_connections_open()
        self.assertEqual(codes, [(1001, "closing")] * 2)


# ---- g. HTTP ---------------------------------------------------------------------------------

@NEED_WS
class Http(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.root = os.path.join(cls.tmp.name, "root")
        os.mkdir(cls.root)
        cls.index = b"<!doctype html><title>orientd test</title><p>%d</p>\n" % os.getpid()
        with open(os.path.join(cls.root, "index.html"), "wb") as f:
            f.write(cls.index)
        with open(os.path.join(cls.tmp.name, "secret.txt"), "wb") as f:
            f.write(b"outside the root")
        cls.d = Daemon("--http-port", "auto", "--http-root", cls.root)

    @classmethod
    def tearDownClass(cls):
        cls.d.stop()
        cls.tmp.cleanup()

    def get(self, path, method="GET", data=None):
        """(status, content type, body) of a request to the daemon."""
        req = urllib.request.Request(self.d.http_url.rstrip("/") + path, method=method, data=data)
        try:
            with urllib.request.urlopen(req, timeout=5) as r:
                return r.status, r.headers.get("content-type"), r.read()
        except urllib.error.HTTPError as e:
            with e:
                return e.code, e.headers.get("content-type"), e.read()

    def raw_get(self, path):
        """(status, body) of a GET of path exactly as written (urllib would not send ../)."""
        with socket.create_connection((self.d.host, self.d.http_port), timeout=5) as s:
            s.sendall(b"GET %s HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n" % path.encode())
            data = b""
            deadline = time.monotonic() + 5
            while True:
                head, sep, body = data.partition(b"\r\n\r\n")
                if sep:
                    m = re.search(rb"(?im)^content-length:\s*(\d+)", head)
                    if m and len(body) >= int(m.group(1)):
                        break
                s.settimeout(max(0.01, deadline - time.monotonic()))
                chunk = s.recv(65536)
                if not chunk:
                    break
                data += chunk
        self.assertTrue(sep, "no HTTP response to %s: %r" % (path, data))
        return int(head.split()[1]), body

    def test_root_serves_the_http_roots_index(self):
        for path in ("/", "/index.html"):
            status, ctype, body = self.get(path)
            self.assertEqual(status, 200, path)
            self.assertTrue(ctype.startswith("text/html"), ctype)
            self.assertEqual(body, self.index)

    def test_three_js_is_served_from_debians_libjs_three(self):
        status, ctype, body = self.get("/three/build/three.module.js")
        self.assertEqual(status, 200)
        self.assertIn("javascript", ctype)
        with open(THREE_JS, "rb") as f:
            self.assertEqual(body, f.read())

    def test_missing_files_are_404(self):
        for path in ("/missing.html", "/three/build/missing.js", "/three/nothing/"):
            self.assertEqual(self.get(path)[0], 404, path)

    def test_nothing_outside_the_root_is_served(self):
        for path in ("/../secret.txt", "/%2e%2e/secret.txt", "/three/../../secret.txt",
                     "/../../../../../../etc/passwd"):
            status, body = self.raw_get(path)
            self.assertNotEqual(status, 200, path)
            self.assertNotIn(b"outside the root", body, path)
            self.assertNotIn(b"root:", body, path)

    def test_post_is_not_served(self):
        self.assertGreaterEqual(self.get("/", method="POST", data=b"x")[0], 400)

    def test_ipv6_serves_http_and_ws_with_a_bracketed_url(self):
        with Daemon("--http-port", "auto", "--http-root", self.root,
                    family=socket.AF_INET6) as d:
            self.assertTrue(d.ws_url.startswith("ws://[::1]:"), d.ws_url)
            self.assertEqual(d.http_url, "http://[::1]:%d/" % d.http_port)
            with urllib.request.urlopen(d.http_url, timeout=5) as r:
                self.assertEqual(r.read(), self.index)

            async def body():
                async with connect(d, origin=own_origin(d)) as raw:
                    return await WS(raw).request({"op": "ping", "id": 6})

            self.assertEqual(run(body())["op"], "pong")


if __name__ == "__main__":
    unittest.main()
