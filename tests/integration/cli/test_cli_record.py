"""orientctl tap, record and replay against the build's orientd.

The record-and-replay test is the issue's: 3 s of a 200 Hz spin and a 7-link chain (each link
turning in its parent's frame), recorded from daemon A with `orientctl record`, replayed with
`orientctl replay` into a fresh daemon B, in snap and in interp mode. Both daemons' broadcast
world orientations are then compared at the same render times, within 1e-9 rad.

What "the same render time" means: interp renders the samples at the daemon's clock minus
--interp-delay-ms, on each daemon's own mapping of the sender's t (the clock offset it
estimates from the least-delayed datagram, docs/PROTOCOL.md). The two mappings differ by the
network jitter of their runs (microseconds), so frames of A and B can never be aligned on the
wall clock to 1e-9 rad. They are aligned on the samples instead: a render time is a place
among the samples, sample i and the fraction u of the way to sample i+1 (interp), or the
newest sample applied (snap). Each frame of B is checked against A's recorded samples at B's
place and each frame of A against B's at A's: the pose of the other daemon's trajectory at the
same render time. Each daemon's tap (its `at` and `arrival` for every sample) gives the place.
Only the samples that had arrived by a frame's time count for it (one late for its render time
under load shows in the frames after it came). The samples themselves must come through the
replay bit for bit, with seq renumbered and t rewritten from `at`.
"""
import json
import math
import os
import signal
import socket
import tempfile
import threading
import time
import unittest

import clitest
from clitest import Background, check_clean, run
from harness import Daemon, axis_angle, qmul, wait_until

HZ = 200
SECONDS = 3.0
LINKS = 7
DELAY_MS = 20  # interp's delay: 4 samples back, well inside the history it keeps
TOL = 1e-9  # rad


def angle(a, b):
    """The rotation angle between unit quaternions a and b, accurate near zero (atan2 of the
    difference's vector part and scalar part; acos of the dot product loses half the digits)."""
    w = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    x = a[0] * b[1] - a[1] * b[0] - a[2] * b[3] + a[3] * b[2]
    y = a[0] * b[2] + a[1] * b[3] - a[2] * b[0] - a[3] * b[1]
    z = a[0] * b[3] - a[1] * b[2] + a[2] * b[1] - a[3] * b[0]
    return 2 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def slerp(a, b, f):
    """proto/quat.c's quat_slerp: the shorter arc, nlerp only below 1e-6 rad."""
    d = sum(p * q for p, q in zip(a, b))
    if d < 0:
        b, d = [-c for c in b], -d
    if f == 0:
        return list(a)
    if f == 1:
        return list(b)
    th = math.acos(min(d, 1.0))
    if th < 1e-6:
        r = [p + f * (q - p) for p, q in zip(a, b)]
    else:
        s = math.sin(th)
        r = [p * math.sin((1 - f) * th) / s + q * math.sin(f * th) / s for p, q in zip(a, b)]
    n = math.sqrt(sum(c * c for c in r))
    return [c / n for c in r]


def link_name(i):
    return "chain/%d" % i


NAMES = ["spin"] + [link_name(i) for i in range(LINKS)]


def publish(addr, mode, stop_at):
    """The sender: every 5 ms a set of the spin and a batch of the chain, with seq and t."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    t0 = time.monotonic()
    k = 0
    while True:
        due = t0 + k / HZ
        now = time.monotonic()
        if due > stop_at:
            break
        if due > now:
            time.sleep(due - now)
        t = k / HZ
        spin = {"op": "set", "name": "spin", "q": axis_angle([0, 0.6, 0.8], 1.7 * t),
                "seq": k + 1, "t": t, "mode": mode}
        items = []
        for i in range(LINKS):
            it = {"op": "set", "name": link_name(i),
                  "q": axis_angle([1, 0, 0] if i % 2 else [0, 0, 1], (0.3 + 0.1 * i) * t),
                  "p": [0, 0, 0.25], "seq": k + 1, "t": t, "mode": mode}
            if i > 0:
                it["parent"] = link_name(i - 1)
            items.append(it)
        s.sendto(json.dumps(spin).encode(), addr)
        s.sendto(json.dumps({"op": "batch", "items": items}).encode(), addr)
        k += 1
    s.close()
    return k


def read_recording(path):
    with open(path) as f:
        lines = [json.loads(l) for l in f if l.strip()]
    return lines[0], lines[1:]


class Samples:
    """One daemon's samples of each object, from its tap, in the order it applied them."""

    def __init__(self, entries):
        self.by_name = {}
        for e in entries:
            self.by_name.setdefault(e["name"], []).append(e)

    def place(self, name, t_frame, mode):
        """Where a frame at daemon time t_frame renders, among the samples that had arrived by
        then (a sample late for its render time is not in the frames before it came): (i, j, u),
        u of the way from sample i to sample j (indices in the applied order), or None before
        the first. interp's history is in `at` order (it inserts a sample among the others)."""
        ss = self.by_name[name]
        arrived = [k for k, e in enumerate(ss) if e["arrival"] <= t_frame]
        if not arrived:
            return None
        if mode == "snap":
            return (arrived[-1], arrived[-1], 0.0)
        rt = t_frame - DELAY_MS / 1000.0
        hist = sorted(arrived, key=lambda k: ss[k]["at"])
        if rt <= ss[hist[0]]["at"]:
            return None
        for a, b in zip(hist, hist[1:]):
            if ss[b]["at"] > rt:
                ta, tb = ss[a]["at"], ss[b]["at"]
                return (a, b, (rt - ta) / (tb - ta))
        return (hist[-1], hist[-1], 0.0)  # past the newest: held

    def local_q(self, name, place):
        i, j, u = place
        ss = self.by_name[name]
        if u == 0.0:
            return ss[i]["q"]
        return slerp(ss[i]["q"], ss[j]["q"], u)


def world_q(name, places, values):
    """The world orientation of name from the local ones at places (its ancestors included)."""
    if name == "spin":
        return values.local_q(name, places[name])
    i = int(name.split("/")[1])
    q = values.local_q(name, places[name])
    return q if i == 0 else qmul(world_q(link_name(i - 1), places, values), q)


class Run:
    """One daemon's side: its frames (world orientations) and its tap."""

    def __init__(self, d, frames, entries):
        self.d, self.frames, self.entries = d, frames, entries
        self.samples = Samples(entries)


def wait_tap(test, d, n_taps=1, entries=None):
    def ok():
        with d.client() as c:
            st = c.stats()
        return st["taps"] == n_taps and (entries is None or st["tap_entries"] >= entries)
    test.assertTrue(wait_until(ok, timeout=10, interval=0.05), "the tap did not start or fill")


class RecordReplay(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="orient-rec-")

    def tearDown(self):
        for f in os.listdir(self.dir):
            os.unlink(os.path.join(self.dir, f))
        os.rmdir(self.dir)

    def daemon(self, mode):
        return Daemon("--mode", mode, "--interp-delay-ms", DELAY_MS, "--tick-hz", 100,
                      "--log-level", "warn")

    def collect(self, d, path, drive):
        """Records d's tap to path and collects its frames while drive() runs; returns a Run."""
        rec = Background("-p", d.port, "record", path)
        try:
            wait_tap(self, d)
            with d.client() as sub:
                self.assertEqual(sub.subscribe()["op"], "subscribed")
                box = {}
                th = threading.Thread(target=lambda: box.update(n=drive()))
                th.start()
                frames = sub.frames(duration=SECONDS + 0.5)
                th.join()
            wait_tap(self, d, entries=box["n"])
            rec.signal(signal.SIGINT)
            r = rec.finish()
        finally:
            rec.kill()
        self.assertEqual(r.rc, 0, r)
        check_clean(self, r.err)
        self.assertIn("recorded %d updates to %s" % (box["n"], path), r.err)
        header, entries = read_recording(path)
        self.assertEqual(len(entries), box["n"])
        return header, Run(d, frames, entries)

    def check_frames(self, mine, other, mode):
        """Each frame of `mine` against `other`'s samples at the same render time."""
        checked = worst = 0
        for f in mine.frames:
            places = {}
            for name in NAMES:
                p = mine.samples.place(name, f.t, mode)
                if p is None:
                    break
                places[name] = p
            if len(places) < len(NAMES):
                continue  # before every object had a sample to render
            for name in NAMES:
                if name not in f.objects:
                    continue  # a delta: unchanged since the last frame, checked there
                a = angle(f.objects[name], world_q(name, places, other.samples))
                worst = max(worst, a)
                self.assertLess(a, TOL, "%s at frame t=%r (%s)" % (name, f.t, mode))
                checked += 1
        self.assertGreater(checked, 150 * len(NAMES) // 2, "too few frames compared")
        return checked, worst

    def record_and_replay(self, mode):
        path_a = os.path.join(self.dir, "a.ndjson")
        path_b = os.path.join(self.dir, "b.ndjson")
        with self.daemon(mode) as da:
            stop_at = time.monotonic() + SECONDS
            n_sent = [0]

            def send():
                n_sent[0] = publish(da.addr, mode, stop_at)
                return n_sent[0] * (1 + LINKS)
            header_a, a = self.collect(da, path_a, send)
        self.assertGreaterEqual(n_sent[0], int(SECONDS * HZ * 0.9))
        self.assertEqual(header_a["orientd_record"], 1)
        self.assertRegex(header_a["date"], r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ$")
        self.assertEqual(header_a["version"],
                         run("--version").out.split()[-1])

        with self.daemon(mode) as db:
            def replay():
                r = run("-p", db.port, "replay", path_a, timeout=30)
                self.assertEqual(r.rc, 0, r)
                check_clean(self, r.err)
                return len(a.entries)
            _, b = self.collect(db, path_b, replay)

        # The samples came through bit for bit, seq renumbered, t rewritten from `at`.
        at0 = a.entries[0]["at"]
        seq = {}
        for ea, eb in zip(a.entries, b.entries):
            for k in ("kind", "name", "q", "p", "parent", "mode"):
                self.assertEqual(ea.get(k), eb.get(k), k)
            seq[ea["name"]] = seq.get(ea["name"], 0) + 1
            self.assertEqual(eb["seq"], seq[ea["name"]])
            self.assertEqual(eb["t"], ea["at"] - at0)
        # The trajectories, at the same render times, both ways.
        nb, wb = self.check_frames(b, a, mode)
        na, wa = self.check_frames(a, b, mode)
        if os.environ.get("ORIENT_TEST_VERBOSE"):
            print("%s: %d + %d orientations compared, worst %.3g rad" % (mode, na, nb,
                                                                         max(wa, wb)))

    def test_snap_replays_to_the_same_trajectory(self):
        self.record_and_replay("snap")

    def test_interp_replays_to_the_same_trajectory(self):
        self.record_and_replay("interp")


class TapAndReplayOptions(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="orient-rec-")
        self.path = os.path.join(self.dir, "r.ndjson")

    def tearDown(self):
        for f in os.listdir(self.dir):
            os.unlink(os.path.join(self.dir, f))
        os.rmdir(self.dir)

    def test_tap_prints_each_update_like_redis_monitor(self):
        with Daemon() as d:
            tap = Background("-p", d.port, "tap", "arm/*", "--count", "3")
            try:
                wait_tap(self, d)
                self.assertEqual(run("-p", d.port, "set", "arm/base", "--quat", 1, 0, 0, 0,
                                     "--pos", 1, 2, 3).rc, 0)
                self.assertEqual(run("-p", d.port, "set", "other", "--quat", 1, 0, 0, 0).rc, 0)
                self.assertEqual(run("-p", d.port, "rotate", "arm/base", "--axis-angle", 0, 0,
                                     1, math.pi, "--seq", 7).rc, 0)
                self.assertEqual(run("-p", d.port, "delete", "arm/base").rc, 0)
                r = tap.finish()
            finally:
                tap.kill()
        self.assertEqual(r.rc, 0, r)
        lines = r.lines()
        self.assertEqual(len(lines), 3, lines)
        f = lines[0].split()
        self.assertEqual(f[1].split(":")[0], "127.0.0.1")
        self.assertEqual(f[2:], ["-", "set", "arm/base", "1", "0", "0", "0", "p", "1", "2",
                                 "3", "parent", "-", "mode", "follow"])
        f = lines[1].split()
        self.assertEqual(f[3:5], ["rotate", "arm/base"])
        self.assertAlmostEqual(abs(float(f[8])), 1.0)  # the composed target: (0,0,0,±1)
        self.assertEqual(f[-2:], ["seq", "7"])
        self.assertEqual(lines[2].split()[3:], ["delete", "arm/base"])
        self.assertGreater(float(lines[1].split()[0]), float(lines[0].split()[0]))

    def test_tap_prints_the_objects_own_smoothing_where_it_has_some(self):
        q = ["--quat", 1, 0, 0, 0]
        with Daemon() as d:
            tap = Background("-p", d.port, "tap", "s/*", "--count", "4")
            try:
                wait_tap(self, d)
                for extra in (["--tau-ms", 300, "--delay-ms", "auto"], ["--delay-ms", 12.5],
                              ["--tau-ms", "default", "--delay-ms", "default"]):
                    r = run("-p", d.port, "set", "s/a", *q, *extra)
                    self.assertEqual(r.rc, 0, r)
                r = run("-p", d.port, "rotate", "s/a", "--rotvec", 0, 0, 0.5, "--tau-ms", 0.25)
                self.assertEqual(r.rc, 0, r)
                r = tap.finish()
            finally:
                tap.kill()
        self.assertEqual(r.rc, 0, r)
        tails = [l.split(" mode ")[1] for l in r.lines()]
        self.assertEqual(tails, ["follow tau_ms 300 delay_ms auto",
                                 "follow tau_ms 300 delay_ms 12.5",
                                 "follow",
                                 "follow tau_ms 0.25"])

    def test_replay_gives_each_object_the_recorded_smoothing(self):
        # s/a gets its own settings, changes one and drops both; s/b keeps its tau; s/c never
        # has any. The replay's daemon gave s/c a tau of its own before: the replay's null
        # (the recording's "none of its own") takes it back to the daemon's.
        q = ["--quat", 1, 0, 0, 0]
        updates = [("s/a", ["--tau-ms", 300, "--delay-ms", "auto"]), ("s/b", ["--tau-ms", 7]),
                   ("s/c", []), ("s/a", ["--delay-ms", 12.5]),
                   ("s/a", ["--tau-ms", "default", "--delay-ms", "default"]), ("s/b", [])]
        with Daemon() as d:
            rec = Background("-p", d.port, "record", self.path, "--count", len(updates))
            try:
                wait_tap(self, d)
                for name, extra in updates:
                    r = run("-p", d.port, "set", name, *q, *extra)
                    self.assertEqual(r.rc, 0, r)
                r = rec.finish()
            finally:
                rec.kill()
            self.assertEqual(r.rc, 0, r)
        _, src = read_recording(self.path)
        self.assertEqual([(e.get("tau_ms"), e.get("delay_ms")) for e in src],
                         [(300, "auto"), (7, None), (None, None), (300, 12.5), (None, None),
                          (7, None)])
        out = os.path.join(self.dir, "out.ndjson")
        with Daemon() as d:
            self.assertEqual(run("-p", d.port, "set", "s/c", *q, "--tau-ms", 999).rc, 0)
            rec = Background("-p", d.port, "record", out, "--count", len(updates))
            try:
                wait_tap(self, d)
                r = run("-p", d.port, "replay", self.path, "--speed", 10)
                self.assertEqual(r.rc, 0, r)
                rr = rec.finish()
            finally:
                rec.kill()
            self.assertEqual(rr.rc, 0, rr)
            tau = {}
            for name in ("s/a", "s/b", "s/c"):
                g = run("-p", d.port, "--json", "get", name)
                self.assertEqual(g.rc, 0, g)
                g = json.loads(g.out)
                tau[name] = (g["tau_ms"], g["delay_ms"], g["delay"])
        _, got = read_recording(out)
        self.assertEqual([(e["name"], e.get("tau_ms"), e.get("delay_ms")) for e in got],
                         [(e["name"], e.get("tau_ms"), e.get("delay_ms")) for e in src])
        self.assertEqual(tau, {"s/a": (100, 100, "fixed"), "s/b": (7, 100, "fixed"),
                               "s/c": (100, 100, "fixed")})

    def test_replay_speed_rename_and_loop(self):
        with Daemon() as d:
            rec = Background("-p", d.port, "record", self.path, "--count", 3)
            try:
                wait_tap(self, d)
                for k, name in enumerate(["arm/a", "arm/b", "base"]):
                    msg = json.dumps({"op": "set", "name": name, "q": axis_angle([0, 0, 1], k),
                                      "seq": 40 + k, "t": 100 + k * 0.05, "ack": True})
                    self.assertEqual(run("-p", d.port, "send", msg).rc, 0)
                r = rec.finish()
            finally:
                rec.kill()
            self.assertEqual(r.rc, 0, r)
        _, src = read_recording(self.path)
        out = os.path.join(self.dir, "out.ndjson")
        with Daemon() as d:
            rec = Background("-p", d.port, "record", out)
            try:
                wait_tap(self, d)
                r = run("-p", d.port, "replay", self.path, "--speed", 2, "--loop", "--rename",
                        "arm/=robot/arm/", "--duration", 0.35, "-v")
                self.assertEqual(r.rc, 0, r)
                wait_tap(self, d, entries=6)
                rec.signal(signal.SIGINT)
                rr = rec.finish()
            finally:
                rec.kill()
            self.assertEqual(rr.rc, 0, rr)
        _, got = read_recording(out)
        self.assertGreaterEqual(len(got), 6)  # at least two loops
        self.assertEqual([e["name"] for e in got[:6]],
                         ["robot/arm/a", "robot/arm/b", "base"] * 2)
        span = src[-1]["arrival"] - src[0]["arrival"]
        gap = span / 2  # the mean interval of 3 entries
        at_max = max(e["at"] - src[0]["at"] for e in src)
        t_period = max(span + gap, at_max + gap)  # t never goes back at a loop's start
        for j, e in enumerate(got[:6]):
            s = src[j % 3]
            self.assertEqual(e["q"], s["q"])
            self.assertEqual(e["seq"], j // 3 + 1)  # per object, through the loops
            want = (s["at"] - src[0]["at"] + (j // 3) * t_period) / 2
            self.assertAlmostEqual(e["t"], want, delta=1e-12)
        ts = [e["t"] for e in got]
        self.assertEqual(ts, sorted(ts))

    def test_replay_refuses_what_is_not_a_recording(self):
        cases = [("", "line 1: empty file"),
                 ('{"x":1}\n', "line 1: not an orientd recording"),
                 ('{"orientd_record":2}\n', "line 1: a recording format this orientctl does"),
                 ('{"orientd_record":1}\n{"op":"tap","kind":"set","name":"a"}\n', "line 2:")]
        for text, want in cases:
            with open(self.path, "w") as f:
                f.write(text)
            r = run("-p", 9, "replay", self.path)  # nothing is sent: port 9 is never asked
            self.assertEqual(r.rc, 2, r)
            self.assertIn(want, r.err)
        r = run("-p", 9, "replay", os.path.join(self.dir, "missing"))
        self.assertEqual(r.rc, 2, r)
        self.assertIn("No such file", r.err)
        r = run("replay", self.path, "--rename", "noequals")
        self.assertEqual(r.rc, 2, r)
        self.assertIn("is not FROM=TO", r.err)
        r = run("replay", self.path, "--speed", "0.0001")
        self.assertEqual(r.rc, 2, r)
        self.assertIn("below 0.001", r.err)
        # absurd times (a damaged or hostile file) are refused, not scheduled
        entry = ('{"op":"tap","kind":"set","name":"a","q":[1,0,0,0],"parent":null,'
                 '"mode":"snap","at":%s,"arrival":%s,"source":"127.0.0.1:1"}\n')
        for at, arrival in (("0", "0"), ("1e20", "1e20")), (("5", "5"), ("1", "1")):
            with open(self.path, "w") as f:
                f.write('{"orientd_record":1}\n' + entry % at + entry % arrival)
            r = run("-p", 9, "replay", self.path, timeout=5)
            self.assertEqual(r.rc, 2, r)
            self.assertIn("times go backwards or span more than", r.err)

    def test_record_keeps_every_entry_through_renewals_under_traffic(self):
        # A tap entry used to be taken for the answer to the renewal in flight: record stopped
        # with "unexpected reply" and lost it. A 0.2 s timeout renews five times a second.
        with Daemon("--sub-timeout", "0.2", "--rate-limit", "0") as d:
            rec = Background("-p", d.port, "record", self.path)
            try:
                wait_tap(self, d)
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                end, k = time.monotonic() + 2.0, 0
                while time.monotonic() < end:
                    for _ in range(40):  # about 4,000 entries a second
                        k += 1
                        s.sendto(json.dumps({"op": "set", "name": "busy/%d" % (k % 50),
                                             "q": [1, 0, 0, 0]}).encode(), d.addr)
                    time.sleep(0.01)
                s.close()
                wait_tap(self, d, entries=k)
                rec.signal(signal.SIGINT)
                r = rec.finish()
            finally:
                rec.kill()
            with d.client() as c:
                st = c.stats()
        self.assertEqual(r.rc, 0, r)
        self.assertNotIn("unexpected", r.err)
        _, got = read_recording(self.path)
        self.assertEqual(len(got), st["tap_entries"])
        self.assertGreater(st["requests"]["subscribe"], 5)  # renewed all along

    def test_tap_without_admin_is_forbidden(self):
        keys = os.path.join(self.dir, "keys")
        k = run("keygen", "reader", "read:*")
        self.assertEqual(k.rc, 0, k)
        with open(keys, "w") as f:
            f.write(k.out)
        os.chmod(keys, 0o600)
        with Daemon("--keys", keys) as d:
            r = run("-p", d.port, "--key", "reader", "--key-file", keys, "tap", "--count", 1)
        self.assertEqual(r.rc, 1, r)
        self.assertIn("forbidden", r.err)


if __name__ == "__main__":
    unittest.main()
