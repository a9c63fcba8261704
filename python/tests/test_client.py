"""orient.Client against the real orientd: every request, the errors the daemon answers,
batches as single datagrams, the handshake, retries that are safe and none that are not,
timeouts and a refused port; the objects' own smoothing as get shows it."""
import math
import os
import socket
import threading
import time
import unittest

import support
import orient
from orient.pose import qmul

S = math.sqrt(0.5)


def close(a, b, eps=1e-9):
    return all(abs(x - y) <= eps for x, y in zip(a, b))


class ClientTest(unittest.TestCase):
    ARGS = ()

    @classmethod
    def setUpClass(cls):
        cls.d = support.Daemon(*cls.ARGS)
        cls.c = support.client(cls.d)

    @classmethod
    def tearDownClass(cls):
        cls.c.close()
        cls.d.stop()

    def assert_error(self, code, fn, *args, **kw):
        with self.assertRaises(orient.Error) as cm:
            fn(*args, **kw)
        self.assertEqual(cm.exception.code, code, cm.exception)
        self.assertFalse(cm.exception.local, cm.exception)
        return cm.exception


class Updates(ClientTest):
    def test_set_then_get_gives_the_pose_back(self):
        self.c.set("u/a", q=(0, 0, 0, 1), p=(1, 2, 3.5), teleport=True, ack=True)
        pose = self.c.get("u/a")
        self.assertEqual((pose.name, pose.q, pose.p, pose.parent), ("u/a", (0, 0, 0, 1),
                                                                    (1, 2, 3.5), None))
        self.assertEqual((pose.target, pose.target_p), ((0, 0, 0, 1), (1, 2, 3.5)))
        self.assertEqual((pose.world_q, pose.world_p), ((0, 0, 0, 1), (1, 2, 3.5)))
        self.assertEqual((pose.children, pose.updates, pose.mode), (0, 1, "follow"))
        self.assertEqual((pose.omega, pose.vel), ((0, 0, 0), (0, 0, 0)))
        self.assertGreaterEqual(pose.age, 0)

    def test_every_orientation_form_reaches_the_same_target(self):
        want = (S, 0, 0, S)     # 90 degrees about z
        forms = [dict(q=want), dict(q={"x": 0, "y": 0, "z": S, "w": S}),
                 dict(q=orient.from_xyzw(0, 0, S, S)),
                 dict(axis=(0, 0, 2), angle=math.pi / 2), dict(axis=(0, 0, 1), angle=90, deg=True),
                 dict(rotvec=(0, 0, math.pi / 2)), dict(rotvec=(0, 0, 90), deg=True),
                 dict(euler=(90, 0, 0), order="ZYX", deg=True),
                 dict(euler=(0, 0, math.pi / 2), order="xyz")]
        for i, form in enumerate(forms):
            self.c.set("u/form/%d" % i, ack=True, **form)
            self.assertTrue(close(self.c.get("u/form/%d" % i).target, want), form)

    def test_a_fire_and_forget_set_applies_without_a_reply(self):
        before = self.c._conn.sent_datagrams
        self.c.set("u/ff", q=(1, 0, 0, 0), p=(0, 0, 7))
        self.assertEqual(self.c._conn.sent_datagrams, before + 1)
        self.assertTrue(support.wait_until(lambda: self.c.delete_if_exists("u/ff"), 2))
        self.assertEqual(self.c.collect_errors(), [])

    def test_parent_attaches_detaches_and_is_kept_when_left_out(self):
        c = self.c
        c.set("u/base", q=(S, 0, 0, S), p=(1, 0, 0), teleport=True, ack=True)
        c.set("u/tool", p=(1, 0, 0), parent="u/base", teleport=True, ack=True)
        tool = c.get("u/tool")
        self.assertEqual(tool.parent, "u/base")
        self.assertTrue(close(tool.world_p, (1, 1, 0)))
        c.set("u/tool", q=(1, 0, 0, 0), ack=True)           # parent left out: kept
        self.assertEqual(c.get("u/tool").parent, "u/base")
        self.assertEqual(c.get("u/base").children, 1)
        c.set("u/tool", parent=None, ack=True)              # detached, world pose kept
        tool = c.get("u/tool")
        self.assertIsNone(tool.parent)
        self.assertTrue(close(tool.target_p, (1, 1, 0)))
        self.assert_error("unknown_name", c.set, "u/tool", parent="u/nothing", ack=True)
        c.set("u/tool", parent="u/base", ack=True)
        self.assert_error("cycle", c.set, "u/base", parent="u/tool", ack=True)

    def test_rotate_composes_in_the_world_and_in_the_local_frame(self):
        c = self.c
        start = (math.cos(0.3), math.sin(0.3), 0, 0)
        delta = (math.cos(0.2), 0, 0, math.sin(0.2))
        c.set("u/rot", q=start, p=(0, 0, 0), teleport=True, ack=True)
        c.rotate("u/rot", dq=delta, dp=(1, 0, 0), ack=True)
        got = c.get("u/rot")
        self.assertTrue(close(got.target, qmul(delta, start)))
        self.assertTrue(close(got.target_p, (1, 0, 0)))
        c.set("u/rot", q=start, p=(0, 0, 0), ack=True)
        c.rotate("u/rot", dq=delta, dp=(0, 1, 0), frame="local", ack=True)
        got = c.get("u/rot")
        self.assertTrue(close(got.target, qmul(start, delta)))
        self.assertTrue(close(got.target_p, (0, math.cos(0.6), math.sin(0.6))))
        c.rotate("u/rot", axis=(0, 0, 1), angle=180, deg=True, seq=1, ack=True)

    def test_stale_seq_is_an_error_with_ack(self):
        self.c.set("u/seq", q=(1, 0, 0, 0), seq=10, ack=True)
        e = self.assert_error("stale", self.c.set, "u/seq", q=(0, 1, 0, 0), seq=9, ack=True)
        self.assertIsInstance(e.id, int)
        self.assertTrue(e.detail)
        self.c.set("u/seq", q=(0, 1, 0, 0), seq=11, ack=True, mode="snap", t=1.5)

    def test_errors_of_fire_and_forget_updates_are_collected(self):
        self.c.set("u/orphan", q=(1, 0, 0, 0), parent="u/no-parent")
        errors = self.c.collect_errors(timeout=1.0)
        self.assertEqual([e.code for e in errors], ["unknown_name"])
        self.assertEqual(self.c.collect_errors(), [])

    def test_delete_removes_and_a_second_delete_is_unknown_name(self):
        self.c.set("u/del", q=(1, 0, 0, 0), ack=True)
        self.c.delete("u/del")
        e = self.assert_error("unknown_name", self.c.delete, "u/del")
        self.assertEqual(str(e), "unknown_name: " + e.detail)
        self.assert_error("unknown_name", self.c.get, "u/del")
        self.assertFalse(self.c.delete_if_exists("u/del"))


class Smoothing(ClientTest):
    ARGS = ("--smoothing-ms", "40")

    def smoothing(self, name):
        g = self.c.get(name)
        return g.tau_ms, g.delay_ms, g.delay_auto, g.interval_ms, g.spread_ms

    def test_own_settings_are_kept_until_changed_and_none_goes_back_to_the_daemons(self):
        self.c.set("sm/a", q=(1, 0, 0, 0), ack=True)
        self.assertEqual(self.smoothing("sm/a"), (40, 100, False, None, None))
        self.c.set("sm/a", q=(1, 0, 0, 0), tau_ms=250.5, delay_ms=12.5, ack=True)
        self.assertEqual(self.smoothing("sm/a"), (250.5, 12.5, False, None, None))
        self.c.set("sm/a", p=(1, 0, 0), ack=True)       # left out: kept
        self.assertEqual(self.smoothing("sm/a")[:2], (250.5, 12.5))
        self.c.rotate("sm/a", axis=(0, 0, 1), angle=0.1, tau_ms=None, seq=1, ack=True)
        self.assertEqual(self.smoothing("sm/a"), (40, 12.5, False, None, None))
        self.c.set("sm/a", q=(1, 0, 0, 0), delay_ms="auto", ack=True)
        self.assertEqual(self.smoothing("sm/a")[2], True)
        self.c.set("sm/a", q=(1, 0, 0, 0), delay_ms=None, tau_ms=0, ack=True)
        self.assertEqual(self.smoothing("sm/a"), (0, 100, False, None, None))
        with self.c.batch(ack=True) as b:
            b.set("sm/b", q=(1, 0, 0, 0), tau_ms=3600000, delay_ms=60000)
            b.rotate("sm/b", dq=(1, 0, 0, 0), delay_ms=0, seq=1)
        self.assertEqual(b.result.failures, 0)
        self.assertEqual(self.smoothing("sm/b"), (3600000, 0, False, None, None))

    def test_an_adaptive_delay_shows_what_it_measured(self):
        for i in range(40):     # 100 Hz, with the sender's clock
            self.c.set("sm/hand", q=(1, 0, 0, 0), t=0.01 * i, mode="interp", delay_ms="auto")
            time.sleep(0.01)
        self.c.set("sm/hand", q=(1, 0, 0, 0), t=0.4, ack=True)
        tau, delay, auto, interval, spread = self.smoothing("sm/hand")
        self.assertEqual((tau, auto), (40, True))
        self.assertTrue(5 <= interval <= 40, interval)
        self.assertGreaterEqual(spread, 0)
        self.assertTrue(0 < delay <= 500, delay)


class Queries(ClientTest):
    def test_lookup_expresses_one_pose_in_the_frame_of_another(self):
        c = self.c
        c.set("q/cam", q=(S, 0, 0, S), p=(1, 0, 0), teleport=True, ack=True)
        c.set("q/ball", p=(1, 2, 0), teleport=True, ack=True)
        t = c.lookup("q/cam", "q/ball")
        self.assertEqual((t.name, t.parent), ("q/ball", "q/cam"))
        self.assertTrue(close(t.p, (2, 0, 0)))
        self.assertTrue(close(t.q, (S, 0, 0, -S)))
        self.assertGreater(t.t, 0)
        self.assert_error("unknown_name", c.lookup, "q/cam", "q/none")

    def test_list_follows_every_page_and_sparse_filters_scan_past_1024_objects(self):
        names = ["q/list/%04d" % i for i in range(1300)]
        with self.c.batch(ack=True) as b:
            for n in names:
                b.set(n, q=(1, 0, 0, 0))
        self.assertEqual(b.result.applied, 1300)
        before = self.c.stats()["requests"]["list"]
        got = self.c.list("q/list/*")
        self.assertEqual(sorted(got), names)
        self.assertEqual(len(got), len(set(got)))
        pages = self.c.stats()["requests"]["list"] - before
        self.assertGreater(pages, 10)
        self.assertEqual(sorted(self.c.list("q/list/12*")), names[1200:])
        self.assertEqual(sorted(self.c.list(["q/list/0000", "q/list/129?"])),
                         [names[0]] + names[1290:])
        everything = self.c.list()
        self.assertTrue(set(names) <= set(everything))

    def test_stats_is_the_daemons_dict(self):
        s = self.c.stats()
        self.assertNotIn("op", s)
        self.assertNotIn("id", s)
        self.assertIn("batch", s["requests"])
        self.assertIsInstance(s["uptime"], float)

    def test_ping_is_a_round_trip_in_seconds(self):
        rtts = [self.c.ping() for _ in range(5)]
        self.assertTrue(all(0 < r < 0.5 for r in rtts), rtts)

    def test_one_client_serves_several_threads(self):
        errors, results = [], []

        def work(i):
            try:
                for j in range(20):
                    name = "q/thread/%d/%d" % (i, j)
                    self.c.set(name, q=(1, 0, 0, 0), ack=True)
                    results.append(self.c.get(name).name == name)
            except Exception as e:  # noqa: BLE001  (reported below)
                errors.append(e)

        threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(20)
        self.assertEqual(errors, [])
        self.assertEqual(results, [True] * 80)

    def test_a_closed_client_refuses_requests(self):
        c = support.client(self.d)
        c.close()
        c.close()
        with self.assertRaises(orient.Error) as cm:
            c.ping()
        self.assertEqual(cm.exception.code, "closed")


class Batches(ClientTest):
    def stats(self):
        s = self.c.stats()
        return s["requests"]["batch"], s["updates"]["batch_items"], s["datagrams_in"]

    def test_a_batch_is_one_datagram(self):
        self.c.stats()      # a cookie first: the counts below are then exact
        before = self.stats()
        with self.c.batch(ack=True) as b:
            for i in range(100):
                b.set("b/p%03d/head" % i, q=(0.9238795325, 0, 0.3826834324, 0),
                      p=(12.5, 1.7, -3.25), seq=901)
                b.set("b/p%03d/hand" % i, p=(0.3, -0.2, 0.4), parent="b/p%03d/head" % i, seq=901)
        after = self.stats()
        self.assertEqual(b.result, orient.BatchResult(200, 0, [], 1))
        self.assertEqual(after[0] - before[0], 1)        # requests.batch
        self.assertEqual(after[1] - before[1], 200)      # updates.batch_items
        self.assertEqual(after[2] - before[2], 2)        # the batch and this stats request
        self.assertEqual(self.c.get("b/p042/hand").parent, "b/p042/head")

    def test_without_ack_nothing_is_waited_for_and_failures_are_collected(self):
        self.c.collect_errors()
        before = self.stats()
        b = self.c.batch()
        b.set("b/ff/a", q=(1, 0, 0, 0))
        b.rotate("b/ff/a", axis=(0, 0, 1), angle=10, deg=True)
        b.delete("b/ff/none")
        self.assertEqual(len(b), 3)
        res = b.send()
        self.assertEqual(res, orient.BatchResult(None, None, [], 1))
        self.assertEqual(len(b), 0)
        self.assertTrue(support.wait_until(lambda: self.stats()[0] == before[0] + 1, 2))
        errors = self.c.collect_errors(timeout=1.0)
        self.assertEqual([(e.code, e.detail) for e in errors],
                         [("unknown_name", "item 2 of a batch")])

    def test_failures_are_indexed_from_the_first_item_across_split_datagrams(self):
        before = self.stats()
        with self.c.batch(ack=True, max_bytes=1200) as b:
            for i in range(100):
                b.set("b/split/%03d" % i, q=(1, 0, 0, 0), p=(i, 0, 0))
                if i in (5, 95):
                    b.delete("b/split/none")
        after = self.stats()
        n = b.result.datagrams
        self.assertGreater(n, 5)
        self.assertEqual((b.result.applied, b.result.failures), (100, 2))
        self.assertEqual(b.result.failed, [(6, "unknown_name"), (97, "unknown_name")])
        self.assertEqual(after[0] - before[0], n)
        self.assertEqual(after[1] - before[1], 102)

    def test_an_empty_batch_sends_nothing(self):
        before = self.c._conn.sent_datagrams
        with self.c.batch(ack=True) as b:
            pass
        self.assertEqual(b.result, orient.BatchResult(0, 0, [], 0))
        self.assertEqual(self.c._conn.sent_datagrams, before)


class Handshake(ClientTest):
    def test_a_request_without_a_cookie_is_padded_and_resent_with_the_challenges(self):
        relay = support.Relay(self.d.addr)
        try:
            c = orient.Client("127.0.0.1", relay.port, timeout=0.5)
            c.set("h/a", q=(1, 0, 0, 0), ack=True)     # not challenged: sent once, no pad
            c.get("h/a")
            c.get("h/a")
            gets = relay.ops("up", "get")
            self.assertEqual(len(gets), 3)
            self.assertIn("pad", gets[0])
            self.assertNotIn("cookie", gets[0])
            self.assertEqual(gets[1]["cookie"], gets[2]["cookie"])
            self.assertNotIn("pad", gets[1])
            self.assertEqual(gets[0]["id"], gets[1]["id"])     # one request, two sends
            self.assertNotIn("cookie", relay.ops("up", "set")[0])
            c.close()
        finally:
            relay.close()

    def test_a_cookie_from_another_address_is_bad_cookie_and_a_fresh_one_is_fetched(self):
        other = support.client(self.d)
        other.stats()
        c = support.client(self.d)
        c.stats()
        c._conn.cookie = other._conn.cookie     # well-formed, valid, for another port
        rejected = c.stats()["rejected"]["bad_cookie"]
        self.assertGreaterEqual(rejected, 1)
        self.assertNotEqual(c._conn.cookie, other._conn.cookie)
        c.set("h/b", q=(1, 0, 0, 0), ack=True)
        self.assertEqual(c.get("h/b").name, "h/b")
        c.close()
        other.close()

    def test_ipv6(self):
        with support.Daemon(family=socket.AF_INET6) as d:
            with orient.Client("::1", d.port, timeout=0.5) as c:
                c.set("v6", q=(1, 0, 0, 0), ack=True)
                self.assertEqual(c.get("v6").name, "v6")
                self.assertEqual(c.list(), ["v6"])

    def test_host_and_port_default_to_the_environment(self):
        old = {k: os.environ.get(k) for k in ("ORIENT_HOST", "ORIENT_PORT")}
        os.environ["ORIENT_HOST"], os.environ["ORIENT_PORT"] = "127.0.0.1", str(self.d.port)
        try:
            with orient.Client(timeout=0.5) as c:
                self.assertEqual((c.host, c.port), ("127.0.0.1", self.d.port))
                c.ping()
        finally:
            for k, v in old.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        with self.assertRaises(ValueError):
            orient.Client(port=70000)


class Retries(ClientTest):
    def relay(self, drop):
        """A relay that drops the datagrams drop(direction, msg) selects; a Client through it."""
        def up(msg, raw):
            return [] if drop("up", msg) else [raw]

        def down(msg, raw):
            return [] if drop("down", msg) else [raw]

        r = support.Relay(self.d.addr, up, down)
        self.addCleanup(r.close)
        c = orient.Client("127.0.0.1", r.port, timeout=0.3, retries=2)
        self.addCleanup(c.close)
        return r, c

    @staticmethod
    def first(op, direction="up", n=1):
        """drop() for the first n datagrams of op in direction."""
        seen = [0]

        def drop(d, msg):
            if d == direction and msg and msg.get("op") == op and seen[0] < n:
                seen[0] += 1
                return True
            return False
        return drop

    def test_a_lost_get_is_sent_again(self):
        r, c = self.relay(self.first("get", n=2))
        self.c.set("r/a", q=(1, 0, 0, 0), ack=True)
        self.assertEqual(c.get("r/a").name, "r/a")
        self.assertEqual(len(r.ops("up", "get")), 4)    # lost, lost, challenged, answered

    def test_a_rotate_without_seq_is_never_sent_twice(self):
        r, c = self.relay(self.first("rotate"))
        c.set("r/rot", q=(1, 0, 0, 0), teleport=True, ack=True)
        t0 = time.monotonic()
        with self.assertRaises(orient.Timeout):
            c.rotate("r/rot", axis=(0, 0, 1), angle=30, deg=True, ack=True)
        self.assertLess(time.monotonic() - t0, 1.0)     # one attempt of 0.3 s, not three
        self.assertEqual(len(r.ops("up", "rotate")), 1)
        self.assertEqual(c.get("r/rot").target, (1, 0, 0, 0))

    def test_a_rotate_with_seq_is_retried_and_applies_once(self):
        r, c = self.relay(self.first("ack", direction="down"))
        self.c.set("r/rs", q=(1, 0, 0, 0), teleport=True, ack=True)
        # the first ack (of the rotate) is lost; the resend is stale, the rotate applied once
        with self.assertRaises(orient.Error) as cm:
            c.rotate("r/rs", axis=(0, 0, 1), angle=90, deg=True, seq=1, ack=True)
        self.assertEqual(cm.exception.code, "stale")
        self.assertEqual(len(r.ops("up", "rotate")), 2)
        self.assertTrue(close(c.get("r/rs").target, (S, 0, 0, S)))

    def test_a_delete_whose_ack_was_lost_succeeds_on_the_retry(self):
        r, c = self.relay(self.first("ack", direction="down"))
        self.c.set("r/del", q=(1, 0, 0, 0), ack=True)
        c.delete("r/del")
        self.assertEqual(len(r.ops("up", "delete")), 2)
        self.assert_error("unknown_name", c.get, "r/del")

    def test_a_batch_with_a_rotate_without_seq_is_not_retried(self):
        r, c = self.relay(self.first("batch"))
        with self.assertRaises(orient.Timeout):
            with c.batch(ack=True) as b:
                b.set("r/b", q=(1, 0, 0, 0))
                b.rotate("r/b", axis=(1, 0, 0), angle=1)
        self.assertEqual(len(r.ops("up", "batch")), 1)
        r2, c2 = self.relay(self.first("batch"))
        with c2.batch(ack=True) as b:
            b.set("r/b2", q=(1, 0, 0, 0))
            b.rotate("r/b2", axis=(1, 0, 0), angle=1, seq=3)
        self.assertEqual(b.result.applied, 2)
        self.assertEqual(len(r2.ops("up", "batch")), 2)


class Timeouts(unittest.TestCase):
    def test_no_answer_is_a_timeout_after_every_attempt_each_padded(self):
        silent = support.Silent()
        self.addCleanup(silent.close)
        c = orient.Client("127.0.0.1", silent.port, timeout=0.1, retries=2)
        self.addCleanup(c.close)
        t0 = time.monotonic()
        with self.assertRaises(orient.Timeout) as cm:
            c.get("t/a")
        elapsed = time.monotonic() - t0
        self.assertTrue(0.29 < elapsed < 1.5, elapsed)     # 3 x 0.1 s, on a busy machine
        e = cm.exception
        self.assertIsInstance(e, TimeoutError)
        self.assertIsInstance(e, orient.Error)
        self.assertEqual(e.code, "timeout")
        self.assertIn("3 attempts", e.detail)
        self.assertIn(str(silent.port), e.detail)
        sent = silent.received()
        self.assertEqual(len(sent), 3)
        self.assertTrue(all(len(d) >= 48 for d in sent), sent)
        with self.assertRaises(orient.Timeout):
            c.subscribe()

    def test_a_refused_port_fails_fast(self):
        c = orient.Client("127.0.0.1", support.free_port(), timeout=2.0, retries=2)
        self.addCleanup(c.close)
        t0 = time.monotonic()
        with self.assertRaises(orient.Timeout) as cm:
            c.ping()
        self.assertLess(time.monotonic() - t0, 1.5)
        self.assertIn("refused", cm.exception.detail)


if __name__ == "__main__":
    unittest.main()
