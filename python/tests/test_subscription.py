"""orient.Subscription against the real orientd: world and local frames, removals, velocities,
renewal under a short --sub-timeout, an expired cookie, a lapsed subscription, a daemon
restarted on the same port, and multi-part frames through a relay that loses and reorders
datagrams."""
import math
import time
import unittest

import support
import orient

S = math.sqrt(0.5)


def qclose(a, b, eps=1e-6):
    """The same rotation (q or -q), each component within eps."""
    return min(max(abs(x - y) for x, y in zip(a, b)),
               max(abs(x + y) for x, y in zip(a, b))) <= eps


class Streams(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = support.Daemon("--keyframe-ms", "200", "--tick-hz", "100", "--smoothing-ms", "30")
        cls.c = support.client(cls.d)

    @classmethod
    def tearDownClass(cls):
        cls.c.close()
        cls.d.stop()

    def subscribe(self, *globs, **kw):
        sub = self.c.subscribe(*globs, **kw)
        self.addCleanup(sub.close)
        return sub

    def test_world_frames_compose_the_tree_and_carry_removals(self):
        changes = []
        sub = self.subscribe("w/*", on_change=lambda n, p: changes.append((n, p)))
        self.assertEqual((sub.expires, sub.every), (10, 1))
        c = self.c
        c.set("w/arm", q=(S, 0, 0, S), p=(0, 0, 1), teleport=True, ack=True)
        c.set("w/hand", p=(1, 0, 0), parent="w/arm", teleport=True, ack=True)
        c.set("x/other", q=(1, 0, 0, 0), ack=True)
        self.assertTrue(sub.wait_until(lambda s: len(s.world) == 2, 2), sub.world)
        hand = sub.world["w/hand"]
        self.assertEqual(hand.parent, "w/arm")
        self.assertEqual([round(v, 9) for v in hand.p], [0, 1, 1])
        self.assertTrue(qclose(hand.q, (S, 0, 0, S)))
        self.assertNotIn("x/other", sub.world)
        c.delete("w/hand")
        removed = []
        for f in sub.frames(duration=2):
            removed += f.removed
            if "w/hand" in removed:
                break
        self.assertEqual(removed, ["w/hand"])
        self.assertEqual(sorted(sub.world), ["w/arm"])
        self.assertEqual(changes[-1], ("w/hand", None))

    def test_local_frames_give_local_poses_with_their_parents(self):
        sub = self.subscribe("l/*", space="local")
        self.c.set("l/arm", q=(S, 0, 0, S), p=(0, 0, 1), teleport=True, ack=True)
        self.c.set("l/hand", p=(1, 0, 0), parent="l/arm", teleport=True, ack=True)
        self.assertTrue(sub.wait_until(lambda s: len(s.world) == 2, 2))
        self.assertEqual(sub.world["l/hand"].p, (1, 0, 0))
        self.assertEqual(sub.world["l/hand"].parent, "l/arm")
        self.assertIsNone(sub.world["l/arm"].parent)

    def test_keyframes_come_and_deltas_between_them(self):
        sub = self.subscribe("k/*", hz=50)
        self.assertEqual((sub.hz, sub.every), (50, 2))
        fs = list(sub.frames(duration=0.5))
        self.assertTrue(fs[0].full)
        self.assertGreaterEqual(sum(f.full for f in fs), 2)
        self.assertGreater(sum(not f.full for f in fs), sum(f.full for f in fs))
        self.assertTrue(all(b.tick - a.tick == 2 for a, b in zip(fs, fs[1:])))
        self.assertEqual(sub.frames_lost, 0)

    def test_velocities_while_moving_and_zero_once_settled(self):
        self.c.set("v/spin", q=(1, 0, 0, 0), teleport=True, ack=True)
        sub = self.subscribe("v/*", velocity=True)
        self.assertTrue(sub.wait_until(lambda s: "v/spin" in s.world, 2))
        self.c.set("v/spin", axis=(0, 0, 1), angle=120, deg=True)   # follow: it turns
        self.assertTrue(sub.wait_until(lambda s: s.world["v/spin"].omega[2] > 0.1, 2))
        self.assertEqual(sub.world["v/spin"].omega[:2], (0, 0))
        self.assertTrue(sub.wait_until(lambda s: s.world["v/spin"].omega == (0, 0, 0), 5))

    def test_close_unsubscribes(self):
        before = self.c.stats()["subscribers"]
        sub = self.c.subscribe("z/*")
        self.assertEqual(self.c.stats()["subscribers"], before + 1)
        sub.close()
        sub.close()
        self.assertEqual(self.c.stats()["subscribers"], before)
        self.assertIsNone(sub.poll(0))
        self.assertEqual(list(sub), [])

    def test_iteration_hands_out_frames_in_tick_order(self):
        sub = self.subscribe("i/*")
        ticks = []
        for f in sub:
            ticks.append(f.tick)
            if len(ticks) == 5:
                break
        self.assertEqual(ticks, sorted(ticks))
        self.assertEqual(len(set(ticks)), 5)


class Renewal(unittest.TestCase):
    def setUp(self):
        self.d = support.Daemon("--sub-timeout", "0.6", "--keyframe-ms", "200")
        self.addCleanup(self.d.stop)
        self.c = support.client(self.d)
        self.addCleanup(self.c.close)

    def test_a_short_lifetime_is_renewed_at_half_and_the_stream_goes_on(self):
        sub = self.c.subscribe()
        self.addCleanup(sub.close)
        self.assertEqual(sub.expires, 0.6)
        fs = list(sub.frames(duration=1.3))       # more than twice its lifetime
        s = self.c.stats()
        self.assertEqual(s["sub_expired"], 0)
        self.assertEqual(s["subscribers"], 1)
        self.assertTrue(3 <= sub.renewals <= 5, sub.renewals)
        self.assertEqual(sub.frames_lost, 0)
        self.assertGreater(fs[-1].tick - fs[0].tick, 60)

    def test_an_expired_cookie_gets_a_fresh_challenge_without_a_gap(self):
        sub = self.c.subscribe()
        self.addCleanup(sub.close)
        other = support.client(self.d)
        other.stats()
        sub._conn.cookie = other._conn.cookie     # valid, but another address's: bad_cookie
        other.close()
        n = sub.renewals
        list(sub.frames(duration=0.7))
        self.assertGreater(sub.renewals, n + 1)
        s = self.c.stats()
        self.assertGreaterEqual(s["rejected"]["bad_cookie"], 1)
        self.assertEqual(s["sub_expired"], 0)
        self.assertEqual(sub.frames_lost, 0)
        self.assertEqual(sub.restarts, 0)

    def test_a_subscription_left_unread_lapses_and_the_next_read_renews_it(self):
        sub = self.c.subscribe()
        self.addCleanup(sub.close)
        sub.poll(1)
        self.assertTrue(support.wait_until(lambda: self.c.stats()["sub_expired"] == 1, 3))
        self.assertEqual(self.c.stats()["subscribers"], 0)
        t0 = time.monotonic()
        while sub.poll(0):      # what was queued before it lapsed
            pass
        self.c.set("lapse/a", q=(1, 0, 0, 0), ack=True)
        self.assertTrue(sub.wait_until(lambda s: "lapse/a" in s.world, 3))
        self.assertLess(time.monotonic() - t0, 2)
        self.assertEqual(self.c.stats()["subscribers"], 1)


class Restart(unittest.TestCase):
    def test_a_daemon_restarted_on_the_same_port_is_followed_without_help(self):
        # The new daemon's first keyframe counts as a restart only with a tick below the old
        # one's newest: the old one ticks at 1000 Hz, so that however long the new one (60 Hz)
        # takes to start and answer on a loaded machine, it cannot catch up within the test.
        d1 = support.Daemon("--keyframe-ms", "200", "--tick-hz", "1000")
        self.addCleanup(d1.stop)            # stopped below; a failure before must not leak it
        port = d1.port
        c = support.client(d1)
        self.addCleanup(c.close)
        c.set("old/a", q=(1, 0, 0, 0), ack=True)
        c.set("both/b", q=(1, 0, 0, 0), ack=True)
        sub = c.subscribe()
        self.addCleanup(sub.close)
        self.assertTrue(sub.wait_until(lambda s: len(s.world) == 2, 2))
        list(sub.frames(duration=0.5))      # let its ticks grow past the new daemon's
        d1.stop()
        sub.poll(0.3)                       # reading while nobody listens is no error
        d2 = support.Daemon("--port", port, "--keyframe-ms", "200")
        self.addCleanup(d2.stop)
        c.set("both/b", q=(0, 1, 0, 0), ack=True)    # bad_cookie, then a fresh challenge
        c.set("new/c", q=(0, 0, 1, 0))
        self.assertTrue(support.wait_until(lambda: c.delete_if_exists("nothing") is False, 2))
        self.assertTrue(sub.wait_until(lambda s: sorted(s.world) == ["both/b", "new/c"], 5),
                        sub.world)
        self.assertEqual(sub.world["both/b"].q, (0, 1, 0, 0))
        self.assertEqual(sub.restarts, 1)
        self.assertEqual(d2.client().stats()["subscribers"], 1)


class LossyPath(unittest.TestCase):
    """Multi-part frames of the real daemon through a relay: 24 moving objects with long
    names in 1024-byte datagrams make frames of several parts."""

    N = 24

    def setUp(self):
        self.d = support.Daemon("--payload-size", "1024", "--keyframe-ms", "300",
                                "--smoothing-ms", "30")
        self.addCleanup(self.d.stop)
        self.c = support.client(self.d)
        self.addCleanup(self.c.close)
        self.names = ["lossy/%s/%02d" % ("n" * 50, i) for i in range(self.N)]

    def move_all(self, angle):
        with self.c.batch() as b:
            for i, n in enumerate(self.names):
                b.set(n, axis=(0, 0, 1), angle=angle + i, deg=True, p=(i, 2.5, -1.25))

    def settled_truth(self):
        return {n: self.c.get(n).world_q for n in self.names}

    def subscribe_through(self, down):
        relay = support.Relay(self.d.addr, down=down)
        self.addCleanup(relay.close)
        c = orient.Client("127.0.0.1", relay.port, timeout=0.5)
        self.addCleanup(c.close)
        sub = c.subscribe("lossy/*")
        self.addCleanup(sub.close)
        return relay, sub

    def converges(self, sub, timeout=5.0):
        def same(s):
            truth = self.settled_truth()
            return len(s.world) == self.N and all(qclose(s.world[n].q, truth[n], 1e-9)
                                                  for n in self.names)
        return sub.wait_until(same, timeout)

    def test_a_lost_part_of_a_delta_is_counted_and_the_world_still_converges(self):
        self.move_all(0)
        state = {"dropped": None}

        def down(msg, raw):
            # the second part of the first multi-part delta after the move below
            if (state["dropped"] is None and msg and msg.get("op") == "state"
                    and not msg["full"] and msg["part"][1] > 2 and msg["part"][0] == 1):
                state["dropped"] = msg["tick"]
                return []
            return [raw]

        relay, sub = self.subscribe_through(down)
        self.assertTrue(sub.wait_until(lambda s: len(s.world) == self.N, 3))
        self.move_all(90)
        frames = {}
        for f in sub.frames(duration=0.5):
            frames[f.tick] = f
        self.assertIsNotNone(state["dropped"])
        lost = frames[state["dropped"]]
        self.assertFalse(lost.complete)
        self.assertEqual(lost.missing, 1)
        self.assertEqual(sub.parts_lost, 1)
        self.assertTrue(self.converges(sub))

    def test_parts_reordered_on_the_way_still_assemble(self):
        self.move_all(0)
        held = []

        def down(msg, raw):
            # every first part of a frame of several parts is held back behind the next
            if msg and msg.get("op") == "state" and msg["part"][1] > 1 and msg["part"][0] == 0:
                held.append(raw)
                return []
            out = [raw] + held
            del held[:]
            return out

        relay, sub = self.subscribe_through(down)
        self.move_all(45)
        fs = list(sub.frames(duration=0.5))
        multi = [f for f in fs if f.parts > 2]
        self.assertGreater(len(multi), 3)
        self.assertTrue(all(f.complete for f in multi))
        self.assertEqual(sub.parts_lost, 0)
        self.assertTrue(self.converges(sub))


class Refusals(unittest.TestCase):
    def test_too_many_subscribers_is_an_error(self):
        with support.Daemon("--max-subscribers", "1") as d:
            with support.client(d) as c:
                first = c.subscribe()
                with self.assertRaises(orient.Error) as cm:
                    c.subscribe()
                self.assertEqual(cm.exception.code, "too_many_subscribers")
                first.close()
                c.subscribe().close()


if __name__ == "__main__":
    unittest.main()
