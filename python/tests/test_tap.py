"""orient.Tap against the real orientd: every applied set, rotate, batch item and delete as an
entry with the exact pose, the object's own smoothing, the sender's seq and t, the times and
the source; filters; renewal
under a short --sub-timeout; the rate's counted losses; admin only with --keys."""
import math
import os
import tempfile
import unittest

import support
import orient

ADMIN = bytes(range(32))
READER = bytes(range(32, 64))


class Taps(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = support.Daemon("--sub-timeout", "1", "--tap-rate", "50")
        cls.c = support.client(cls.d)

    @classmethod
    def tearDownClass(cls):
        cls.c.close()
        cls.d.stop()

    def tap(self, *globs):
        t = self.c.tap(*globs)
        self.addCleanup(t.close)
        return t

    def test_each_update_is_an_entry_with_what_the_daemon_applied(self):
        t = self.tap("tp/*")
        self.assertEqual((t.expires, t.rate), (1, 50))
        h = math.sqrt(0.5)
        self.c.set("tp/a", q=(2, 0, 0, 2), p=(1, 2, 3), seq=5, t=10.5, mode="snap", ack=True)
        self.c.set("other", q=(1, 0, 0, 0), ack=True)  # not in the filter
        self.c.rotate("tp/a", axis=(0, 0, 1), angle=math.pi, ack=True)
        with self.c.batch(ack=True) as b:
            b.set("tp/b", q=(1, 0, 0, 0), parent="tp/a")
            b.delete("tp/b")
        got = list(t.entries(count=4, duration=3))
        self.assertEqual([(e.kind, e.name) for e in got],
                         [("set", "tp/a"), ("rotate", "tp/a"), ("set", "tp/b"),
                          ("delete", "tp/b")])
        a = got[0]
        self.assertEqual(a.q, (h, 0.0, 0.0, h))  # normalized, exactly as the daemon holds it
        self.assertEqual((a.p, a.parent, a.mode, a.seq, a.t), ((1.0, 2.0, 3.0), None, "snap",
                                                               5, 10.5))
        self.assertLessEqual(a.at, a.arrival)
        self.assertTrue(a.source.startswith("127.0.0.1:"))
        self.assertIsNone(a.key)
        r = got[1]  # the composed target: pi about z after (h, 0, 0, h)
        self.assertAlmostEqual(abs(r.q[0]), h, places=12)
        self.assertAlmostEqual(abs(r.q[3]), h, places=12)
        self.assertEqual(got[2].parent, "tp/a")
        self.assertIsNone(got[3].q)
        self.assertGreaterEqual(got[3].arrival, got[0].arrival)

    def test_an_entry_gives_the_objects_own_smoothing_settings_after_the_update(self):
        t = self.tap("sm/*")
        self.c.set("sm/a", q=(1, 0, 0, 0), tau_ms=300, delay_ms="auto", ack=True)
        self.c.rotate("sm/a", axis=(0, 0, 1), angle=0.5, delay_ms=12.5, seq=1, ack=True)
        with self.c.batch(ack=True) as b:
            b.set("sm/a", q=(1, 0, 0, 0), tau_ms=None)
            b.set("sm/a", q=(1, 0, 0, 0), delay_ms=None)
        self.c.delete("sm/a")
        got = list(t.entries(count=5, duration=3))
        self.assertEqual([(e.kind, e.tau_ms, e.delay_ms) for e in got],
                         [("set", 300.0, "auto"), ("rotate", 300.0, 12.5), ("set", None, 12.5),
                          ("set", None, None), ("delete", None, None)])
        # a set of an entry's settings gives an object the same
        e = got[1]
        self.c.set("sm/copy", q=e.q, mode=e.mode, tau_ms=e.tau_ms, delay_ms=e.delay_ms, ack=True)
        g = self.c.get("sm/copy")
        self.assertEqual((g.tau_ms, g.delay_ms, g.delay_auto), (300, 12.5, False))

    def test_a_malformed_setting_makes_the_entry_malformed(self):
        from orient.tap import TapEntry
        base = {"kind": "set", "name": "x", "q": [1, 0, 0, 0], "parent": None, "mode": "snap",
                "at": 1, "arrival": 1, "source": "127.0.0.1:1"}
        for bad in ({"tau_ms": "auto"}, {"tau_ms": -1}, {"delay_ms": "Auto"}, {"delay_ms": True},
                    {"tau_ms": float("inf")}, {"delay_ms": [5]}):
            with self.assertRaises(ValueError, msg=bad):
                TapEntry(dict(base, **bad), b"")
        e = TapEntry(dict(base, tau_ms=5, delay_ms="auto"), b"")
        self.assertEqual((e.tau_ms, e.delay_ms), (5.0, "auto"))

    def test_a_tap_renews_itself_and_counts_what_the_rate_lost(self):
        t = self.tap("rate/*")
        entries = list(t.entries(duration=1.6))  # past its 1 s expiry: renewed
        self.assertEqual(entries, [])
        self.assertGreaterEqual(t.renewals, 2)
        with self.c.batch() as b:
            for i in range(120):  # 120 entries at once: a burst of 50, then losses
                b.set("rate/%d" % i, q=(1, 0, 0, 0))
        got = list(t.entries(count=50, duration=3))
        self.assertEqual(len(got), 50)
        self.assertIsNone(t.poll(timeout=0.1))
        self.c.set("rate/last", q=(1, 0, 0, 0), ack=True)
        last = t.poll(timeout=2)
        self.assertEqual((last.name, last.dropped), ("rate/last", 70))
        self.assertEqual(t.dropped, 70)


class AdminOnly(unittest.TestCase):
    def test_a_tap_needs_the_admin_permission(self):
        with tempfile.TemporaryDirectory() as tmp:
            keys = support.write_key_file(
                os.path.join(tmp, "keys"),
                support.key_line("ops", ADMIN, "admin", "read:pub/*")
                + support.key_line("reader", READER, "read:*", "write:*"))
            d = support.Daemon("--keys", keys)
            try:
                with support.client(d, key="reader", key_file=keys) as c:
                    with self.assertRaises(orient.Error) as e:
                        c.tap()
                    self.assertEqual(e.exception.code, "forbidden")
                    with support.client(d, key="ops", key_file=keys) as ops, ops.tap() as t:
                        c.set("secret", q=(1, 0, 0, 0), ack=True)  # not readable by ops
                        c.set("pub/a", q=(1, 0, 0, 0), ack=True)
                        e = t.poll(timeout=2)
                        self.assertEqual((e.name, e.key), ("pub/a", "reader"))
            finally:
                d.stop()


if __name__ == "__main__":
    unittest.main()
