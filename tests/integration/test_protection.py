"""Protection: the codec's malformed-datagram table over UDP, the 3x amplification limit for
every op, stale seq and wrap-around, the per-source rate limit, and garbage in general."""
import collections
import json
import random
import time
import unittest

import harness
from harness import Daemon

UDP_MAX = 65507  # an IPv4 UDP datagram carries at most this much


def min_error_len(code):
    return len(json.dumps({"op": "error", "code": code}, separators=(",", ":")))


class Malformed(unittest.TestCase):
    def test_each_malformed_datagram_gets_its_error_code_and_ping_still_answers(self):
        cases = harness.load_malformed()
        self.assertGreaterEqual(len(cases), 60)
        with Daemon("--max-request", "4096") as d, d.client() as c:
            before = c.stats()["rejected"]
            want = collections.Counter()
            answered = 0
            for i, (code, desc, data) in enumerate(cases):
                data = data[:UDP_MAX]
                sent = c.send(data)
                want[code] += 1
                if min_error_len(code) <= harness.AMPLIFICATION * sent:
                    r = c.recv_json(2.0)
                    self.assertIsNotNone(r, desc)
                    if r["op"] == "ack" and "failed" in r:  # a batch of one bad item
                        self.assertEqual((r["applied"], r["failed"]), (0, [[0, code]]), desc)
                    else:
                        self.assertEqual((r["op"], r["code"]), ("error", code), desc)
                    answered += 1
                else:
                    got = c.recv(0.05)
                    self.assertIsNone(got, "%s: an answer beyond 3x the request" % desc)
                p = c.request({"op": "ping", "id": i}, 2.0)
                self.assertEqual(p and p["op"], "pong", "no pong after " + desc)
            after = c.stats()["rejected"]
            for code, n in want.items():
                self.assertEqual(after[code] - before[code], n, code)
            self.assertGreater(answered, len(cases) * 3 // 4)

    def test_the_daemon_keeps_serving_after_random_garbage(self):
        rng = random.Random(1234)
        seeds = [b'{"op":"set","name":"a","q":[1,0,0,0]}', b'{"op":"subscribe","hz":5}',
                 b'{"op":"list","filter":["*"],"after":"a"}']
        with Daemon() as d, d.client() as c:
            for _ in range(2000):
                if rng.random() < 0.5:
                    b = bytearray(rng.choice(seeds))
                    for _ in range(rng.randint(1, 4)):
                        b[rng.randrange(len(b))] = rng.randrange(256)
                else:
                    b = bytes(rng.randrange(256) for _ in range(rng.randint(0, 64)))
                c.send(bytes(b))
            c.drain(0.1)
            self.assertEqual(c.request({"op": "ping", "id": 1}, 2.0)["op"], "pong")
            self.assertTrue(d.alive())


class Amplification(unittest.TestCase):
    def test_bytes_to_an_unvalidated_source_never_exceed_3x_what_it_sent_for_every_op(self):
        names = ["amp/%03d-%s" % (i, "n" * 40) for i in range(100)]
        requests = [
            {"op": "set", "name": "amp/000", "q": [1, 0, 0, 0], "ack": True},
            {"op": "set", "name": "x", "q": [1, 0, 0, 0], "ack": True, "seq": 1},
            {"op": "rotate", "name": "x", "axis": [0, 0, 1], "angle": 1, "ack": True},
            {"op": "get", "name": names[0]},
            {"op": "get", "name": "x", "id": "a-long-id-of-32-bytes-0123456789"},
            {"op": "get", "name": "nope"},
            {"op": "list"},
            {"op": "list", "filter": "amp/*"},
            {"op": "delete", "name": "x"},
            {"op": "delete", "name": "nope"},
            {"op": "stats"},
            {"op": "ping"},
            {"op": "ping", "id": 1},
            {"op": "subscribe"},
            {"op": "subscribe", "filter": ["*"], "hz": 10},
            {"op": "subscribe", "cookie": "00" * 16},
            {"op": "unsubscribe"},
            {"op": "nope"},
            b"{}",
            b"x",
            b"",
        ]
        seen = set()
        with Daemon("--mode", "snap") as d:
            with d.client() as setup:
                for n in names:
                    setup.send({"op": "set", "name": n, "q": [1, 0, 0, 0]})
                harness.wait_until(lambda: setup.stats()["objects"] == len(names))
            for req in requests:
                with d.client() as c:
                    sent = c.send(req)
                    got = c.recv(0.3)
                    while got is not None:
                        r, raw = got
                        self.assertLessEqual(len(raw), harness.AMPLIFICATION * sent, "%r -> %r" % (req, raw))
                        seen.add(r["op"] if r else None)
                        got = c.recv(0.05)
                    self.assertLessEqual(c.recv_bytes, harness.AMPLIFICATION * c.sent_bytes, req)
        # the answers that fit were given, the rest challenged
        self.assertTrue({"ack", "error", "pong", "challenge"} <= seen, seen)


class Seq(unittest.TestCase):
    def test_stale_seq_is_dropped_and_wrap_around_is_accepted(self):
        with Daemon("--mode", "snap") as d, d.client() as c, d.client() as other:
            def put(cl, seq, w, ack=True, name="s"):
                q = [w, (1 - w * w) ** 0.5, 0, 0]
                return cl.request({"op": "set", "name": name, "q": q, "seq": seq, "ack": ack,
                                   "id": seq}, 1.0 if ack else 0.05)

            def target(name="s"):
                return c.handshake({"op": "get", "name": name, "id": "g"})["target"][0]

            self.assertEqual(put(c, 10, 1.0), {"op": "ack", "id": 10, "seq": 10})
            self.assertEqual(put(c, 9, 0.5)["code"], "stale")
            self.assertEqual(put(c, 10, 0.5)["code"], "stale")
            self.assertIsNone(put(c, 8, 0.5, ack=False), "a silent sender gets no reply")
            self.assertAlmostEqual(target(), 1.0)
            # another source has its own seq
            self.assertEqual(put(other, 3, 0.9)["op"], "ack")
            self.assertAlmostEqual(target(), 0.9)
            # wrap-around: after 0xFFFFFFFE, 0xFFFFFFFF then 0 then 1 are newer (RFC 1982);
            # then 0xFFFFFFFF is stale, and so is 0x80000001, exactly 2^31 from 1 (undefined in
            # the RFC, stale here)
            self.assertEqual(put(c, 0xFFFFFFFE, 0.9, name="w")["op"], "ack")
            self.assertEqual(put(c, 0xFFFFFFFF, 0.8, name="w")["op"], "ack")
            self.assertEqual(put(c, 0, 0.7, name="w")["op"], "ack")
            self.assertEqual(put(c, 1, 0.6, name="w")["op"], "ack")
            self.assertEqual(put(c, 0xFFFFFFFF, 0.1, name="w")["code"], "stale")
            self.assertEqual(put(c, 0x80000001, 0.1, name="w")["code"], "stale")
            self.assertAlmostEqual(target("w"), 0.6)
            st = c.stats()
            self.assertEqual(st["stale"], 5)
            self.assertEqual(st["rejected"]["stale"], 5)


class RateLimit(unittest.TestCase):
    def test_the_rate_limit_engages_with_one_error_a_second_and_releases(self):
        rate = 50
        with Daemon("--rate-limit", str(rate)) as d, d.client() as c:
            def burst(n):
                for i in range(n):
                    c.send({"op": "ping", "id": i})
                pongs = errors = 0
                while True:
                    got = c.recv_json(0.1)
                    if got is None:
                        return pongs, errors
                    if got["op"] == "pong":
                        pongs += 1
                    elif got.get("code") == "rate_limited":
                        errors += 1

            t0 = time.monotonic()
            pongs, errors = burst(300)
            self.assertLessEqual(pongs, rate + 10)  # the burst is one second's worth
            self.assertGreaterEqual(pongs, rate - 1)
            self.assertEqual(errors, 1)
            pongs2, errors2 = burst(100)
            if time.monotonic() - t0 < 0.9:
                self.assertEqual(errors2, 0, "a second rate_limited error within a second")
            self.assertLess(pongs2, 100)
            # released: the bucket refills at `rate` tokens a second
            self.assertTrue(harness.wait_until(
                lambda: (c.request({"op": "ping", "id": "after"}, 0.05) or {}).get("op") == "pong",
                3))
            # another source is not limited by this one's bucket
            with d.client() as other:
                self.assertEqual(other.request({"op": "ping", "id": 1})["op"], "pong")
                st = other.stats()
            self.assertGreaterEqual(st["rate_limited"], 300 - rate - 10)


if __name__ == "__main__":
    unittest.main()
