"""Subscription against a scripted fake daemon (support.FakeDaemon), which sends exactly the
frames each test writes, in its order: parts out of order, lost parts, keyframes in the middle
of a stream, late and duplicated datagrams, a restart whose ticks start over, and expiries
that must neither flood the daemon with renewals nor let the subscription lapse."""
import time
import unittest

import support
import orient
from support import frame

ID = (1.0, 0.0, 0.0, 0.0)
X = (0.0, 1.0, 0.0, 0.0)
Y = (0.0, 0.0, 1.0, 0.0)
Z = (0.0, 0.0, 0.0, 1.0)


class FakeTest(unittest.TestCase):
    EXPIRES = 10
    EVERY = 6

    def setUp(self):
        self.fake = support.FakeDaemon(expires=self.EXPIRES, every=self.EVERY)
        self.addCleanup(self.fake.close)
        self.c = orient.Client(self.fake.host, self.fake.port, timeout=0.3)
        self.addCleanup(self.c.close)
        self.changes = []
        self.sub = self.c.subscribe(on_change=lambda n, p: self.changes.append(
            (n, None if p is None else p.q)))

    def push(self, *frames):
        self.fake.push(*frames)

    def next_frames(self, n, timeout=2.0):
        out = []
        end = time.monotonic() + timeout
        while len(out) < n and time.monotonic() < end:
            f = self.sub.poll(end - time.monotonic())
            if f is not None:
                out.append(f)
        self.assertEqual(len(out), n, out)
        return out

    def qs(self):
        return {n: p.q for n, p in self.sub.world.items()}


class Parts(FakeTest):
    def test_parts_in_any_order_make_one_frame(self):
        self.push(frame(6, [("a", X)], full=True, part=(2, 3)),
                  frame(6, [("b", Y)], full=True, part=(0, 3)),
                  frame(6, [("c", Z)], ["gone"], full=True, part=(1, 3)))
        f, = self.next_frames(1)
        self.assertTrue(f.complete and f.full)
        self.assertEqual((f.tick, f.parts, f.missing), (6, 3, 0))
        self.assertEqual(sorted(f.objects), ["a", "b", "c"])
        self.assertEqual(self.qs(), {"a": X, "b": Y, "c": Z})
        self.assertEqual(self.sub.parts_lost, 0)

    def test_a_lost_part_leaves_the_previous_state_of_its_objects_and_is_counted(self):
        self.push(frame(6, [("a", ID), ("b", ID)], full=True))
        self.push(frame(12, [("a", X)], part=(0, 2)),        # part 1 (b) lost
                  frame(18, [("a", Y)], part=(0, 2)), frame(18, [("b", Z)], part=(1, 2)))
        f6, f12, f18 = self.next_frames(3)
        self.assertFalse(f12.complete)
        self.assertEqual(f12.missing, 1)
        self.assertTrue(f18.complete)
        self.assertEqual(self.sub.parts_lost, 1)
        self.assertEqual(self.qs(), {"a": Y, "b": Z})
        self.assertEqual(self.changes, [("a", ID), ("b", ID), ("a", X), ("a", Y), ("b", Z)])

    def test_an_incomplete_frame_is_given_up_when_nothing_newer_comes(self):
        self.push(frame(6, [("a", X)], full=True, part=(0, 2)))
        t0 = time.monotonic()
        f, = self.next_frames(1)
        self.assertFalse(f.complete)
        self.assertLess(time.monotonic() - t0, 1.0)
        self.assertEqual(self.qs(), {"a": X})    # applied as it came
        self.assertEqual(self.sub.parts_lost, 1)

    def test_a_duplicated_part_is_applied_once(self):
        self.push(frame(6, [("a", X)], full=True, part=(0, 2)),
                  frame(6, [("a", X)], full=True, part=(0, 2)),
                  frame(6, [("b", Y)], full=True, part=(1, 2)))
        f, = self.next_frames(1)
        self.assertTrue(f.complete)
        self.assertEqual(self.changes, [("a", X), ("b", Y)])

    def test_a_gap_in_ticks_counts_the_frames_lost(self):
        self.push(frame(6, full=True), frame(12), frame(30), frame(36))
        self.next_frames(4)
        self.assertEqual(self.sub.frames_lost, 2)    # 18 and 24
        self.assertEqual(self.sub.frame_count, 4)


class Keyframes(FakeTest):
    def test_a_keyframe_mid_stream_drops_what_it_does_not_list(self):
        self.push(frame(6, [("a", ID), ("b", ID), ("c", ID)], full=True),
                  frame(12, [("b", X)]),
                  frame(18, [("a", Y)], full=True, part=(0, 2)),
                  frame(18, [("b", X)], full=True, part=(1, 2)))
        fs = self.next_frames(3)
        self.assertEqual(self.qs(), {"a": Y, "b": X})
        self.assertEqual(fs[2].removed, ["c"])
        self.assertIn(("c", None), self.changes)

    def test_an_incomplete_keyframe_drops_nothing(self):
        self.push(frame(6, [("a", ID), ("b", ID)], full=True),
                  frame(12, [("a", X)], full=True, part=(0, 2)),   # b's part lost
                  frame(18, [("a", Y)]))
        self.next_frames(3)
        self.assertEqual(self.qs(), {"a": Y, "b": ID})

    def test_datagrams_older_than_a_complete_keyframe_are_ignored(self):
        self.push(frame(6, [("a", ID)], full=True), frame(18, [("a", X), ("b", Y)], full=True),
                  frame(12, [("a", Z), ("c", Z)]))
        self.next_frames(2)
        support.wait_until(lambda: self.sub.poll(0) or self.sub.stale, 1)
        self.assertEqual(self.sub.stale, 1)
        self.assertEqual(self.qs(), {"a": X, "b": Y})


class Order(FakeTest):
    def test_a_late_delta_changes_only_what_no_newer_frame_described(self):
        self.push(frame(6, [("a", ID), ("b", ID)], full=True),
                  frame(18, [("a", Y)], part=(0, 1)),
                  frame(12, [("a", X), ("b", X)]))    # late: a is newer, b is not
        self.next_frames(2)
        self.assertTrue(support.wait_until(lambda: self.sub.poll(0) or self.sub.late, 1))
        self.assertEqual(self.qs(), {"a": Y, "b": X})
        self.assertEqual(self.sub.late, 1)

    def test_a_late_frame_never_brings_back_an_object_removed_after_it(self):
        self.push(frame(6, [("a", ID), ("b", ID)], full=True),
                  frame(18, [], ["a"]),
                  frame(12, [("a", X), ("b", Y)]))
        self.next_frames(2)
        self.assertTrue(support.wait_until(lambda: self.sub.poll(0) or self.sub.late, 1))
        self.assertEqual(self.qs(), {"b": Y})

    def test_a_late_removal_applies_unless_the_object_was_made_again(self):
        self.push(frame(6, [("a", ID), ("b", ID)], full=True),
                  frame(18, [("b", X)]),
                  frame(12, [], ["a", "b"]))
        self.next_frames(2)
        self.assertTrue(support.wait_until(lambda: self.sub.poll(0) or self.sub.late, 1))
        self.assertEqual(self.qs(), {"b": X})

    def test_an_object_listed_and_removed_in_one_frame_stays(self):
        self.push(frame(6, [("a", ID)], full=True), frame(12, [("a", X)], ["a"]))
        self.next_frames(2)
        self.assertEqual(self.qs(), {"a": X})

    def test_removals_reach_the_world_and_on_change(self):
        self.push(frame(6, [("a", ID), ("b", ID)], full=True), frame(12, [], ["a", "nobody"]))
        f6, f12 = self.next_frames(2)
        self.assertEqual(f12.removed, ["a", "nobody"])
        self.assertEqual(self.qs(), {"b": ID})
        self.assertEqual(self.changes[-1], ("a", None))

    def test_an_unchanged_object_in_a_keyframe_calls_no_on_change(self):
        self.push(frame(6, [("a", ID)], full=True), frame(12, [("a", ID)], full=True))
        self.next_frames(2)
        self.assertEqual(self.changes, [("a", ID)])


class Parents(FakeTest):
    def test_world_space_parents_come_in_keyframes_and_when_they_change(self):
        self.push(frame(6, [{"name": "arm", "q": list(ID)},
                            {"name": "hand", "q": list(ID), "p": [1, 0, 0], "parent": "arm"}],
                        full=True),
                  frame(12, [{"name": "hand", "q": list(X), "p": [1, 0, 0]}]),
                  frame(18, [{"name": "hand", "q": list(X), "parent": None}]),
                  frame(24, [{"name": "arm", "q": list(ID)}, {"name": "hand", "q": list(X)}],
                        full=True))
        fs = self.next_frames(4)
        self.assertEqual(fs[0].objects["hand"].parent, "arm")
        self.assertEqual(fs[1].objects["hand"].parent, "arm")    # a delta keeps it
        self.assertEqual(fs[1].objects["hand"].p, (1, 0, 0))
        self.assertIsNone(fs[2].objects["hand"].parent)          # null: detached
        self.assertEqual(fs[2].objects["hand"].p, (0, 0, 0))     # no p: the origin
        self.assertIsNone(self.sub.world["hand"].parent)
        self.assertIsNone(self.sub.world["arm"].omega)           # velocity not asked for


class Restarts(FakeTest):
    EXPIRES = 0.4      # renewals every 0.2 s

    def test_a_restarted_daemon_is_followed_though_its_ticks_start_over(self):
        self.push(frame(6000, [("old", ID), ("kept", ID)], full=True), frame(6006, [("old", X)]))
        self.next_frames(2)
        self.fake.restart()         # new cookie key, no subscription, ticks from 0
        self.assertTrue(support.wait_until(lambda: self.sub.poll(0.05) or
                                           self.fake.subscriber is not None, 3))
        self.push(frame(6, [("kept", Y), ("new", Z)], full=True), frame(12, [("new", X)]))
        self.assertTrue(support.wait_until(
            lambda: self.sub.poll(0.05) or self.qs() == {"kept": Y, "new": X}, 3), self.qs())
        self.assertEqual(self.sub.restarts, 1)
        self.assertIn(("old", None), self.changes)
        cookies = [r.get("cookie") for r in self.fake.ops("subscribe")]
        old, new = cookies.index("c0ffee01"), cookies.index("c0ffee02")
        self.assertIn(None, cookies[old:new])     # after bad_cookie: a fresh challenge

    def test_a_new_cookie_from_the_same_daemon_starts_no_new_epoch(self):
        self.push(frame(600, [("a", ID)], full=True))
        self.next_frames(1)
        self.fake.cookie = "feed"           # the cookie window turned over: bad_cookie
        n = len(self.fake.ops("subscribe"))
        self.assertTrue(support.wait_until(
            lambda: self.sub.poll(0.05) or len(self.fake.ops("subscribe")) >= n + 3, 3))
        self.push(frame(606, [("a", X)]), frame(603, [("a", Y)], full=True))
        self.assertTrue(support.wait_until(lambda: self.sub.poll(0.05) or self.sub.late, 2))
        self.assertEqual(self.sub.restarts, 0)
        self.assertEqual(self.qs(), {"a": X})

    def test_renewals_come_at_half_the_lifetime(self):
        t0 = time.monotonic()
        while time.monotonic() - t0 < 1.1:
            self.push(frame(int((time.monotonic() - t0) * 60) * 6 + 6, full=True))
            self.sub.poll(0.05)
        n = len(self.fake.ops("subscribe"))
        # the first subscribe (challenged, then with the cookie) and one per 0.2 s
        self.assertTrue(5 <= n <= 9, n)
        self.assertEqual(self.sub.renewals, n - 2)


class Expiries(unittest.TestCase):
    def test_an_unusable_expiry_does_not_flood_the_daemon_with_renewals(self):
        for expires, most in ((0, 1), (-1, 1), (1e300, 0), ("10", 1)):
            with support.FakeDaemon(expires=expires) as fake:
                with orient.Client(fake.host, fake.port, timeout=0.3) as c:
                    sub = c.subscribe()
                    fake.push(frame(6, full=True))
                    end = time.monotonic() + 0.3
                    while time.monotonic() < end:
                        fake.push(frame(12, full=False))
                        sub.poll(0.05)
                    self.assertLessEqual(sub.renewals, most, expires)
                    sub.close()
                    self.assertEqual(len(fake.ops("unsubscribe")), 1)


if __name__ == "__main__":
    unittest.main()
