"""tests/integration/test_federation.py: orientd daemons federated through NATS (--nats), each
test with its own nats-server (JetStream on, in a temporary directory) on loopback ports.

Three daemons converge on 1,000 objects updated through all of them, and a fourth that starts
late has every object before it says it is listening; conflicting writes converge to one
value; a daemon killed with SIGKILL resyncs when it comes back; a NATS outage of 5 s leaves every
daemon serving its own clients without a late tick, and they converge once NATS is back; in a
three-node NATS cluster the daemons of a node that dies move to another. Bad records published
by hand are counted and never applied.
"""
import math
import os
import subprocess
import sys
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from harness import ORIENTD, Daemon, wait_until  # noqa: E402
from natsfixture import NatsClient, NatsServer, cluster, free_port  # noqa: E402

N_OBJECTS = 1000
TICK_HZ = 100


def fed_daemon(url, *extra, **kw):
    """A federated daemon in snap mode (frames carry targets) at TICK_HZ."""
    return Daemon("--nats", url, "--mode", "snap", "--tick-hz", TICK_HZ, "--rate-limit", 0,
                  *extra, **kw)


def q_of(i, round_):
    """A unit quaternion for object i in round round_ (distinct for every pair)."""
    a = 0.001 * i + 0.5 * round_
    return [math.cos(a), math.sin(a) * 0.6, math.sin(a) * 0.8, 0.0]


def send_sets(client, sets, batch=400):
    """Sets {name: q} through one daemon, in acked batches."""
    items = [{"op": "set", "name": n, "q": q} for n, q in sets.items()]
    for i in range(0, len(items), batch):
        r = client.handshake({"op": "batch", "items": items[i:i + batch], "ack": True,
                              "id": "b%d" % i}, timeout=5.0)
        assert r is not None and r.get("op") == "ack" and r.get("applied") == len(
            items[i:i + batch]), r


def targets(client, names):
    """{name: target} by get, None for an unknown name."""
    out = {}
    for n in names:
        r = client.handshake({"op": "get", "name": n, "id": n}, timeout=2.0)
        assert r is not None, n
        out[n] = r.get("target") if r.get("op") == "object" else None
    return out


def close(a, b, eps=1e-9):
    return a is not None and b is not None and all(abs(x - y) <= eps for x, y in zip(a, b))


class World:
    """A subscriber's view: frames applied as they come, on a thread of its own. Given a state to
    expect (expect), it notes when the first frame that makes the view match it arrived, so that
    a convergence time is the daemons', not the test's polling."""

    def __init__(self, daemon):
        self.c = daemon.client()
        r = self.c.subscribe(hz=TICK_HZ)
        assert r is not None and r.get("op") == "subscribed", r
        self.objects = {}
        self.want, self.matched_at = None, None
        self.lock = threading.Lock()
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        renewed = time.monotonic()
        while self.running:
            for f in self.c.frames(n=1, timeout=0.2):
                arrived = time.monotonic()
                with self.lock:
                    if f.full:
                        self.objects = dict(f.objects)
                    else:
                        self.objects.update(f.objects)
                    for n in f.removed:
                        self.objects.pop(n, None)
                    if self.want is not None and self.matched_at is None and \
                            self._matches(self.want):
                        self.matched_at = arrived
            if time.monotonic() - renewed > 3:
                self.c.send({"op": "subscribe", "hz": TICK_HZ})  # renew (proven already)
                renewed = time.monotonic()

    def _matches(self, want):
        return len(self.objects) == len(want) and all(
            close(self.objects.get(n), q) for n, q in want.items())

    def matches(self, want):
        with self.lock:
            return self._matches(want)

    def expect(self, want):
        with self.lock:
            self.want, self.matched_at = dict(want), None

    def close(self):
        self.running = False
        self.thread.join(2)
        self.c.close()


def fed_stats(daemon):
    with daemon.client() as c:
        return c.stats()["federation"]


class ThreeDaemons(unittest.TestCase):
    def setUp(self):
        self.nats = NatsServer()
        self.daemons = [fed_daemon(self.nats.url) for _ in range(3)]

    def tearDown(self):
        for d in self.daemons:
            d.stop()
        self.nats.close()

    def test_every_subscriber_converges_and_a_late_daemon_loads_the_bucket(self):
        names = ["obj/%04d" % i for i in range(N_OBJECTS)]
        worlds = [World(d) for d in self.daemons]
        clients = [d.client() for d in self.daemons]
        try:
            rounds = 3
            want = {n: q_of(i, rounds - 1) for i, n in enumerate(names)}  # the last round's
            for w in worlds:
                w.expect(want)  # only the last round's values match: no earlier state can
            for round_ in range(rounds):  # every object through every daemon, in turn
                for k, c in enumerate(clients):
                    part = {n: q_of(i, round_) for i, n in enumerate(names)
                            if i % 3 == (k + round_) % 3}
                    send_sets(c, part)
            last = time.monotonic()
            self.assertTrue(wait_until(lambda: all(w.matched_at for w in worlds), 10.0),
                            [fed_stats(d) for d in self.daemons])
            took = max(w.matched_at for w in worlds) - last  # when the frames arrived
            sys.stderr.write("converged %.1f ms after the last update\n" % (took * 1000))
            self.assertLess(took, 0.1)
            # the same target everywhere, as the daemons hold it (not only as frames show it)
            got = [targets(c, names) for c in clients]
            for n in names:
                self.assertTrue(close(got[0][n], want[n]) and got[0][n] == got[1][n] == got[2][n],
                                (n, got[0][n], got[1][n], got[2][n]))
            for d in self.daemons:
                s = fed_stats(d)
                self.assertTrue(s["connected"])
                self.assertEqual(s["peers"], 2)
                self.assertEqual(s["bad"], 0)
                self.assertEqual(s["publish_dropped"], 0)
            # a fourth daemon has every object by the time it says it listens
            with fed_daemon(self.nats.url) as late, late.client() as c:
                mine = targets(c, names)
                for n in names:
                    self.assertEqual(mine[n], got[0][n], n)
                s = c.stats()["federation"]
                self.assertEqual(s["resyncs"], 1)
                self.assertGreaterEqual(s["resync_records"], N_OBJECTS)
        finally:
            for w in worlds:
                w.close()
            for c in clients:
                c.close()

    def test_concurrent_conflicting_writes_converge_to_one_value(self):
        names = ["clash/%03d" % i for i in range(300)]
        a, b = self.daemons[0].client(), self.daemons[1].client()
        try:
            def write(c, round_):
                for r in range(5):
                    send_sets(c, {n: q_of(i, round_ + 2 * r) for i, n in enumerate(names)})
            ta = threading.Thread(target=write, args=(a, 0))
            tb = threading.Thread(target=write, args=(b, 1))
            ta.start()
            tb.start()
            ta.join()
            tb.join()

            def same():
                got = [targets(d.client(), names) for d in self.daemons]
                return all(got[0][n] is not None and got[0][n] == got[1][n] == got[2][n]
                           for n in names)
            self.assertTrue(wait_until(same, 10.0, 0.2))
        finally:
            a.close()
            b.close()
        older = sum(fed_stats(d)["older"] for d in self.daemons)
        sys.stderr.write("records that lost to a newer one: %d\n" % older)

    def test_deletes_reach_every_daemon_and_children_keep_their_world_pose(self):
        c = self.daemons[0].client()
        try:
            r = c.handshake({"op": "batch", "ack": True, "items": [
                {"op": "set", "name": "base", "q": [0.7071067811865476, 0, 0, 0.7071067811865476],
                 "p": [1, 0, 0]},
                {"op": "set", "name": "base/arm", "q": [1, 0, 0, 0], "p": [0, 1, 0],
                 "parent": "base"},
                {"op": "set", "name": "gone", "q": [1, 0, 0, 0]}]})
            self.assertEqual(r.get("applied"), 3, r)
            others = [d.client() for d in self.daemons[1:]]
            self.assertTrue(wait_until(lambda: all(
                targets(o, ["base/arm"])["base/arm"] is not None for o in others), 5.0, 0.05))
            self.assertEqual(c.handshake({"op": "delete", "name": "base", "id": 1})["op"], "ack")
            self.assertEqual(c.handshake({"op": "delete", "name": "gone", "id": 2})["op"], "ack")

            # a root now, at its world pose: turned 90 degrees with base, at base + (-1, 0, 0)
            mine = c.handshake({"op": "get", "name": "base/arm", "id": 4})
            self.assertIsNone(mine["parent"])
            self.assertTrue(close(mine["target"], [0.7071067811865476, 0, 0, 0.7071067811865476]))
            self.assertTrue(close(mine["target_p"], [0, 0, 0]), mine)

            def settled():
                for o in others:
                    t = targets(o, ["base", "gone"])
                    if t["base"] is not None or t["gone"] is not None:
                        return False
                    r = o.handshake({"op": "get", "name": "base/arm", "id": 3})
                    if r.get("parent") is not None or r["target"] != mine["target"] or \
                            r["target_p"] != mine["target_p"]:
                        return False
                return True
            self.assertTrue(wait_until(settled, 5.0, 0.05))
            for o in others:
                o.close()
        finally:
            c.close()

    def test_bad_records_are_counted_and_never_applied(self):
        nc = NatsClient(self.nats.url)
        try:
            for data in (b"not json", b'{"v":1}', b'{"v":2,"name":"x"}',
                         b'{"v":1,"name":"other","deleted":true,"ft":1,"origin":1,"oseq":1}',
                         b"\xff" * 100):
                nc.pub("$KV.orient.x", data)
            nc.flush()
        finally:
            nc.close()
        for d in self.daemons:
            self.assertTrue(wait_until(lambda: fed_stats(d)["bad"] >= 5, 5.0, 0.05))
            self.assertTrue(d.alive())
            with d.client() as c:
                self.assertIsNone(targets(c, ["x"])["x"])


class Startup(unittest.TestCase):
    def test_no_nats_at_start_or_a_missing_credentials_file_is_a_clear_exit(self):
        cases = [(["--nats", "nats://127.0.0.1:%d" % free_port()], "federation: NATS at"),
                 (["--nats", "nats://127.0.0.1:%d" % free_port(), "--nats-creds",
                   "/nonexistent/orient.creds"], "--nats-creds /nonexistent/orient.creds")]
        for args, says in cases:
            p = subprocess.run([ORIENTD, "--port", "0"] + args, capture_output=True, text=True,
                               timeout=30)
            self.assertEqual(p.returncode, 1, p.stderr)
            self.assertIn(says, p.stderr)
            self.assertEqual(p.stdout, "")  # never said it was listening


class Failures(unittest.TestCase):
    def test_a_killed_daemon_resyncs_and_a_nats_outage_is_ridden_out(self):
        with NatsServer() as nats:
            # a holds at most 64 KiB while NATS is away: the rest is dropped, then republished
            a, b = fed_daemon(nats.url, "--nats-buffer", 65536), fed_daemon(nats.url)
            c = fed_daemon(nats.url)
            ca, cb = a.client(), b.client()
            try:
                names = ["k/%03d" % i for i in range(200)]
                send_sets(ca, {n: q_of(i, 0) for i, n in enumerate(names)})
                # kill -9 c, update meanwhile, start it again: it has everything at once
                c.proc.kill()
                c.proc.wait()
                send_sets(cb, {n: q_of(i, 1) for i, n in enumerate(names)})
                self.assertTrue(wait_until(
                    lambda: targets(ca, names[-1:])[names[-1]] == targets(cb, names[-1:])[
                        names[-1]], 5.0, 0.02))
                with fed_daemon(nats.url) as c2, c2.client() as cc:
                    self.assertEqual(targets(cc, names), targets(cb, names))

                # NATS away for 5 s: both keep serving their own clients, ticks on time
                nats.stop()
                self.assertTrue(wait_until(lambda: not fed_stats(a)["connected"], 5.0, 0.05))
                outage_end = time.monotonic() + 5.0
                round_ = 2
                while time.monotonic() < outage_end:
                    send_sets(ca, {n: q_of(i, round_) for i, n in enumerate(names[:100])})
                    send_sets(cb, {n: q_of(i, round_ + 1) for i, n in enumerate(names[100:])})
                    self.assertTrue(close(targets(ca, names[:1])[names[0]], q_of(0, round_)))
                    round_ += 2
                    time.sleep(0.25)
                during = [x.stats() for x in (ca, cb)]
                for s1 in during:  # no tick took longer than its period, outage included
                    self.assertLess(s1["tick_us"]["max"], 1e6 / TICK_HZ, s1["tick_us"])
                    self.assertFalse(s1["federation"]["connected"])
                nats.start()

                def converged():
                    ta, tb = targets(ca, names), targets(cb, names)
                    return all(ta[n] is not None and ta[n] == tb[n] for n in names)
                self.assertTrue(wait_until(converged, 15.0, 0.2),
                                [fed_stats(a), fed_stats(b)])
                final = targets(ca, names)
                for i, n in enumerate(names[:100]):
                    self.assertTrue(close(final[n], q_of(i, round_ - 2)), n)
                for i, n in enumerate(names[100:]):
                    self.assertTrue(close(final[n], q_of(i, round_ - 1)), n)
                for x in (a, b):
                    s = fed_stats(x)
                    self.assertTrue(s["connected"])
                    self.assertGreaterEqual(s["resyncs"], 2)
                s = fed_stats(a)
                self.assertGreater(s["publish_dropped"], 0)
                self.assertGreater(s["republished"], 0)
            finally:
                ca.close()
                cb.close()
                a.stop()
                b.stop()

    def test_daemons_move_to_another_node_when_theirs_dies(self):
        nodes = cluster(3)
        try:
            ds = [fed_daemon(n.url, "--nats-replicas", 3, ready_timeout=30.0) for n in nodes]
            cs = [d.client() for d in ds]
            try:
                names = ["c/%03d" % i for i in range(100)]
                send_sets(cs[0], {n: q_of(i, 0) for i, n in enumerate(names)})
                self.assertTrue(wait_until(
                    lambda: targets(cs[2], names[-1:])[names[-1]] is not None, 10.0, 0.05))
                nodes[0].kill()
                # daemon 0 reconnects to another node and reads the bucket again there (the
                # bucket's leader may have been on the dead node: JetStream elects another)
                self.assertTrue(wait_until(lambda: fed_stats(ds[0])["connected"] and
                                           fed_stats(ds[0])["resyncs"] >= 2, 40.0, 0.1),
                                fed_stats(ds[0]))
                send_sets(cs[0], {n: q_of(i, 1) for i, n in enumerate(names)})
                send_sets(cs[1], {n: q_of(i, 2) for i, n in enumerate(names[:50])})

                def converged():
                    got = [targets(c, names) for c in cs]
                    return all(got[0][n] is not None and got[0][n] == got[1][n] == got[2][n]
                               for n in names)
                self.assertTrue(wait_until(converged, 20.0, 0.2),
                                [fed_stats(d) for d in ds])
            finally:
                for c in cs:
                    c.close()
                for d in ds:
                    d.stop()
        finally:
            for n in nodes:
                n.close()


if __name__ == "__main__":
    unittest.main()
