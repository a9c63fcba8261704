"""orientd's request/reply ops over UDP: set, get, rotate (world and local), delete, list with
filters and paging, ping, stats, the object limit and TTL expiry."""
import math
import random
import unittest

import harness
from harness import Daemon, axis_angle, qangle, qmul, qnormalize


def close(a, b, eps=1e-8):
    return qangle(a, b) < eps


class Requests(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = Daemon("--mode", "snap")
        cls.c = cls.d.client()

    @classmethod
    def tearDownClass(cls):
        cls.c.close()
        cls.d.stop()

    def get(self, name):
        r = self.c.handshake({"op": "get", "name": name, "id": "g-" + name})
        self.assertIsNotNone(r, "no reply to get")
        return r

    def test_set_then_get_gives_the_target(self):
        q = qnormalize([0.3, -0.5, 0.7, 0.1])
        r = self.c.request({"op": "set", "name": "sg/a", "q": q, "ack": True, "id": 7})
        self.assertEqual(r, {"op": "ack", "id": 7})
        g = self.get("sg/a")
        self.assertEqual(g["op"], "object")
        self.assertEqual(g["name"], "sg/a")
        self.assertTrue(close(g["target"], q), g)
        self.assertTrue(close(g["q"], q), g)  # snap mode: shown = target
        self.assertEqual(g["updates"], 1)
        self.assertEqual(g["mode"], "snap")
        self.assertGreaterEqual(g["age"], 0)

    def test_every_orientation_form_sets_the_same_rotation(self):
        q = axis_angle([1, 2, 3], 0.75)
        forms = [
            {"q": q},
            {"q": {"w": q[0], "x": q[1], "y": q[2], "z": q[3]}},
            {"axis": [1, 2, 3], "angle": 0.75},
            {"axis": [1, 2, 3], "angle": math.degrees(0.75), "deg": True},
            {"rotvec": [c * 0.75 / math.sqrt(14) for c in (1, 2, 3)]},
        ]
        for i, f in enumerate(forms):
            m = {"op": "set", "name": "form/%d" % i, "ack": True, "id": i}
            m.update(f)
            self.assertEqual(self.c.request(m)["op"], "ack", f)
            self.assertTrue(close(self.get("form/%d" % i)["target"], q, 1e-7), f)

    def test_rotate_composes_in_the_world_frame_as_quat_mul(self):
        base = qnormalize([0.9, 0.1, -0.3, 0.2])
        delta = axis_angle([0, 0, 1], 0.5)
        self.c.request({"op": "set", "name": "rot/w", "q": base, "ack": True, "id": 1})
        self.c.request({"op": "rotate", "name": "rot/w", "q": delta, "ack": True, "id": 2})
        self.assertTrue(close(self.get("rot/w")["target"], qmul(delta, base)))

    def test_rotate_composes_in_the_local_frame_as_quat_mul(self):
        base = qnormalize([0.9, 0.1, -0.3, 0.2])
        delta = axis_angle([0, 0, 1], 0.5)
        self.c.request({"op": "set", "name": "rot/l", "q": base, "ack": True, "id": 1})
        self.c.request({"op": "rotate", "name": "rot/l", "q": delta, "frame": "local",
                        "ack": True, "id": 2})
        t = self.get("rot/l")["target"]
        self.assertTrue(close(t, qmul(base, delta)))
        self.assertFalse(close(t, qmul(delta, base), 1e-3))

    def test_rotate_of_an_unknown_name_starts_from_identity(self):
        delta = axis_angle([1, 0, 0], 0.25)
        self.c.request({"op": "rotate", "name": "rot/new", "q": delta, "ack": True, "id": 3})
        self.assertTrue(close(self.get("rot/new")["target"], delta))

    def test_delete_removes_and_acks_and_unknown_names_are_errors(self):
        self.c.request({"op": "set", "name": "del/a", "q": [1, 0, 0, 0], "ack": True, "id": 1})
        self.assertEqual(self.c.request({"op": "delete", "name": "del/a", "id": 2}),
                         {"op": "ack", "id": 2})
        g = self.get("del/a")
        self.assertEqual((g["op"], g["code"]), ("error", "unknown_name"))
        r = self.c.request({"op": "delete", "name": "del/a", "id": 3})
        self.assertEqual((r["op"], r["code"], r["id"]), ("error", "unknown_name", 3))

    def test_list_filters_and_pages_past_one_datagram(self):
        names = ["page/obj-%03d" % i for i in range(150)] + ["other/x", "other/y"]
        for n in names:
            self.c.send({"op": "set", "name": n, "q": [1, 0, 0, 0]})
        self.assertTrue(harness.wait_until(lambda: self.c.stats()["objects"] >= len(names)))
        got, pages, after = [], 0, None
        while True:
            m = {"op": "list", "filter": "page/*", "id": "p%d" % pages}
            if after:
                m["after"] = after
            r = self.c.handshake(m)
            self.assertEqual(r["op"], "names", r)
            pages += 1
            got += r["names"]
            if not r["more"]:
                break
            after = r["names"][-1]
            self.assertLess(pages, 50)
        self.assertGreater(pages, 1, "150 names should not fit one datagram")
        self.assertEqual(sorted(got), sorted(names[:150]))
        r = self.c.handshake({"op": "list", "filter": ["other/?"], "id": "o"})
        self.assertEqual(sorted(r["names"]), ["other/x", "other/y"])
        self.assertFalse(r["more"])

    def test_ping_answers_with_the_daemon_clock(self):
        r1 = self.c.request({"op": "ping", "id": 1})
        r2 = self.c.request({"op": "ping", "id": 2})
        self.assertEqual(r1["op"], "pong")
        self.assertGreaterEqual(r2["t"], r1["t"])

    def test_stats_counts_updates_by_op_and_rejections_by_code(self):
        before = self.c.stats()
        self.c.request({"op": "set", "name": "st/a", "q": [1, 0, 0, 0], "ack": True, "id": 1})
        self.c.request({"op": "rotate", "name": "st/a", "q": [1, 0, 0, 0], "ack": True, "id": 2})
        self.c.request({"op": "bogus", "id": 3})
        after = self.c.stats()
        self.assertEqual(after["updates"]["set"] - before["updates"]["set"], 1)
        self.assertEqual(after["updates"]["rotate"] - before["updates"]["rotate"], 1)
        self.assertEqual(after["rejected"]["unknown_op"] - before["rejected"]["unknown_op"], 1)
        for key in ("datagrams_in", "bytes_in", "datagrams_out", "bytes_out", "stale",
                    "rate_limited", "send_drops", "objects", "moving", "subscribers", "ticks",
                    "overruns", "uptime"):
            self.assertIn(key, after)
        self.assertEqual(set(after["tick_us"]), {"p50", "p99", "max"})
        self.assertLessEqual(after["tick_us"]["p50"], after["tick_us"]["p99"])
        self.assertLessEqual(after["tick_us"]["p99"], after["tick_us"]["max"])
        self.assertTrue(harness.wait_until(lambda: self.c.stats()["ticks"] > after["ticks"], 2))
        later = self.c.stats()
        recent = later["tick_us_recent"]  # the window being filled: younger than 10 s
        self.assertEqual(set(recent), {"p50", "p99", "max", "ticks"})
        self.assertLessEqual(recent["p50"], recent["p99"])
        self.assertLessEqual(recent["p99"], recent["max"])
        self.assertGreater(recent["ticks"], 0)
        self.assertLessEqual(recent["ticks"], later["ticks"])


class Limits(unittest.TestCase):
    def test_one_object_past_max_objects_is_too_many_objects(self):
        with Daemon("--max-objects", "3") as d, d.client() as c:
            for i in range(3):
                r = c.request({"op": "set", "name": "m%d" % i, "q": [1, 0, 0, 0], "ack": True,
                               "id": i})
                self.assertEqual(r["op"], "ack")
            r = c.request({"op": "set", "name": "m3", "q": [1, 0, 0, 0], "ack": True, "id": 9})
            self.assertEqual((r["op"], r["code"]), ("error", "too_many_objects"))
            # an existing one still updates
            r = c.request({"op": "set", "name": "m0", "q": [0, 1, 0, 0], "ack": True, "id": 10})
            self.assertEqual(r["op"], "ack")

    def test_an_object_without_updates_for_the_ttl_is_removed_and_announced(self):
        with Daemon("--object-ttl", "0.3", "--tick-hz", "100") as d, d.client() as c:
            self.assertEqual(c.subscribe()["op"], "subscribed")
            c.request({"op": "set", "name": "ttl/a", "q": [1, 0, 0, 0], "ack": True, "id": 1})
            frames = c.frames(until=lambda f: "ttl/a" in f.removed, duration=3)
            self.assertIn("ttl/a", frames[-1].removed)
            r = c.handshake({"op": "get", "name": "ttl/a", "id": 2})
            self.assertEqual(r["code"], "unknown_name")
            self.assertEqual(c.stats()["updates"]["expired"], 1)


LIST_SCAN_MAX = 1024  # daemon/handle.h HANDLE_LIST_SCAN_MAX


def create_objects(c, names, batch=200):
    """Sets every name (snap), each batch closed by an acked set so the socket never overflows."""
    for i in range(0, len(names), batch):
        chunk = names[i:i + batch]
        for n in chunk[:-1]:
            c.send({"op": "set", "name": n, "q": [1, 0, 0, 0]})
        r = c.request({"op": "set", "name": chunk[-1], "q": [1, 0, 0, 0], "ack": True,
                       "id": "b%d" % i}, timeout=5)
        assert r is not None and r["op"] == "ack", r


class ListScanBound(unittest.TestCase):
    def test_a_list_over_more_objects_than_the_scan_bound_pages_every_match_exactly_once(self):
        n = 2600  # dense order is creation order: no deletes here
        names = ["scan/%04d" % i for i in range(n)]
        # 0007 and 0100 in the first window, then two windows without a match, then 2500..2590
        filt = ["scan/0007", "scan/0100", "scan/25?0"]
        want = ["scan/0007", "scan/0100"] + ["scan/25%d0" % k for k in range(10)]
        with Daemon("--mode", "snap") as d, d.client() as c:
            create_objects(c, names)
            self.assertTrue(harness.wait_until(lambda: c.stats()["objects"] == n))
            got, replies, after = [], [], None
            while len(replies) < 20:
                m = {"op": "list", "filter": filt, "id": "s%d" % len(replies)}
                if after:
                    m["after"] = after
                r = c.handshake(m)
                self.assertEqual(r["op"], "names", r)
                replies.append(r)
                got += r["names"]
                if not r["more"]:
                    self.assertNotIn("next", r)
                    break
                # every name sent, and the cursor, lie at or before the bound from the start
                start = names.index(after) + 1 if after else 0
                self.assertIn(r["next"], names)
                self.assertLessEqual(names.index(r["next"]), start + LIST_SCAN_MAX - 1, r)
                for name in r["names"]:
                    self.assertLessEqual(names.index(name), names.index(r["next"]), r)
                after = r["next"]
            self.assertFalse(replies[-1]["more"], replies)
            self.assertEqual(got, want)  # each once, in dense order
            self.assertEqual(replies[0]["names"], ["scan/0007", "scan/0100"])
            self.assertEqual(replies[0]["next"], names[LIST_SCAN_MAX - 1])
            self.assertIn({"op": "names", "names": [], "more": True, "id": "s1",
                           "next": names[2 * LIST_SCAN_MAX - 1]}, replies)

    def test_a_full_page_carries_next_equal_to_where_the_page_stopped(self):
        names = ["full/%03d" % i for i in range(300)]
        with Daemon("--mode", "snap") as d, d.client() as c:
            create_objects(c, names)
            self.assertTrue(harness.wait_until(lambda: c.stats()["objects"] == len(names)))
            r = c.handshake({"op": "list", "filter": "full/*", "id": 1})
            self.assertTrue(r["more"])
            self.assertEqual(r["next"], r["names"][-1])  # every entry matches: the last name
            # a client that pages with the last name instead of next (older orientctl) is served
            r2 = c.handshake({"op": "list", "filter": "full/*", "after": r["names"][-1], "id": 2})
            self.assertEqual(r2["names"][0], names[len(r["names"])])


class ProtocolExample(unittest.TestCase):
    def test_the_python_session_of_the_protocol_document_runs_as_written(self):
        import os
        import subprocess
        import sys
        path = os.path.join(harness.REPO, "docs", "PROTOCOL.md")
        with open(path, encoding="utf-8") as f:
            text = f.read()
        i = text.index("### Python (standard library only)")
        start = text.index("```python", i) + len("```python")
        code = text[start:text.index("```", start)]
        with Daemon() as d:
            code = code.replace('ADDR = ("127.0.0.1", 47800)', "ADDR = %r" % (d.addr,))
            p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                               timeout=30)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("demo/spinner", p.stdout)


if __name__ == "__main__":
    random.seed(4)
    unittest.main()
