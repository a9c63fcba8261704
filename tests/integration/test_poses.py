"""orientd's poses and transform tree over loopback: a 7-link arm whose world poses and lookups
match the composition computed here; reparenting and detaching keep world poses; cycles, the
depth limit and unknown parents are refused; deleting an inner link makes its children roots in
the same frame; a batch of 200 objects is one datagram for the rate limit; subscriptions in local
space carry parents, and with velocity the omega of a spin."""
import math
import random
import unittest

import harness
from harness import Daemon, axis_angle, pose_inv, pose_mul, qangle

LINKS = ["arm/%d" % i for i in range(7)]


def dist(a, b):
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))


def arm_poses(seed=7):
    """Local poses of a 7-link chain: each link turned about a random axis, offset 0.1..0.5 m."""
    rng = random.Random(seed)
    out = []
    for _ in LINKS:
        axis = [rng.uniform(-1, 1) for _ in range(3)]
        q = axis_angle(axis, rng.uniform(-math.pi, math.pi))
        p = [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(0.1, 0.5)]
        out.append((q, p))
    return out


def world_poses(local):
    out, w = [], None
    for pose in local:
        w = pose if w is None else pose_mul(w, pose)
        out.append(w)
    return out


class Tree(unittest.TestCase):
    def setUp(self):
        self.d = Daemon("--mode", "snap")
        self.c = self.d.client()

    def tearDown(self):
        self.c.close()
        self.d.stop()

    def set_arm(self, local):
        for i, (name, (q, p)) in enumerate(zip(LINKS, local)):
            m = {"op": "set", "name": name, "q": q, "p": p, "ack": True, "id": i}
            if i > 0:
                m["parent"] = LINKS[i - 1]
            self.assertEqual(self.c.request(m)["op"], "ack", name)

    def get(self, name):
        r = self.c.handshake({"op": "get", "name": name, "id": "g"})
        self.assertEqual(r["op"], "object", r)
        return r

    def test_world_poses_and_lookups_of_a_seven_link_arm(self):
        local = arm_poses()
        self.set_arm(local)
        world = world_poses(local)
        for name, (q, p) in zip(LINKS, world):
            r = self.get(name)
            self.assertLess(qangle(r["world_q"], q), 1e-9, name)
            self.assertLess(dist(r["world_p"], p), 1e-9, name)
        tip = self.get(LINKS[-1])
        self.assertEqual(tip["parent"], LINKS[-2])
        self.assertEqual(self.get(LINKS[0])["children"], 1)
        for a, b in [(0, 6), (6, 0), (2, 5), (3, 3)]:
            r = self.c.handshake({"op": "lookup", "from": LINKS[a], "to": LINKS[b], "id": "l"})
            self.assertEqual(r["op"], "transform", r)
            want = pose_mul(pose_inv(world[a]), world[b])
            self.assertLess(qangle(r["q"], want[0]), 1e-9)
            self.assertLess(dist(r["p"], want[1]), 1e-9)

    def test_reparenting_and_detaching_keep_the_world_pose(self):
        self.set_arm(arm_poses(11))
        before = {n: self.get(n) for n in LINKS}
        self.c.request({"op": "set", "name": "other", "q": axis_angle([1, 2, 3], 1.0),
                        "p": [4, 5, 6], "ack": True, "id": "o"})
        for m in [{"op": "set", "name": LINKS[3], "parent": "other"},
                  {"op": "set", "name": LINKS[3], "parent": None}]:
            r = self.c.request(dict(m, ack=True, id="m"))
            self.assertEqual(r["op"], "ack", r)
            for n in LINKS[3:]:  # the moved link and its subtree
                now = self.get(n)
                self.assertLess(qangle(now["world_q"], before[n]["world_q"]), 1e-9, n)
                self.assertLess(dist(now["world_p"], before[n]["world_p"]), 1e-9, n)
        self.assertIsNone(self.get(LINKS[3])["parent"])

    def test_cycles_the_depth_limit_and_unknown_parents_are_refused(self):
        self.set_arm(arm_poses())
        for name, parent in [(LINKS[0], LINKS[0]), (LINKS[0], LINKS[1]), (LINKS[0], LINKS[5])]:
            r = self.c.request({"op": "set", "name": name, "parent": parent, "ack": True, "id": 1})
            self.assertEqual(r.get("code"), "cycle", (name, parent))
        r = self.c.request({"op": "set", "name": "new", "parent": "nobody", "ack": True, "id": 2})
        self.assertEqual(r.get("code"), "unknown_name")
        self.assertEqual(self.c.handshake({"op": "get", "name": "new", "id": 3})["code"],
                         "unknown_name")
        chain = ["deep/%02d" % i for i in range(34)]  # a root and 33 descendants
        for i, n in enumerate(chain):
            m = {"op": "set", "name": n, "p": [0, 0, 1], "ack": True, "id": i}
            if i:
                m["parent"] = chain[i - 1]
            r = self.c.request(m)
            self.assertEqual(r.get("code") if i == 33 else r["op"],
                             "too_deep" if i == 33 else "ack", n)

    def test_deleting_an_inner_link_makes_its_children_roots_in_the_same_frame(self):
        self.set_arm(arm_poses(3))
        before = self.get(LINKS[4])
        self.assertEqual(self.c.subscribe(filter="arm/*")["op"], "subscribed")
        self.c.frames(n=1)  # the first, full
        self.assertEqual(self.c.request({"op": "delete", "name": LINKS[3], "id": "d"})["op"],
                         "ack")
        frames = self.c.frames(until=lambda f: LINKS[3] in f.removed, timeout=2.0)
        f = frames[-1]
        self.assertIn(LINKS[3], f.removed)
        e = f.entries[LINKS[4]]
        self.assertIsNone(e["parent"])  # a root now, said in the frame of the removal
        self.assertLess(qangle(e["q"], before["world_q"]), 1e-9)
        self.assertLess(dist(e["p"], before["world_p"]), 1e-8)  # frames: 9 decimals

    def test_local_space_frames_carry_every_parent(self):
        self.set_arm(arm_poses(5))
        r = self.c.subscribe(filter="arm/*", space="local")
        self.assertEqual(r["op"], "subscribed")
        f = self.c.frames(n=1)[0]
        self.assertTrue(f.full)
        for i, n in enumerate(LINKS):
            self.assertEqual(f.entries[n].get("parent"), LINKS[i - 1] if i else None, n)


class Batch(unittest.TestCase):
    def test_two_hundred_objects_in_one_datagram_take_one_rate_limit_token(self):
        # a burst of 2 datagrams per source: the batch takes one, a ping the other, and the
        # next ping is over the limit
        with Daemon("--rate-limit", "2", "--mode", "snap") as d, d.client() as c, \
                d.client() as viewer:
            items = [{"op": "set", "name": "p%03d/%s" % (i // 2, ("head", "hand")[i % 2]),
                      "q": axis_angle([0, 0, 1], 0.01 * i), "p": [i, 0, 1.7], "seq": 1}
                     for i in range(200)]
            r = c.request({"op": "batch", "items": items, "ack": True, "id": "b"})
            self.assertEqual((r["op"], r["applied"], r["failures"]), ("ack", 200, 0), r)
            self.assertEqual(c.request({"op": "ping", "id": "p1"})["op"], "pong")
            c.send({"op": "ping", "id": "p2"})
            self.assertEqual(c.recv_json()["code"], "rate_limited")
            self.assertEqual(viewer.subscribe()["op"], "subscribed")
            f = viewer.frames(n=1)[0]
            self.assertEqual(len(f.objects), 200)
            self.assertEqual(f.entries["p042/hand"]["p"], [85, 0, 1.7])
            with d.client() as fresh:  # a bucket of its own for the stats handshake
                st = fresh.stats()
            self.assertEqual((st["updates"]["set"], st["updates"]["batch_items"]), (200, 200))
            self.assertEqual(st["rate_limited"], 1)


class Velocity(unittest.TestCase):
    def test_a_spin_gives_its_angular_velocity_in_frames_that_ask_for_it(self):
        with Daemon("--tick-hz", "100", "--smoothing-ms", "20") as d, d.client() as c, \
                d.client() as viewer:
            self.assertEqual(viewer.subscribe(velocity=True)["op"], "subscribed")
            rate, t0 = 1.5, harness.time.monotonic()
            seen = []  # (time, entry) of every frame entry with omega
            while harness.time.monotonic() - t0 < 1.2:
                t = harness.time.monotonic() - t0
                c.send({"op": "set", "name": "spin", "q": axis_angle([0, 0, 1], rate * t)})
                for f in viewer.frames(duration=0.01):
                    if "spin" in f.entries and "omega" in f.entries["spin"]:
                        seen.append((harness.time.monotonic() - t0, f.entries["spin"]))
            late = [e for at, e in seen if at > 0.6]  # past the smoothing's start
            self.assertGreater(len(late), 5, seen[-3:])
            # The sender's pace is the test's own loop, and a stall of it (a loaded machine, the
            # sanitizer build) shows in the frames after it: the median over half a second
            # says the rate, a single frame need not.
            spin = sorted(e["omega"][2] for e in late)[len(late) // 2]
            self.assertLess(abs(spin - rate), 0.25 * rate, late[-3:])
            for e in late:
                self.assertLess(math.hypot(e["omega"][0], e["omega"][1]), 1e-6, e)


if __name__ == "__main__":
    unittest.main()
