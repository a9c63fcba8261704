"""Subscriptions: the cookie handshake, bad cookies, filters, hz, expiry, renewal,
unsubscribe, frame sizes, keyframes repairing a lost delta, and 100 subscribers at once."""
import signal
import time
import unittest

import harness
from harness import Daemon, axis_angle, qangle


def spin(c, name, k, mode="snap"):
    c.send({"op": "set", "name": name, "q": axis_angle([0, 0, 1], 0.01 * k), "mode": mode})


class Handshake(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = Daemon("--tick-hz", "100")

    @classmethod
    def tearDownClass(cls):
        cls.d.stop()

    def test_subscribe_gets_a_challenge_then_subscribed_with_the_cookie_then_a_full_frame(self):
        with self.d.client() as c:
            r = c.request(harness.pad({"op": "subscribe", "id": "s1"}))
            self.assertEqual(r["op"], "challenge")
            self.assertEqual(r["id"], "s1")
            self.assertRegex(r["cookie"], "^[0-9a-f]{32}$")
            self.assertEqual(c.frames(timeout=0.1), [], "frames before the handshake")
            r2 = c.request(harness.pad({"op": "subscribe", "id": "s2", "cookie": r["cookie"]}))
            self.assertEqual(r2["op"], "subscribed")
            self.assertEqual((r2["id"], r2["every"], r2["hz"]), ("s2", 1, 100))
            self.assertAlmostEqual(r2["expires"], 10)
            f = c.frames(n=2)
            self.assertTrue(f[0].full)
            self.assertEqual(f[1].tick, f[0].tick + 1)

    def test_a_bad_cookie_is_refused(self):
        with self.d.client() as c, self.d.client() as other:
            for bad in ("00" * 16, "zz", other.cookie()):
                r = c.request(harness.pad({"op": "subscribe", "id": 1, "cookie": bad}))
                self.assertEqual((r["op"], r["code"]), ("error", "bad_cookie"), bad)
            self.assertEqual(c.frames(timeout=0.1), [])

    def test_a_tiny_subscribe_gets_nothing_rather_than_break_the_3x_rule(self):
        with self.d.client() as c:
            n = c.send({"op": "subscribe"})
            self.assertIsNone(c.recv(0.1))
            self.assertLess(n * 3, 62)


class Streams(unittest.TestCase):
    def test_filters_select_objects_and_removed_names(self):
        with Daemon("--tick-hz", "100", "--mode", "snap") as d, d.client() as c:
            for n in ("arm/a", "arm/b", "leg/a"):
                c.request({"op": "set", "name": n, "q": [1, 0, 0, 0], "ack": True, "id": n})
            self.assertEqual(c.subscribe(["arm/*", "nothing-?"])["op"], "subscribed")
            full = c.frames(n=1)[0]
            self.assertTrue(full.full)
            self.assertEqual(sorted(full.objects), ["arm/a", "arm/b"])
            for n in ("arm/b", "leg/a"):
                c.request({"op": "set", "name": n, "q": [0, 1, 0, 0], "ack": True, "id": n})
            f = c.frames(until=lambda f: "arm/b" in f.objects and not f.full, duration=2)[-1]
            self.assertNotIn("leg/a", f.objects)
            c.request({"op": "delete", "name": "leg/a", "id": 1})
            c.request({"op": "delete", "name": "arm/a", "id": 2})
            frames = c.frames(until=lambda f: "arm/a" in f.removed, duration=2)
            self.assertIn("arm/a", frames[-1].removed)
            self.assertFalse(any("leg/a" in f.removed for f in frames))

    def test_groups_framing_in_the_same_tick_each_get_their_own_frame(self):
        with Daemon("--tick-hz", "100", "--mode", "snap") as d, d.client() as a, \
                d.client() as b:
            for n in ("a/1", "b/1", "b/2"):
                a.request({"op": "set", "name": n, "q": [1, 0, 0, 0], "ack": True, "id": n})
            a.subscribe(["a/*"])
            b.subscribe(["b/*"])
            for k in range(5):
                spin(a, "a/1", k)
                spin(a, "b/1", k)
                fa = a.frames(n=3)
                fb = b.frames(n=3)
                for f in fa:
                    self.assertTrue(set(f.objects) <= {"a/1"}, f.objects)
                for f in fb:
                    self.assertTrue(set(f.objects) <= {"b/1", "b/2"}, f.objects)
            self.assertEqual(sorted(fb[0].objects if fb[0].full else ["b/1", "b/2"]),
                             ["b/1", "b/2"])
            self.assertEqual(a.stats()["groups"], 2)

    def test_a_new_member_gets_a_full_frame_while_the_others_keep_deltas(self):
        with Daemon("--tick-hz", "100", "--mode", "snap", "--keyframe-ms", "60000") as d, \
                d.client() as old, d.client() as new:
            old.request({"op": "set", "name": "g/a", "q": [1, 0, 0, 0], "ack": True, "id": 1})
            old.subscribe(["g/*"])
            self.assertTrue(old.frames(n=1)[0].full)
            old.frames(n=3)
            new.subscribe(["g/*"])
            first = new.frames(n=1)[0]
            self.assertTrue(first.full)
            self.assertEqual(list(first.objects), ["g/a"])
            later = old.frames(duration=0.2)
            self.assertTrue(later)
            self.assertFalse(any(f.full for f in later), "a join forced keyframes on everyone")
            self.assertEqual(old.stats()["groups"], 1)

    def test_hz_sends_a_frame_every_ceil_tick_hz_over_hz_ticks(self):
        with Daemon("--tick-hz", "100") as d, d.client() as c:
            r = c.subscribe(hz=30)
            self.assertEqual((r["every"], r["hz"]), (4, 25))
            ticks = [f.tick for f in c.frames(n=6)]
            self.assertEqual([b - a for a, b in zip(ticks, ticks[1:])], [4] * 5)

    def test_a_subscription_expires_unless_renewed(self):
        timeout = 0.4
        with Daemon("--tick-hz", "100", "--sub-timeout", str(timeout)) as d, d.client() as c, \
                d.client() as renewing:
            t0 = c.request({"op": "ping", "id": 0})["t"]  # daemon clock before subscribing
            c.subscribe()
            renewing.subscribe()
            t1 = renewing.request({"op": "ping", "id": 1})["t"]  # ... and after
            # renew one every ~0.1 s for 1 s of daemon time; the other lapses after 0.4 s
            last = None
            while last is None or last < t1 + 1.0:
                renewing.subscribe()
                fs = renewing.frames(duration=0.1)
                self.assertTrue(fs, "the renewed subscription stopped")
                last = fs[-1].t
            got = c.frames(timeout=0.0)
            self.assertTrue(got)
            # frames up to the expiry, computed on the daemon's clock, then none
            self.assertLess(got[-1].t, t1 + timeout + 0.02)
            self.assertGreater(got[-1].t, t0 + timeout - 0.05)
            st = renewing.stats()
            self.assertEqual((st["subscribers"], st["sub_expired"]), (1, 1))

    def test_unsubscribe_acks_and_stops_the_frames(self):
        with Daemon("--tick-hz", "100") as d, d.client() as c:
            c.subscribe()
            self.assertTrue(c.frames(n=2))
            r = c.unsubscribe()
            self.assertEqual(r["op"], "ack")
            c.drain()
            self.assertEqual(c.frames(timeout=0.15), [])
            self.assertEqual(c.stats()["subscribers"], 0)

    def test_every_frame_fits_the_payload_size_and_parts_rebuild_the_frame(self):
        with Daemon("--tick-hz", "100", "--payload-size", "1024", "--mode", "snap") as d, \
                d.client() as c:
            names = ["payload/object-with-a-long-name-%04d" % i for i in range(200)]
            for i, n in enumerate(names):
                spin(c, n, i)
            harness.wait_until(lambda: c.stats()["objects"] == 200)
            c.subscribe()
            full = c.frames(n=1)[0]
            self.assertGreater(full.parts, 10)
            self.assertEqual(sorted(full.objects), names)
            for i, n in enumerate(names):
                self.assertLess(qangle(full.objects[n], axis_angle([0, 0, 1], 0.01 * i)), 1e-8)
            for k in range(3):
                for i, n in enumerate(names):
                    spin(c, n, i + 1000 + k)
                frames = c.frames(n=3)
                for f in [full] + frames:
                    self.assertTrue(all(len(dg) <= 1024 for dg in f.datagrams))

    def test_a_full_frame_repairs_a_dropped_delta(self):
        with Daemon("--tick-hz", "100", "--keyframe-ms", "200", "--mode", "snap") as d, \
                d.client() as c:
            c.subscribe()
            spin(c, "r", 1)
            mirror = {}

            def apply(f):
                if f.full:
                    mirror.clear()
                mirror.update(f.objects)
                for n in f.removed:
                    mirror.pop(n, None)

            for f in c.frames(until=lambda f: "r" in f.objects, duration=2):
                apply(f)
            spin(c, "r", 2)
            # this client "loses" the delta that carries the change
            lost = c.frames(until=lambda f: "r" in f.objects, duration=2)
            for f in lost[:-1]:
                apply(f)
            self.assertGreater(qangle(mirror["r"], axis_angle([0, 0, 1], 0.02)), 1e-3)
            later = c.frames(until=lambda f: f.full, duration=1)
            for f in later:
                apply(f)
            self.assertTrue(later[-1].full)
            self.assertLess(qangle(mirror["r"], axis_angle([0, 0, 1], 0.02)), 1e-9)

    def test_max_subscribers_refuses_one_more(self):
        with Daemon("--max-subscribers", "2") as d, d.client() as a, d.client() as b, \
                d.client() as c:
            self.assertEqual(a.subscribe()["op"], "subscribed")
            self.assertEqual(b.subscribe()["op"], "subscribed")
            r = c.subscribe()
            self.assertEqual((r["op"], r["code"]), ("error", "too_many_subscribers"))
            self.assertEqual(a.subscribe()["op"], "subscribed", "renewal at the limit")


class Ticks(unittest.TestCase):
    def test_a_stalled_tick_counts_an_overrun_and_is_not_caught_up_with_a_burst(self):
        hz = 100
        with Daemon("--tick-hz", str(hz)) as d, d.client() as c:
            c.subscribe()
            before = c.frames(n=5)
            overruns = c.stats()["overruns"]
            d.proc.send_signal(signal.SIGSTOP)  # the loop misses about 10 ticks
            time.sleep(0.1)
            d.proc.send_signal(signal.SIGCONT)
            after = c.frames(n=20)
            ts = [f.t for f in before + after]
            gaps = [b - a for a, b in zip(ts, ts[1:])]
            self.assertGreater(max(gaps), 0.08, "the stall is not visible")
            # after the stall the ticks keep their period: no two in quick succession
            self.assertGreater(min(gaps), 0.5 / hz, gaps)
            ticks = [f.tick for f in before + after]
            self.assertEqual(ticks, list(range(ticks[0], ticks[0] + len(ticks))))
            self.assertGreater(c.stats()["overruns"], overruns)


class FanOut(unittest.TestCase):
    def test_100_subscribers_all_receive_every_frame(self):
        with Daemon("--tick-hz", "100", "--mode", "snap") as d, d.client() as sender:
            subs = [d.client() for _ in range(100)]
            try:
                for s in subs:
                    self.assertEqual(s.subscribe()["op"], "subscribed")
                st = sender.stats()
                self.assertEqual((st["subscribers"], st["groups"]), (100, 1))
                for s in subs:
                    s.drain()
                for k in range(20):  # a change in about every other frame
                    spin(sender, "fan", k)
                    t = sender.stats()["ticks"]
                    harness.wait_until(lambda: sender.stats()["ticks"] > t, 1)
                got = []
                for s in subs:
                    frames = s.frames(timeout=0.0)
                    got.append(frames)
                first = max(f[0].tick for f in got)
                last = min(f[-1].tick for f in got)
                self.assertGreater(last - first, 10)
                ref = {f.tick: f.datagrams for f in got[0]}
                for frames in got:
                    ticks = [f.tick for f in frames if first <= f.tick <= last]
                    self.assertEqual(ticks, list(range(first, last + 1)))
                    for f in frames:
                        # after everyone's own first (full) frame, one shared buffer per tick
                        if f.tick in ref and f.tick > first:
                            self.assertEqual(f.datagrams, ref[f.tick])
                self.assertEqual(sender.stats()["send_drops"], 0)
            finally:
                for s in subs:
                    s.close()


if __name__ == "__main__":
    unittest.main()
