"""orientctl's streaming commands against a real orientd: watch (human and NDJSON, globs,
--count, --duration, removed names, Ctrl-C unsubscribing), spin as a source that watch sees
turning at its rate, and monitor's per-second table and JSON lines; positions, --local (local
poses and parents) and --velocity (omega and vel of moving objects) in both."""
import fcntl
import json
import math
import os
import pty
import re
import select
import signal
import struct
import subprocess
import termios
import time
import unittest

import clitest
from clitest import Background, run
from harness import Daemon, axis_angle, qangle, qnorm, wait_until

LINE = re.compile(r"^(\d+) +(\S+) +(-?[0-9.e+-]+) +(-?[0-9.e+-]+) +(-?[0-9.e+-]+) "
                  r"+(-?[0-9.e+-]+)((?: +-?[0-9.e+-]+){3})?$")


LABELS = {"p": 3, "parent": 1, "omega": 3, "vel": 3}


def parse_extras(line):
    """(tick, name, [numbers before the first label], {label: values}) of a watch line with
    its labelled groups (p X Y Z, parent P, omega X Y Z, vel X Y Z)."""
    tok = line.split()
    i, nums, extras = 2, [], {}
    while i < len(tok) and tok[i] not in LABELS:
        nums.append(float(tok[i]))
        i += 1
    while i < len(tok):
        label, n = tok[i], LABELS[tok[i]]
        vals = tok[i + 1:i + 1 + n]
        assert len(vals) == n, "short group %s in %r" % (label, line)
        extras[label] = vals[0] if label == "parent" else [float(v) for v in vals]
        i += 1 + n
    return int(tok[0]), tok[1], nums, extras


def close(a, b, eps=1e-8):
    return len(a) == len(b) and all(abs(x - y) < eps for x, y in zip(a, b))


def parse_watch(lines):
    """[(tick, name, [w,x,y,z], [euler...] or None)] from watch's human lines."""
    out = []
    for l in lines:
        m = LINE.match(l)
        assert m, "not a watch line: %r" % l
        eul = [float(v) for v in m.group(7).split()] if m.group(7) else None
        out.append((int(m.group(1)), m.group(2), [float(m.group(i)) for i in range(3, 7)], eul))
    return out


class Watch(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = Daemon("--mode", "snap", "--tick-hz", "100")
        cls.c = cls.d.client()

    @classmethod
    def tearDownClass(cls):
        cls.c.close()
        cls.d.stop()

    def ctl(self, *args):
        r = run("-p", self.d.port, *args)
        clitest.check_clean(self, r.err)
        return r

    def bg(self, *args):
        return Background("-p", self.d.port, *args)

    def set(self, name, q):
        ack = self.c.request({"op": "set", "name": name, "q": q, "ack": True, "id": name[:30]})
        self.assertEqual(ack["op"], "ack", ack)

    def subscribers(self):
        return self.c.stats()["subscribers"]

    def test_watch_prints_aligned_lines_of_the_first_full_frame_for_its_globs(self):
        self.set("wa/one", [1, 0, 0, 0])
        self.set("wa/a-much-longer-name-than-sixteen", [-0.6, 0, 0.8, 0])
        self.set("wb/other", [0, 0, 1, 0])
        r = self.ctl("watch", "wa/*", "--count", "1")
        self.assertEqual(r.rc, 0, r)
        rows = parse_watch(r.lines())
        self.assertEqual(sorted(n for _, n, _, _ in rows),
                         ["wa/a-much-longer-name-than-sixteen", "wa/one"])
        self.assertEqual(len({t for t, _, _, _ in rows}), 1)
        # the numbers start in the same column on every line, a minus sign one to the left
        starts = {len(re.match(r"^\d+ +\S+ +-?", l).group(0)) for l in r.lines()}
        self.assertEqual(len(starts), 1, r.out)
        self.assertIn("wa/a-much-longer-name-than-sixteen -0.6", r.out)

    def test_watch_count_prints_whole_frames_of_several_datagrams(self):
        names = ["wm/%03d" % i for i in range(80)]
        for i, n in enumerate(names):
            self.set(n, axis_angle([0, 1, 0], i / 100.0))
        r = self.ctl("watch", "wm/*", "--count", "1")
        self.assertEqual(r.rc, 0, r)
        rows = parse_watch(r.lines())
        self.assertEqual(sorted(n for _, n, _, _ in rows), names)
        self.assertEqual(len({t for t, _, _, _ in rows}), 1)
        j = self.ctl("--json", "watch", "wm/*", "--count", "1")
        parts = [json.loads(l) for l in j.lines()]
        self.assertGreater(len(parts), 1, "one datagram: multi-part frames untested")
        self.assertEqual(sorted(p["part"][0] for p in parts), list(range(parts[0]["part"][1])))
        self.assertEqual(len({p["tick"] for p in parts}), 1)

    def test_watch_shows_positions_and_with_local_local_poses_and_every_parent(self):
        z90 = axis_angle([0, 0, 1], math.pi / 2)
        for msg in ({"name": "wl/base", "q": z90, "p": [1, 0, 0]},
                    {"name": "wl/base/c", "q": [1, 0, 0, 0], "p": [0, 2, 0], "parent": "wl/base"},
                    {"name": "wl/plain", "q": [0, 1, 0, 0]}):
            ack = self.c.request(dict(msg, op="set", ack=True, id=msg["name"]))
            self.assertEqual(ack["op"], "ack", ack)
        r = self.ctl("watch", "wl/*", "--count", "1")
        self.assertEqual(r.rc, 0, r)
        world = {n: (q, x) for _, n, q, x in map(parse_extras, r.lines())}
        self.assertEqual(sorted(world), ["wl/base", "wl/base/c", "wl/plain"])
        self.assertLess(qangle(world["wl/base"][0], z90), 1e-9)
        self.assertEqual(world["wl/base"][1], {"p": [1, 0, 0]})  # a root: no parent column
        self.assertLess(qangle(world["wl/base/c"][0], z90), 1e-9)  # world: the parent's turn
        self.assertTrue(close(world["wl/base/c"][1]["p"], [-1, 0, 0]))
        self.assertEqual(world["wl/base/c"][1]["parent"], "wl/base")  # a full frame names it
        plain = [l for l in r.lines() if " wl/plain " in l][0]
        self.assertTrue(LINE.match(plain), plain)  # nothing to add: the line as it always was
        self.assertEqual(world["wl/plain"][1], {})
        lines = [l for l in r.lines() if " p " in l]
        self.assertEqual(len({l.index(" p ") for l in lines}), 1, lines)  # aligned
        r = self.ctl("watch", "wl/*", "--count", "1", "--local", "--euler", "ZYX", "--deg")
        self.assertEqual(r.rc, 0, r)
        local = {n: (q, x) for _, n, q, x in map(parse_extras, r.lines())}
        self.assertEqual(local["wl/base"][1], {"p": [1, 0, 0], "parent": "-"})
        self.assertEqual(local["wl/base"][0][4:], [90, 0, 0])  # Euler angles, then p
        self.assertLess(qangle(local["wl/base/c"][0][:4], [1, 0, 0, 0]), 1e-9)
        self.assertEqual(local["wl/base/c"][1], {"p": [0, 2, 0], "parent": "wl/base"})
        self.assertEqual(local["wl/plain"][1], {"parent": "-"})

    def test_watch_shows_a_detach_as_parent_dash_in_the_next_frame(self):
        for msg in ({"name": "wd/p", "q": [1, 0, 0, 0], "p": [0, 0, 1]},
                    {"name": "wd/c", "q": [1, 0, 0, 0], "p": [1, 0, 0], "parent": "wd/p"}):
            self.assertEqual(self.c.request(dict(msg, op="set", ack=True, id=msg["name"]))["op"],
                             "ack")
        w = self.bg("watch", "wd/*")
        try:
            self.assertTrue(w.read_lines(2, 5.0))
            self.c.request({"op": "set", "name": "wd/c", "parent": None, "ack": True, "id": "d"})
            found = wait_until(lambda: [e for e in map(parse_extras, w.read_lines(
                len(w.lines) + 1, 0.2)) if e[1] == "wd/c" and e[3].get("parent") == "-"], 5.0)
            w.signal(signal.SIGINT)
            r = w.finish()
        finally:
            w.kill()
        self.assertTrue(found, w.lines)
        self.assertTrue(close(found[0][3]["p"], [1, 0, 1]), found)  # the world pose kept
        self.assertEqual(r.rc, 0, r)

    def test_watch_json_prints_each_frame_datagram_as_ndjson(self):
        self.set("wj/a", [1, 0, 0, 0])
        r = self.ctl("--json", "watch", "wj/*", "--count", "4")
        self.assertEqual(r.rc, 0, r)
        frames = [json.loads(l) for l in r.lines()]
        self.assertTrue(all(f["op"] == "state" for f in frames))
        ticks = [f["tick"] for f in frames]
        self.assertEqual(len(set(ticks)), 4)
        self.assertEqual(ticks, sorted(ticks))
        self.assertTrue(frames[0]["full"])
        self.assertEqual([o["name"] for o in frames[0]["objects"]], ["wj/a"])

    def test_watch_ends_after_duration_and_unsubscribes(self):
        r = self.ctl("watch", "nothing/*", "--duration", "0.3")
        self.assertEqual(r.rc, 0, r)
        self.assertGreaterEqual(r.elapsed, 0.3)
        self.assertLess(r.elapsed, 3.0)
        self.assertTrue(wait_until(lambda: self.subscribers() == 0, 3.0))

    def test_ctrl_c_ends_watch_cleanly_and_unsubscribes(self):
        self.set("wc/a", [1, 0, 0, 0])
        w = self.bg("-v", "watch", "wc/*")
        try:
            self.assertTrue(w.read_lines(1, 5.0), "watch printed nothing")
            self.assertEqual(self.subscribers(), 1)
            w.signal(signal.SIGINT)
            r = w.finish()
        finally:
            w.kill()
        self.assertEqual(r.rc, 0, r)
        clitest.check_clean(self, r.err)
        self.assertIn("unsubscribed", r.err)
        self.assertEqual(self.subscribers(), 0)

    def test_watch_ends_cleanly_when_its_reader_goes_away(self):
        self.set("wp/a", [1, 0, 0, 0])
        w = self.bg("watch", "wp/*")
        try:
            self.assertTrue(w.read_lines(1, 5.0))
            w.proc.stdout.close()  # like `orientctl watch | head -1` once head has its line
            rc = w.proc.wait(5.0)
            err = w.proc.stderr.read().decode(errors="replace")
        finally:
            w.kill()
        self.assertEqual(rc, 0, err)
        clitest.check_clean(self, err)
        self.assertTrue(wait_until(lambda: self.subscribers() == 0, 3.0))

    def test_watch_shows_a_removed_name(self):
        self.set("wr/a", [1, 0, 0, 0])
        w = self.bg("watch", "wr/*")
        try:
            self.assertTrue(w.read_lines(1, 5.0))
            self.c.request({"op": "delete", "name": "wr/a", "id": "del"})
            lines = wait_until(lambda: [l for l in w.read_lines(len(w.lines) + 1, 0.2)
                                        if l.endswith(" removed")], 5.0)
            w.signal(signal.SIGTERM)
            r = w.finish()
        finally:
            w.kill()
        self.assertTrue(lines, w.lines)
        self.assertRegex(lines[0], r"^\d+ +wr/a +removed$")
        self.assertEqual(r.rc, 0, r)

    def test_watch_receives_a_spins_frames_turning_at_its_rate(self):
        spin = self.bg("spin", "sp/a", "--axis", "0", "0", "1", "--dps", "90", "--hz", "50",
                       "--duration", "20")
        try:
            self.assertTrue(wait_until(lambda: "sp/a" in self.ctl("list", "sp/*").out, 5.0))
            r = self.ctl("watch", "sp/*", "--count", "30", "--euler", "ZYX", "--deg")
            spin.signal(signal.SIGINT)
            sr = spin.finish()
        finally:
            spin.kill()
        self.assertEqual(r.rc, 0, r)
        self.assertEqual(sr.rc, 0, sr)
        clitest.check_clean(self, sr.err)
        rows = parse_watch(r.lines())
        # snap mode, 50 updates/s, 100 ticks/s: the object is in about every other frame
        self.assertGreaterEqual(len(rows), 10)
        ticks = [t for t, _, _, _ in rows]
        self.assertEqual(ticks, sorted(set(ticks)))
        for _, name, q, eul in rows:
            self.assertEqual(name, "sp/a")
            self.assertAlmostEqual(qnorm(q), 1.0, places=8)
            self.assertLess(abs(q[1]) + abs(q[2]), 1e-9)  # about z only
            self.assertLess(qangle(q, axis_angle([0, 0, 1], math.radians(eul[0]))), 1e-8)
        # 90 deg/s at 100 ticks/s: the yaw advances ~0.9 degree per tick
        (t0, _, _, e0), (t1, _, _, e1) = rows[0], rows[-1]
        dps = ((e1[0] - e0[0]) % 360) / ((t1 - t0) / 100.0)
        self.assertLess(abs(dps - 90), 25, (dps, rows[0], rows[-1]))

    def test_spin_sends_seq_and_t_and_ends_after_its_duration(self):
        r = self.ctl("-v", "spin", "sd/a", "--axis", "1", "0", "0", "--dps", "45", "--hz", "40",
                     "--duration", "0.5")
        self.assertEqual(r.rc, 0, r)
        sent = re.findall(r"spin sd/a seq (\d+) t ([0-9.]+)", r.err)
        self.assertGreaterEqual(len(sent), 15)
        self.assertEqual([int(s) for s, _ in sent], list(range(1, len(sent) + 1)))
        times = [float(t) for _, t in sent]
        self.assertEqual(times, sorted(times))
        self.assertLess(times[-1], 0.5)
        g = self.c.handshake({"op": "get", "name": "sd/a", "id": "g"})
        self.assertEqual(g["updates"], len(sent))
        angle = math.radians(45 * times[-1])
        self.assertLess(qangle(g["target"], axis_angle([1, 0, 0], angle)), 1e-6)

    def test_watch_hz_gets_one_frame_every_tick_hz_over_hz_ticks(self):
        self.set("hz/a", [1, 0, 0, 0])
        r = self.ctl("--json", "watch", "hz/*", "--hz", "20", "--count", "5")
        self.assertEqual(r.rc, 0, r)
        ticks = [json.loads(l)["tick"] for l in r.lines()]
        self.assertEqual(len(ticks), 5)
        self.assertEqual({b - a for a, b in zip(ticks, ticks[1:])}, {5})  # 100 Hz / 20 Hz

    def test_the_subscribe_handshake_is_transparent(self):
        r = self.ctl("-v", "-v", "watch", "--count", "1")
        self.assertEqual(r.rc, 0, r)
        self.assertIn('< {"op":"challenge"', r.err)
        self.assertRegex(r.err, r'> \{"op":"subscribe".*"cookie":')
        self.assertIn('< {"op":"subscribed"', r.err)


class Race(unittest.TestCase):
    def test_a_frame_read_with_the_subscribed_reply_still_ends_watch_cleanly(self):
        # At 1000 ticks/s the first frame often arrives in the same socket read as the
        # subscribed reply, so --count 1 stops while the subscribe call is still returning.
        with Daemon("--tick-hz", "1000") as d:
            run("-p", d.port, "set", "race/a", "--quat", "1", "0", "0", "0")
            for i in range(15):
                r = run("-p", d.port, "watch", "--count", "1")
                self.assertEqual(r.rc, 0, (i, r))
                clitest.check_clean(self, r.err)
                self.assertEqual(len(r.lines()), 1, r)
            with d.client() as c:
                self.assertTrue(wait_until(lambda: c.stats()["subscribers"] == 0, 3.0))


class Renewal(unittest.TestCase):
    def test_watch_renews_its_subscription_before_it_expires(self):
        with Daemon("--sub-timeout", "1", "--tick-hz", "50") as d:
            r = run("-p", d.port, "-v", "--json", "watch", "--duration", "1.9")
            self.assertEqual(r.rc, 0, r)
            clitest.check_clean(self, r.err)
            self.assertGreaterEqual(r.err.count("subscription renewed"), 2, r.err)
            ticks = [json.loads(l)["tick"] for l in r.lines()]
            # frames all along: about 1.9 s x 50 Hz, with no hole where it would have expired
            self.assertGreater(len(ticks), 75)
            self.assertEqual(ticks, list(range(ticks[0], ticks[0] + len(ticks))))
            with d.client() as c:
                self.assertEqual(c.stats()["sub_expired"], 0)


    def test_a_refused_cookie_is_replaced_by_a_fresh_handshake_transparently(self):
        seen = []

        def spoil_the_first_renewal(data):  # as if the cookie had expired on the way
            if b'"op":"subscribe"' in data and b'"cookie":"' in data:
                seen.append(data)
                if len(seen) == 2:
                    return re.sub(rb'"cookie":"[0-9a-f]', b'"cookie":"g', data)
            return data

        with Daemon("--sub-timeout", "1", "--tick-hz", "50") as d:
            relay = clitest.Relay(d.addr, upstream=spoil_the_first_renewal)
            try:
                r = run("-p", relay.port, "-v", "-v", "--json", "watch", "--duration", "1.5")
            finally:
                relay.close()
        self.assertEqual(r.rc, 0, r)
        self.assertIn('"code":"bad_cookie"', r.err)
        after = r.err.split('"code":"bad_cookie"', 1)[1]
        self.assertIn('< {"op":"challenge"', after)
        self.assertIn("subscription renewed", after)
        ticks = [json.loads(l)["tick"] for l in r.lines()]
        self.assertEqual(ticks, list(range(ticks[0], ticks[0] + len(ticks))))
        self.assertGreater(len(ticks), 60)


class Monitor(unittest.TestCase):
    def test_monitor_json_gives_a_line_per_second_with_rates_and_daemon_counters(self):
        with Daemon("--tick-hz", "50") as d:
            spin = Background("-p", d.port, "spin", "mo/a", "--axis", "0", "1", "0", "--dps",
                              "30", "--hz", "25", "--duration", "20")
            try:
                m = run("-p", d.port, "--json", "monitor", "mo/*", "--duration", "2.6")
                spin.signal(signal.SIGINT)
                self.assertEqual(spin.finish().rc, 0)
            finally:
                spin.kill()
            self.assertEqual(m.rc, 0, m)
            clitest.check_clean(self, m.err)
            lines = [json.loads(l) for l in m.lines()]
            self.assertIn(len(lines), (2, 3), m.out)  # 3 only if subscribing took > 0.4 s
            for a, b in zip(lines, lines[1:]):
                self.assertAlmostEqual(b["t"] - a["t"], 1.0, delta=0.25)
            last = lines[-1]
            self.assertAlmostEqual(last["frames_per_s"], 50, delta=10)
            self.assertEqual(last["lost"], 0)
            (row,) = last["objects"]
            self.assertEqual(row["name"], "mo/a")
            self.assertAlmostEqual(row["updates_per_s"], 25, delta=5)  # the spin's --hz
            self.assertAlmostEqual(row["frames_per_s"], 50, delta=10)
            self.assertLess(row["age"], 0.5)
            self.assertAlmostEqual(qnorm(row["q"]), 1.0, places=8)
            self.assertEqual(last["stats"]["objects"], 1)
            self.assertEqual(last["stats"]["subscribers"], 1)

    def test_monitor_counts_the_frames_lost_on_the_way(self):
        with Daemon("--tick-hz", "50") as d:
            # Drops start only after 5 frames went through: the monitor may still be setting up
            # its session when the first ones arrive, and must not be charged for those.
            relay = clitest.Relay(d.addr)
            relay.drop = lambda tick: tick % 5 == 3 and len(relay.forwarded) >= 5
            spin = Background("-p", d.port, "spin", "ml/a", "--axis", "1", "0", "0", "--dps",
                              "40", "--hz", "25", "--duration", "20")
            try:
                self.assertTrue(wait_until(lambda: "ml/a" in run("-p", d.port, "list").out))
                m = run("-p", relay.port, "--json", "monitor", "--duration", "1.5")
                spin.signal(signal.SIGINT)
                self.assertEqual(spin.finish().rc, 0)
            finally:
                spin.kill()
                relay.close()
            self.assertEqual(m.rc, 0, m)
            last = json.loads(m.lines()[-1])
            expected = len([t for t in relay.dropped if t <= last["tick"]])
            self.assertGreater(expected, 5)
            self.assertEqual(last["lost"], expected)
            (row,) = last["objects"]  # moving (follow) all along: in every frame it missed
            self.assertEqual(row["lost"], expected)

    def test_monitor_gives_a_settled_object_the_daemons_age(self):
        with Daemon() as d, d.client() as c:
            c.request({"op": "set", "name": "ma/a", "q": [0, 0, 0, 1], "ack": True, "id": 1})
            age = lambda: c.handshake({"op": "get", "name": "ma/a", "id": "g"})["age"]
            self.assertTrue(wait_until(lambda: age() > 0.5, 5.0, interval=0.05))
            before = age()
            m = run("-p", d.port, "--json", "monitor", "--duration", "1.3")
            self.assertEqual(m.rc, 0, m)
            (row,) = json.loads(m.lines()[-1])["objects"]
            self.assertIsNotNone(row["age"])
            # its age when monitor started plus the second until the line, not since first sight
            self.assertGreater(row["age"], before + 0.9)
            self.assertLess(row["age"], before + 5.0)

    def test_monitor_redraws_the_screen_on_a_terminal(self):
        with Daemon() as d:
            run("-p", d.port, "set", "mtty/a", "--quat", "1", "0", "0", "0")
            master, slave = pty.openpty()
            # a 40-column terminal: every line is cut at its width, as top does
            fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 40, 0, 0))
            p = subprocess.Popen([clitest.ORIENTCTL, "-p", str(d.port), "monitor", "--duration",
                                  "1.2"], stdin=subprocess.DEVNULL, stdout=slave,
                                 stderr=subprocess.PIPE, env=clitest.child_env(None))
            os.close(slave)
            out, deadline = b"", time.monotonic() + 10
            try:
                while time.monotonic() < deadline:
                    if select.select([master], [], [], deadline - time.monotonic())[0]:
                        try:
                            chunk = os.read(master, 4096)
                        except OSError:  # the terminal closed: monitor exited
                            break
                        if not chunk:
                            break
                        out += chunk
                rc = p.wait(5)
            finally:
                os.close(master)
                if p.poll() is None:
                    p.kill()
                p.wait()
                p.stderr.close()
            self.assertEqual(rc, 0)
            self.assertTrue(out.startswith(b"\x1b[H\x1b[J"), out[:80])
            self.assertIn(b"mtty/a", out)
            lines = out.replace(b"\x1b[H\x1b[J", b"").split(b"\r\n")
            self.assertIn(b"NAME                   UPD/S   FRM/S   L", lines)
            self.assertTrue(all(len(l) <= 40 for l in lines), lines)

    def test_monitor_prints_a_table_with_a_summary_row(self):
        with Daemon() as d:
            run("-p", d.port, "set", "mt/a", "--quat", "1", "0", "0", "0")
            m = run("-p", d.port, "monitor", "--duration", "2.3")
            self.assertEqual(m.rc, 0, m)
            clitest.check_clean(self, m.err)
            blocks = [b.split("\n") for b in m.out.strip().split("\n\n")]
            self.assertIn(len(blocks), (2, 3), m.out)
            self.assertIn("daemon: objects=1 ", blocks[0][0])  # counters from the first table
            block = blocks[-1]
            k = next(i for i, l in enumerate(block) if l.startswith("NAME"))
            daemon, (head, row, summary) = " ".join(block[:k]), block[k:]
            self.assertTrue(daemon.startswith("daemon: objects=1 "), block)
            self.assertIn("subscribers=1", daemon)
            self.assertIn("uptime=", daemon)
            self.assertEqual(head.split(), ["NAME", "UPD/S", "FRM/S", "LOST", "AGE", "W", "X",
                                            "Y", "Z"])
            self.assertEqual(row.split()[0], "mt/a")
            self.assertEqual(row.split()[1], "0.0")  # set once: no updates a second since
            self.assertEqual(len(row.split()), 9)
            self.assertTrue(summary.startswith("(all) "))
            self.assertTrue(all(len(l) <= 80 for l in block), block)

    def test_monitor_euler_shows_the_angles_in_the_order_given(self):
        with Daemon() as d:
            run("-p", d.port, "set", "me/a", "--euler", "30", "-20", "10", "--order", "ZYX",
                "--deg")
            m = run("-p", d.port, "monitor", "--euler", "ZYX", "--deg", "--duration", "1.2")
            self.assertEqual(m.rc, 0, m)
            block = m.out.strip().split("\n\n")[-1].split("\n")
            k = next(i for i, l in enumerate(block) if l.startswith("NAME"))
            self.assertEqual(block[k].split()[5:], ["Z", "Y", "X"])
            self.assertEqual([float(v) for v in block[k + 1].split()[5:]], [30, -20, 10])
            j = run("-p", d.port, "--json", "monitor", "--euler", "zyx", "--duration", "1.2")
            (row,) = json.loads(j.lines()[-1])["objects"]
            self.assertEqual(len(row["euler"]), 3)


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


class Velocity(unittest.TestCase):
    """A hub turning slowly about z (follow, tau 5 s), a rim on it, and a settled object."""

    @classmethod
    def setUpClass(cls):
        cls.d = Daemon("--mode", "follow", "--smoothing-ms", "5000", "--tick-hz", "50")
        cls.c = cls.d.client()
        for msg in ({"name": "wv/hub", "q": [1, 0, 0, 0], "p": [0, 0, 0]},
                    {"name": "wv/hub/rim", "q": [1, 0, 0, 0], "p": [2, 0, 0], "parent": "wv/hub"},
                    {"name": "wv/still", "q": [1, 0, 0, 0]},
                    {"name": "wv/hub", "q": axis_angle([0, 0, 1], math.radians(170))}):
            ack = cls.c.request(dict(msg, op="set", ack=True, id=msg["name"]))
            assert ack["op"] == "ack", ack
        omega_z = lambda: cls.c.handshake({"op": "get", "name": "wv/hub", "id": "g"})["omega"][2]
        assert wait_until(lambda: omega_z() > 0.01, 5.0), "the hub does not turn"

    @classmethod
    def tearDownClass(cls):
        cls.c.close()
        cls.d.stop()

    def ctl(self, *args):
        r = run("-p", self.d.port, *args)
        clitest.check_clean(self, r.err)
        self.assertEqual(r.rc, 0, r)
        return r

    def test_watch_velocity_shows_omega_and_vel_of_moving_objects_only(self):
        rows = {n: x for _, n, _, x in map(parse_extras, self.ctl(
            "watch", "wv/*", "--velocity", "--count", "1").lines())}
        hub, rim = rows["wv/hub"], rows["wv/hub/rim"]
        self.assertTrue(close(hub["omega"][:2], [0, 0]) and hub["omega"][2] > 0.01, hub)
        self.assertTrue(close(hub["vel"], [0, 0, 0]), hub)
        # the rim is carried round: the hub's omega, and omega x r for its velocity
        self.assertTrue(close(rim["omega"], hub["omega"]), (rim, hub))
        r = [a - b for a, b in zip(rim["p"], hub["p"])]
        self.assertTrue(close(rim["vel"], cross(hub["omega"], r), 1e-6), (rim, hub))
        self.assertGreater(abs(rim["vel"][0]) + abs(rim["vel"][1]), 0.01)
        self.assertNotIn("omega", rows["wv/still"])
        self.assertNotIn("vel", rows["wv/still"])
        # in local space the rim does not move in its parent's frame: no velocities
        rows = {n: x for _, n, _, x in map(parse_extras, self.ctl(
            "watch", "wv/*", "--velocity", "--local", "--count", "1").lines())}
        self.assertGreater(rows["wv/hub"]["omega"][2], 0.01)
        self.assertEqual(rows["wv/hub/rim"], {"p": [2, 0, 0], "parent": "wv/hub"})

    def test_monitor_shows_position_parent_and_velocities(self):
        m = self.ctl("--json", "monitor", "wv/*", "--local", "--velocity", "--duration", "1.3")
        objs = {o["name"]: o for o in json.loads(m.lines()[-1])["objects"]}
        hub, rim, still = objs["wv/hub"], objs["wv/hub/rim"], objs["wv/still"]
        self.assertIsNone(hub["parent"])
        self.assertGreater(hub["omega"][2], 0.01)
        self.assertEqual((rim["parent"], rim["p"], rim["omega"]), ("wv/hub", [2, 0, 0], [0, 0, 0]))
        self.assertNotIn("p", still)
        self.assertEqual((still["omega"], still["vel"]), ([0, 0, 0], [0, 0, 0]))
        m = self.ctl("monitor", "wv/*", "--local", "--velocity", "--duration", "1.3")
        block = m.out.strip().split("\n\n")[-1].split("\n")
        block = block[next(i for i, l in enumerate(block) if l.startswith("NAME")):]
        names = [l.split()[0] for l in block]
        self.assertEqual(names, ["NAME", "wv/hub", "p", "parent", "omega", "vel",
                                 "wv/hub/rim", "p", "parent", "omega", "vel",
                                 "wv/still", "parent", "omega", "vel", "(all)"], m.out)
        rim_lines = block[7:11]
        self.assertEqual(rim_lines[:2], ["  p      2 0 0", "  parent wv/hub"])
        self.assertTrue(all(len(l) <= 80 for l in block if l.startswith("  ")), block)
        hub_omega = floats_of(block[4])
        self.assertGreater(hub_omega[2], 0.01)
        # without them: the table as it always was
        m = self.ctl("monitor", "wv/still", "--duration", "1.3")
        block = m.out.strip().split("\n\n")[-1].split("\n")
        self.assertEqual([l.split()[0] for l in block if not l.startswith(("daemon:", " "))],
                         ["NAME", "wv/still", "(all)"])


def floats_of(line):
    return [float(v) for v in line.split()[1:]]


if __name__ == "__main__":
    unittest.main()
