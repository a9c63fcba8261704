"""Smoothing as subscribers see it: follow decays by exp(-dt/tau) per tick without overshoot
and settles (then is no longer sent), snap and teleport are immediate, interp shows the
slerped sample at now - delay using the sender's timestamps, and the adaptive delay comes
down to a fast steady sender and covers a jittery late one without ever reversing the motion."""
import math
import random
import time
import unittest

from harness import Daemon, axis_angle, qangle, wait_until

TAU = 0.05
Q0 = axis_angle([0, 0, 1], 0.0)
Q1 = axis_angle([1, 1, 0], 1.0)


def state_series(frames, name, shown=None):
    """(tick, t, shown-or-None-if-unchanged) per frame, tracking the last known orientation."""
    out = []
    for f in frames:
        if name in f.objects:
            shown = f.objects[name]
        out.append((f.tick, f.t, shown, name in f.objects))
    return out


class Follow(unittest.TestCase):
    def test_follow_decays_by_exp_minus_dt_over_tau_never_overshoots_and_settles(self):
        with Daemon("--tick-hz", "100", "--smoothing-ms", str(TAU * 1000),
                    "--keyframe-ms", "60000") as d, d.client() as c:
            self.assertEqual(c.subscribe(["f/*"])["op"], "subscribed")
            c.request({"op": "set", "name": "f/a", "q": Q0, "ack": True, "id": 1})
            first = c.frames(until=lambda f: "f/a" in f.objects, duration=2)
            # A new object starts at its first target: no swing from identity or elsewhere.
            self.assertLess(qangle(first[-1].objects["f/a"], Q0), 1e-9)
            c.request({"op": "set", "name": "f/a", "q": Q1, "ack": True, "id": 2})
            frames = first[-1:] + c.frames(duration=1.2)
            ticks = [f.tick for f in frames]
            self.assertEqual(ticks, list(range(ticks[0], ticks[0] + len(ticks))),
                             "frames lost on loopback")
            series = state_series(frames, "f/a")
            total = qangle(Q0, Q1)
            ratios = 0
            settled_at = None
            for (k0, t0, s0, _), (k1, t1, s1, sent1) in zip(series, series[1:]):
                a0, a1 = qangle(s0, Q1), qangle(s1, Q1)
                # on the geodesic from Q0 to Q1: never past the target, never off the arc
                self.assertAlmostEqual(qangle(Q0, s1) + a1, total, delta=1e-7)
                self.assertLessEqual(a1, a0 + 1e-9, "angle to target grew")
                if settled_at is None and a1 < 1e-9:
                    settled_at = k1
                    self.assertLess(a0 * math.exp(-(t1 - t0) / TAU), 1e-5,
                                    "snapped to the target before reaching --settle-rad")
                    continue
                if settled_at is not None:
                    self.assertFalse(sent1, "a settled object is still sent in deltas")
                    continue
                if a0 == total and a1 == total:
                    continue  # the set had not arrived yet
                if a1 > 1e-5:
                    expected = math.exp(-(t1 - t0) / TAU)
                    self.assertAlmostEqual(a1 / a0, expected, delta=1e-4,
                                           msg="tick %d: dt %.6f" % (k1, t1 - t0))
                    ratios += 1
            self.assertGreater(ratios, 20)
            self.assertIsNotNone(settled_at, "never settled")
            self.assertLess(qangle(series[-1][2], Q1), 1e-9)
            self.assertEqual(c.stats()["moving"], 0)

    def test_max_dps_caps_the_angular_speed(self):
        rate = 2.0  # rad/s
        with Daemon("--tick-hz", "100", "--smoothing-ms", "1", "--max-dps",
                    str(math.degrees(rate)), "--keyframe-ms", "60000") as d, d.client() as c:
            c.subscribe(["m"])
            c.request({"op": "set", "name": "m", "q": Q0, "ack": True, "id": 1})
            first = c.frames(until=lambda f: "m" in f.objects, duration=2)
            c.request({"op": "set", "name": "m", "q": Q1, "ack": True, "id": 2})
            frames = first[-1:] + c.frames(until=lambda f: qangle(f.objects.get("m", Q0), Q1)
                                           < 1e-9, duration=2)
            series = state_series(frames, "m")
            capped = 0
            for (_, t0, s0, _), (_, t1, s1, _) in zip(series, series[1:]):
                step = qangle(s0, s1)
                # frames carry t to the nanosecond: dt is known well within 2 us
                self.assertLessEqual(step, rate * (t1 - t0 + 2e-6))
                # capped wherever follow alone would step further than the cap (it steps all but
                # exp(-dt/tau) of what is left); the last step, from within the cap, is follow's
                if qangle(s0, Q1) > rate * (t1 - t0) * 1.001:
                    self.assertAlmostEqual(step, rate * (t1 - t0), delta=rate * 2e-6)
                    capped += 1
            self.assertGreater(capped, 30)  # 1 rad at 2 rad/s: about 50 ticks
            self.assertLess(qangle(series[-1][2], Q1), 1e-9)

    def test_snap_is_immediate(self):
        with Daemon("--tick-hz", "100") as d, d.client() as c:
            c.subscribe()
            c.request({"op": "set", "name": "s", "q": Q0, "ack": True, "id": 1})
            c.frames(until=lambda f: "s" in f.objects, duration=2)
            c.request({"op": "set", "name": "s", "q": Q1, "mode": "snap", "ack": True, "id": 2})
            f = c.frames(until=lambda f: "s" in f.objects, duration=2)[-1]
            self.assertLess(qangle(f.objects["s"], Q1), 1e-9)

    def test_teleport_jumps_in_follow_mode(self):
        with Daemon("--tick-hz", "100", "--smoothing-ms", "1000") as d, d.client() as c:
            c.subscribe()
            c.request({"op": "set", "name": "tp", "q": Q0, "ack": True, "id": 1})
            c.frames(until=lambda f: "tp" in f.objects, duration=2)
            c.request({"op": "set", "name": "tp", "q": Q1, "teleport": True, "ack": True,
                       "id": 2})
            f = c.frames(until=lambda f: "tp" in f.objects, duration=2)[-1]
            self.assertLess(qangle(f.objects["tp"], Q1), 1e-9)
            g = c.handshake({"op": "get", "name": "tp", "id": 3})
            self.assertLess(qangle(g["q"], Q1), 1e-9)


class Interp(unittest.TestCase):
    def test_interp_with_sender_timestamps_gives_the_slerped_orientation_at_now_minus_delay(self):
        w = 2.0  # rad/s about z
        delay = 0.1
        with Daemon("--tick-hz", "200", "--mode", "interp", "--interp-delay-ms",
                    str(delay * 1000), "--keyframe-ms", "60000") as d, d.client() as c:
            c.subscribe(["i/*"])
            c.frames(n=1)
            base = time.monotonic()
            # Bound the daemon's clock against the sender's (here time.monotonic() - base):
            # offset = daemon - sender lies in [pong.t - received, pong.t - sent].
            s1 = time.monotonic() - base
            pong = c.request({"op": "ping", "id": "p"})["t"]
            s2 = time.monotonic() - base
            # + the one-way latency of the least delayed sample, 10 ms at most even on a loaded
            # machine (2 cores shared by the whole test suite)
            off_lo, off_hi = pong - s2, pong - s1 + 0.010
            # The sender: a constant-rate spin, one sample every 50 ms stamped with its clock,
            # sent in real time (the daemon maps each t to t + min(arrival - t)).
            frames = []
            ts = []
            for k in range(8):
                t = time.monotonic() - base
                ts.append(t)
                c.send({"op": "set", "name": "i/a", "t": t, "mode": "interp",
                        "q": axis_angle([0, 0, 1], w * t)})
                frames += c.frames(duration=max(0.0, base + t + 0.05 - time.monotonic()))
            frames += c.frames(duration=0.2)
            checked = held = 0
            for f in frames:
                if "i/a" not in f.objects:
                    continue
                got = qangle([1, 0, 0, 0], f.objects["i/a"])
                if got > math.pi / 2:
                    got = 2 * math.pi - got  # never: the spin stays under 1 rad
                newest = max([t for t in ts if t + off_lo <= f.t] or [ts[0]])
                lo = w * min(max(f.t - delay - off_hi, ts[0]), newest)
                hi = w * min(max(f.t - delay - off_lo, ts[0]), ts[-1])
                self.assertGreaterEqual(got, lo - 1e-6, "frame at %.4f" % f.t)
                self.assertLessEqual(got, hi + 1e-6, "frame at %.4f" % f.t)
                if w * ts[0] + 1e-6 < got < w * ts[-1] - 1e-6:
                    checked += 1
                if abs(got - w * ts[-1]) < 1e-9:
                    held += 1
            self.assertGreater(checked, 20, "too few frames between the samples")
            self.assertGreater(held, 0, "never reached (and held) the newest sample")

    def _run_auto(self, name, plan):
        """Sends plan [(send_at, sample_time)] of a 90 deg/s spin about z, with t, to a daemon in
        interp auto, subscribed; returns (the object's get reply at the end, its angles in the
        frames after the first second). The frames wait in the socket's buffer meanwhile."""
        speed = math.radians(90)
        with Daemon("--mode", "interp", "--interp-delay-ms", "auto", "--rate-limit", "0",
                    "--keyframe-ms", "60000") as d, d.client() as c:
            c.subscribe([name])
            c.frames(n=1)
            start = time.monotonic()
            for due, s in plan:
                left = start + due - time.monotonic()
                if left > 0:
                    time.sleep(left)
                c.send({"op": "set", "name": name, "t": s, "q": axis_angle([0, 0, 1], speed * s)})
            frames = c.frames(duration=0.3)
            g = c.handshake({"op": "get", "name": name, "id": "g"})
        angles = [2 * math.atan2(f.objects[name][3], f.objects[name][0])
                  for f in frames if name in f.objects and f.t > frames[0].t + 1.0]
        return g, angles

    def assert_never_backwards(self, angles):
        self.assertGreater(len(angles), 30)
        # differences taken about the circle: q and -q, and 2 pi apart, are one orientation
        back = [(a, b) for a, b in zip(angles, angles[1:])
                if math.remainder(b - a, 2 * math.pi) < -1e-9]
        self.assertEqual(back, [], "the shown motion reversed")

    def test_auto_comes_down_to_a_fast_steady_sender_without_reversing(self):
        """A 200 Hz robot on loopback: auto starts at 100 ms and comes down toward interval +
        margin (7 ms; 25 ms allows for a loaded machine's send jitter) within 2.5 s, the shown
        angle only ever moving forward meanwhile."""
        plan = [(k * 0.005, k * 0.005) for k in range(500)]
        g, angles = self._run_auto("lan", plan)
        self.assertEqual(g["delay"], "auto")
        self.assertAlmostEqual(g["interval_ms"], 5.0, delta=1.0)
        self.assertLess(g["delay_ms"], 25)
        self.assertGreater(g["delay_ms"], 5)
        self.assert_never_backwards(angles)

    def test_auto_covers_a_jittery_late_sender_without_reversing(self):
        """30 Hz samples with +-8 ms of jitter, each sent 0-20 ms late (seeded): the delay settles
        above one interval plus the lateness it saw and well under the fixed 100 ms, and the
        shown angle only ever moves forward."""
        rng = random.Random(30)
        samples = [k / 30 + rng.uniform(-0.008, 0.008) for k in range(1, 90)]
        plan = sorted((s + rng.uniform(0, 0.020), s) for s in samples)
        g, angles = self._run_auto("wan", plan)
        self.assertEqual(g["delay"], "auto")
        self.assertAlmostEqual(g["interval_ms"], 33.3, delta=4)
        self.assertGreater(g["delay_ms"], 40)
        self.assertLess(g["delay_ms"], 95)
        self.assert_never_backwards(angles)

    def test_reordered_samples_ahead_of_the_render_time_are_all_used(self):
        """120 samples at 60 Hz, each delayed by 0-60 ms (seeded), so many overtake each other:
        with interp's 100 ms delay every one is still ahead of the render time when it comes,
        and none may be refused as stale although seq runs backwards for the overtaken."""
        rng = random.Random(18)
        with Daemon("--mode", "interp", "--rate-limit", "0") as d, d.client() as c:
            start = time.monotonic()
            plan = sorted((k / 60 + rng.uniform(0, 0.060), k) for k in range(120))
            for due, k in plan:
                left = start + due - time.monotonic()
                if left > 0:
                    time.sleep(left)
                c.send({"op": "set", "name": "late/a", "q": axis_angle([0, 0, 1], k / 60 * 1.5),
                        "seq": k + 1, "t": k / 60})
            inversions = sum(1 for (_, a), (_, b) in zip(plan, plan[1:]) if b < a)
            self.assertGreater(inversions, 20)
            st = wait_until(lambda: (lambda s: s if s["updates"]["set"] == 120 else None)(
                c.stats()), timeout=5)
            self.assertIsNotNone(st, c.stats())
            self.assertEqual(st["stale"], 0)
            self.assertEqual(st["interp_dropped"], 0)
            self.assertGreaterEqual(st["late_samples"], inversions // 2)

    def test_a_dropped_interp_sample_is_counted_answered_stale_and_not_applied(self):
        with Daemon("--mode", "interp") as d, d.client() as c:
            q0, qa, q1 = (axis_angle([0, 0, 1], a) for a in (0.25, 0.5, 1.0))
            # t = 10 fixes the source's offset (arrival - 10); a t before it maps to exactly
            # t + offset, below the arrival time (a later t could be clamped to its arrival)
            r = c.request({"op": "set", "name": "dup", "t": 10.0, "q": q0, "ack": True, "id": 1})
            self.assertEqual(r, {"op": "ack", "id": 1})
            r = c.request({"op": "set", "name": "dup", "t": 9.5, "q": qa, "ack": True, "id": 9})
            self.assertEqual(r, {"op": "ack", "id": 9})
            before = c.stats()
            # the same sender time again: the ring holds a sample at that time and drops it
            r = c.request({"op": "set", "name": "dup", "t": 9.5, "q": q1, "ack": True, "id": 2})
            self.assertEqual((r["op"], r.get("code"), r["id"]), ("error", "stale", 2), r)
            c.send({"op": "set", "name": "dup", "t": 9.5, "q": q1})  # without ack: no reply
            after = c.stats()
            self.assertEqual(after["interp_dropped"] - before["interp_dropped"], 2)
            self.assertEqual(after["rejected"]["stale"] - before["rejected"]["stale"], 2)
            self.assertEqual(after["stale"], before["stale"])  # seq staleness is its own count
            self.assertEqual(after["updates"]["set"], before["updates"]["set"])
            g = c.handshake({"op": "get", "name": "dup", "id": 3})
            self.assertEqual(g["updates"], 2)
            self.assertLess(qangle(g["target"], q0), 1e-9)  # the newest sample, t = 10
            self.assertIsNone(c.recv(timeout=0.1), "the un-acked drop got a reply")

    def test_a_dropped_interp_sample_does_not_use_up_its_seq(self):
        # handle.c records a seq only once its update is applied; a dropped sample (or one that
        # fails for memory) leaves the seq free for the corrected update
        with Daemon("--mode", "interp") as d, d.client() as c:
            q0, q1 = axis_angle([0, 0, 1], 0.25), axis_angle([0, 0, 1], 1.0)
            m = {"op": "set", "name": "sq", "q": q0, "ack": True}
            self.assertEqual(c.request(dict(m, t=10.0, seq=1, id=1))["op"], "ack")
            self.assertEqual(c.request(dict(m, t=9.5, seq=2, id=2))["op"], "ack")
            r = c.request(dict(m, t=9.5, seq=3, id=3))  # a held time: dropped
            self.assertEqual((r["op"], r.get("code")), ("error", "stale"), r)
            r = c.request(dict(m, t=9.75, seq=3, q=q1, id=4))  # seq 3 is still unused
            self.assertEqual(r, {"op": "ack", "id": 4, "seq": 3})
            r = c.request(dict(m, t=9.8, seq=3, id=5))  # and now it is used
            self.assertEqual((r["op"], r.get("code")), ("error", "stale"), r)
            self.assertEqual(c.stats()["stale"], 1)
            self.assertEqual(c.handshake({"op": "get", "name": "sq", "id": 6})["updates"], 3)


if __name__ == "__main__":
    unittest.main()
