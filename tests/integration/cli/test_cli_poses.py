"""orientctl's poses and transform tree against a real orientd: set --pos/--parent/--detach and
rotate --translate (in the parent's frame and --local) checked through get's local and world
poses, which the tests compute from the poses they set; tf once, --follow and --json against the
expected relative pose; tree's indentation and order, objects whose parent its GLOB does not
match, and a frame in several parts; the daemon's errors for a tree that cannot be (a cycle, an
unknown parent) and what -v and --json say of an update."""
import json
import math
import re
import signal
import unittest

import clitest
from clitest import Background, close, compose, floats, parse_keys, qrotate, relative, run
from harness import Daemon, axis_angle, qangle, qconj, wait_until

EPS_Q = 1e-8  # get and lookup write quaternions with 10 decimals
EPS_P = 1e-9  # and positions with 17 significant digits (frames: 9 decimals)
Z90 = axis_angle([0, 0, 1], math.pi / 2)
X90 = axis_angle([1, 0, 0], math.pi / 2)
ID = [1, 0, 0, 0]


class Base(unittest.TestCase):
    DAEMON_ARGS = ("--mode", "snap")

    @classmethod
    def setUpClass(cls):
        cls.d = Daemon(*cls.DAEMON_ARGS)
        cls.c = cls.d.client()

    @classmethod
    def tearDownClass(cls):
        cls.c.close()
        cls.d.stop()

    def ctl(self, *args, **kw):
        r = run("-p", self.d.port, *args, **kw)
        clitest.check_clean(self, r.err)
        return r

    def ok(self, *args, **kw):
        r = self.ctl(*args, **kw)
        self.assertEqual(r.rc, 0, (args, r))
        return r

    def get(self, name):
        return parse_keys(self.ok("get", name).out)

    def local(self, name):
        k = self.get(name)
        return floats(k["q"]), floats(k["p"])

    def world(self, name):
        k = self.get(name)
        return floats(k["world_q"]), floats(k["world_p"])

    def assert_pose(self, got, want, what=""):
        self.assertLess(qangle(got[0], want[0]), EPS_Q, (what, got, want))
        self.assertTrue(close(got[1], want[1], EPS_P), (what, got, want))


class Updates(Base):
    # ---- set --------------------------------------------------------------------------------

    def test_set_with_pos_and_parent_gives_get_the_composed_world_pose(self):
        base = (Z90, [1, 2, 3])
        r = self.ok("set", "sp/base", "--axis-angle", "0", "0", "1", "90", "--deg", "--pos",
                    "1", "2", "3")
        self.assertEqual((r.out, r.err), ("", ""))
        arm = (axis_angle([1, 0, 0], 0.3), [0.5, -1, 0])
        r = self.ok("set", "sp/base/arm", "--parent", "sp/base", "--pos", "0.5", "-1", "0",
                    "--rotvec", "0.3", "0", "0")
        self.assertEqual((r.out, r.err), ("", ""))
        k = self.get("sp/base/arm")
        # a new object under a parent: its pose as sent is the local one, in the parent's frame
        self.assert_pose((floats(k["q"]), floats(k["p"])), arm, "local")
        self.assert_pose((floats(k["target"]), floats(k["target_p"])), arm, "target")
        self.assert_pose((floats(k["world_q"]), floats(k["world_p"])), compose(base, arm),
                         "world")
        self.assertEqual(k["parent"], ["sp/base"])
        self.assertEqual(k["children"], ["0"])
        self.assertEqual(floats(k["omega"]) + floats(k["vel"]), [0] * 6)  # snap: settled
        axis, angle = floats(k["world_q.axis"][:3]), float(k["world_q.axis"][3])
        self.assertLess(qangle(axis_angle(axis, angle), compose(base, arm)[0]), 1e-7)
        b = self.get("sp/base")
        self.assertEqual(b["parent"], ["-"])
        self.assertEqual(b["children"], ["1"])
        self.assert_pose((floats(b["world_q"]), floats(b["world_p"])), base, "root")

    def test_get_shows_euler_angles_of_the_world_orientation_too(self):
        self.ok("set", "ge/p", "--euler", "30", "0", "0", "--deg")
        self.ok("set", "ge/c", "--parent", "ge/p", "--euler", "15", "0", "0", "--deg")
        k = parse_keys(self.ok("get", "ge/c", "--euler", "ZYX", "--deg").out)
        self.assertEqual(k["world_q.euler"][0], "ZYX")
        self.assertAlmostEqual(float(k["world_q.euler"][1]), 45, places=6)
        self.assertAlmostEqual(float(k["q.euler"][1]), 15, places=6)
        self.assertAlmostEqual(float(k["target.euler"][1]), 15, places=6)

    def test_a_position_alone_keeps_the_orientation(self):
        q = axis_angle([0, 1, 0], 0.4)
        self.ok("set", "po/a", "--rotvec", "0", "0.4", "0")
        self.ok("set", "po/a", "--pos", "-1", "-2", "-3")
        self.assert_pose(self.local("po/a"), (q, [-1, -2, -3]))
        self.ok("set", "po/new", "--pos", "4", "5", "6")  # a new one: at the identity
        self.assert_pose(self.local("po/new"), (ID, [4, 5, 6]))

    def test_attaching_an_existing_object_keeps_its_world_pose(self):
        parent = (Z90, [0, 0, 1])
        child = (X90, [2, 0, 0])
        self.ok("set", "at/p", "--quat", *Z90, "--pos", *parent[1])
        self.ok("set", "at/c", "--quat", *X90, "--pos", *child[1])
        self.ok("set", "at/c", "--parent", "at/p")
        self.assertEqual(self.get("at/c")["parent"], ["at/p"])
        self.assert_pose(self.world("at/c"), child, "world kept")
        self.assert_pose(self.local("at/c"), relative(parent, child), "local re-expressed")
        # the rest of an update that attaches is in the new parent's frame: the position, while
        # the orientation it does not give stays the world's (identity), re-expressed
        self.ok("set", "at/d", "--pos", "9", "9", "9")
        self.ok("set", "at/d", "--parent", "at/p", "--pos", "1", "0", "0")
        self.assert_pose(self.local("at/d"), (qconj(Z90), [1, 0, 0]))
        self.assert_pose(self.world("at/d"), (ID, compose(parent, (ID, [1, 0, 0]))[1]))

    def test_detach_makes_a_root_that_keeps_its_world_pose(self):
        parent = (Z90, [1, 1, 0])
        self.ok("set", "de/p", "--quat", *Z90, "--pos", *parent[1])
        self.ok("set", "de/c", "--parent", "de/p", "--pos", "1", "0", "0")
        world = compose(parent, (ID, [1, 0, 0]))
        self.assert_pose(self.world("de/c"), world)
        self.ok("set", "de/c", "--detach")
        k = self.get("de/c")
        self.assertEqual(k["parent"], ["-"])
        self.assert_pose((floats(k["q"]), floats(k["p"])), world, "local = world")
        self.assert_pose((floats(k["world_q"]), floats(k["world_p"])), world, "world kept")
        self.assertEqual(self.get("de/p")["children"], ["0"])
        self.ok("rotate", "de/c", "--detach")  # a root detached again: nothing changes
        self.assert_pose(self.world("de/c"), world)

    # ---- rotate --translate -------------------------------------------------------------------

    def test_rotate_translate_moves_in_the_parents_frame_and_with_local_along_its_axes(self):
        parent = (Z90, [0, 0, 0])
        self.ok("set", "rt/p", "--quat", *Z90)
        for name in ("rt/p/w", "rt/p/l"):
            self.ok("set", name, "--parent", "rt/p", "--pos", "1", "0", "0", "--quat", *X90)
        r = self.ok("rotate", "rt/p/w", "--translate", "0", "1", "0")
        self.assertEqual(r.out, "")
        self.ok("rotate", "rt/p/l", "--translate", "0", "1", "0", "--local")
        # the parent's frame: p + dp; the object's own axes (x by 90 deg): p + rotate(q, dp)
        want_w = (X90, [1, 1, 0])
        want_l = (X90, [a + b for a, b in zip([1, 0, 0], qrotate(X90, [0, 1, 0]))])
        self.assertTrue(close(want_l[1], [1, 0, 1], 1e-12))
        self.assert_pose(self.local("rt/p/w"), want_w, "world dp")
        self.assert_pose(self.local("rt/p/l"), want_l, "local dp")
        self.assert_pose(self.world("rt/p/w"), compose(parent, want_w))
        self.assert_pose(self.world("rt/p/l"), compose(parent, want_l))

    def test_rotate_local_translates_along_the_axes_before_its_turn(self):
        self.ok("set", "rb/a", "--quat", *X90, "--pos", "0", "0", "0")
        self.ok("rotate", "rb/a", "--axis-angle", "0", "0", "1", "90", "--deg", "--translate",
                "0", "1", "0", "--local")
        q = clitest.harness.qmul(X90, Z90)
        self.assert_pose(self.local("rb/a"), (q, qrotate(X90, [0, 1, 0])))

    def test_rotate_of_an_unknown_name_starts_at_the_origin(self):
        self.ok("rotate", "rn/a", "--translate", "1", "2", "3")
        self.assert_pose(self.local("rn/a"), (ID, [1, 2, 3]))
        self.ok("rotate", "rn/a", "--translate", "-1", "0", "0.5")
        self.assert_pose(self.local("rn/a"), (ID, [0, 2, 3.5]))

    # ---- what an update says ----------------------------------------------------------------

    def test_v_confirms_what_was_sent_and_json_prints_the_ack(self):
        r = self.ok("-v", "set", "vv/a", "--pos", "1", "2", "3")
        self.assertIn("set vv/a p 1 2 3: acknowledged", r.err)
        self.assertNotIn(" q ", r.err)  # no orientation was sent
        r = self.ok("-v", "set", "vv/b", "--parent", "vv/a", "--quat", "1", "0", "0", "0")
        self.assertIn("set vv/b q 1 0 0 0 parent vv/a: acknowledged", r.err)
        r = self.ok("-v", "rotate", "vv/b", "--translate", "0", "0", "-1", "--local", "--detach")
        self.assertIn("rotate vv/b dp 0 0 -1 detached (local): acknowledged", r.err)
        ack = json.loads(self.ok("--json", "set", "vv/c", "--pos", "0", "0", "1", "--seq",
                                 "4").out)
        self.assertEqual((ack["op"], ack["seq"]), ("ack", 4))

    def test_get_json_prints_the_pose_fields_as_received(self):
        self.ok("set", "gj/p", "--pos", "1", "0", "0")
        self.ok("set", "gj/c", "--parent", "gj/p", "--pos", "0", "1", "0")
        g = json.loads(self.ok("--json", "get", "gj/c").out)
        self.assertEqual((g["parent"], g["p"], g["world_p"]), ("gj/p", [0, 1, 0], [1, 1, 0]))
        self.assertIsNone(json.loads(self.ok("--json", "get", "gj/p").out)["parent"])

    def test_a_cycle_and_an_unknown_parent_are_the_daemons_errors_exit_1(self):
        self.ok("set", "cy/a", "--pos", "0", "0", "0")
        self.ok("set", "cy/b", "--parent", "cy/a")
        for args in (["set", "cy/a", "--parent", "cy/b"], ["set", "cy/a", "--parent", "cy/a"],
                     ["rotate", "cy/a", "--parent", "cy/b", "--translate", "1", "0", "0"]):
            r = self.ctl(*args)
            self.assertEqual(r.rc, 1, (args, r))
            self.assertIn("cycle", r.err, args)
        self.assertEqual(self.get("cy/a")["parent"], ["-"])
        self.assertEqual(self.local("cy/a")[1], [0, 0, 0])  # nothing of it applied
        r = self.ctl("set", "cy/x", "--parent", "no/such", "--pos", "1", "1", "1")
        self.assertEqual(r.rc, 1, r)
        self.assertIn("unknown_name", r.err)
        self.assertEqual(self.ctl("get", "cy/x").rc, 1)  # not created


class Tf(Base):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.base = (Z90, [1, 0, 0])
        cls.arm_local = (X90, [0, 2, 0])
        cls.other = (axis_angle([0, 1, 0], -0.7), [0, 0, 5])
        for name, parent, (q, p) in (("tf/base", None, cls.base),
                                     ("tf/base/arm", "tf/base", cls.arm_local),
                                     ("tf/other", None, cls.other)):
            msg = {"op": "set", "name": name, "q": q, "p": p, "ack": True, "id": name}
            if parent:
                msg["parent"] = parent
            assert cls.c.request(msg)["op"] == "ack"
        cls.arm = compose(cls.base, cls.arm_local)

    def test_tf_prints_the_pose_of_to_in_the_frame_of_from(self):
        r = self.ok("tf", "tf/other", "tf/base/arm", "--euler", "ZYX", "--deg")
        k = parse_keys(r.out)
        self.assertEqual(list(k), ["from", "to", "q", "q.axis", "q.euler", "p", "t"])
        self.assertEqual((k["from"], k["to"]), (["tf/other"], ["tf/base/arm"]))
        want = relative(self.other, self.arm)
        self.assert_pose((floats(k["q"]), floats(k["p"])), want)
        axis, angle = floats(k["q.axis"][:3]), math.radians(float(k["q.axis"][3]))
        self.assertLess(qangle(axis_angle(axis, angle), want[0]), 1e-7)
        self.assertLess(qangle(clitest.euler_to_quat(
            "ZYX", [math.radians(a) for a in floats(k["q.euler"][1:])]), want[0]), 1e-7)
        self.assertGreater(float(k["t"][0]), 0)
        # a point of the arm's frame, mapped into other's frame by (q, p): the same world point
        x = [0.3, -0.2, 1.5]
        in_other = [a + b for a, b in zip(qrotate(floats(k["q"]), x), floats(k["p"]))]
        world = [a + b for a, b in zip(qrotate(self.other[0], in_other), self.other[1])]
        want_world = [a + b for a, b in zip(qrotate(self.arm[0], x), self.arm[1])]
        self.assertTrue(close(world, want_world, 1e-8), (world, want_world))

    def test_tf_of_a_child_in_its_parents_frame_is_its_local_pose(self):
        k = parse_keys(self.ok("tf", "tf/base", "tf/base/arm").out)
        self.assert_pose((floats(k["q"]), floats(k["p"])), self.arm_local)
        self.assertNotIn("q.euler", k)
        k = parse_keys(self.ok("tf", "tf/other", "tf/other").out)
        self.assert_pose((floats(k["q"]), floats(k["p"])), (ID, [0, 0, 0]))

    def test_tf_json_prints_the_reply_and_an_unknown_name_exits_1(self):
        j = json.loads(self.ok("--json", "tf", "tf/base", "tf/other").out)
        self.assertEqual((j["op"], j["from"], j["to"]), ("transform", "tf/base", "tf/other"))
        self.assert_pose((j["q"], j["p"]), relative(self.base, self.other))
        for args in (["tf", "tf/base", "no/such"], ["tf", "no/such", "tf/base"],
                     ["tf", "no/such", "tf/base", "--follow"]):
            r = self.ctl(*args)
            self.assertEqual((r.rc, r.out), (1, ""), (args, r))
            self.assertIn("unknown_name", r.err, args)

    def test_tf_follow_prints_count_aligned_lines_at_its_rate(self):
        r = self.ok("tf", "tf/other", "tf/base/arm", "--follow", "--hz", "20", "--count", "5")
        lines = r.lines()
        self.assertEqual(len(lines), 5, r)
        want = relative(self.other, self.arm)
        ts = []
        for l in lines:
            v = floats(l.split())
            self.assertEqual(len(v), 8, l)
            ts.append(v[0])
            self.assert_pose((v[1:5], v[5:8]), want)
        self.assertEqual(ts, sorted(set(ts)))
        self.assertGreaterEqual(ts[-1] - ts[0], 0.15)  # 4 periods of 50 ms, timer slack allowed
        self.assertGreaterEqual(r.elapsed, 0.15)
        starts = {len(l) - len(l.lstrip()) for l in lines}
        self.assertEqual(starts, {0})
        # every number starts in the same column on every line (aligned like watch)
        cols = [[m.start() for m in re.finditer(r"(?<= )-|(?<=  )\d", l)] for l in lines]
        self.assertEqual(len({tuple(c) for c in cols}), 1, lines)

    def test_tf_follow_with_euler_json_duration_and_ctrl_c(self):
        r = self.ok("tf", "tf/base", "tf/other", "-f", "-c", "2", "--euler", "xyz", "--deg")
        self.assertEqual([len(l.split()) for l in r.lines()], [11, 11])
        r = self.ok("--json", "tf", "tf/base", "tf/other", "-f", "--hz", "50", "-c", "3")
        self.assertEqual([json.loads(l)["op"] for l in r.lines()], ["transform"] * 3)
        r = self.ok("tf", "tf/base", "tf/other", "-f", "--duration", "0.3")
        self.assertGreaterEqual(len(r.lines()), 1)
        self.assertLess(r.elapsed, 5)
        bg = Background("-p", self.d.port, "tf", "tf/base", "tf/other", "--follow")
        try:
            self.assertTrue(bg.read_lines(2, 5.0), "tf --follow printed nothing")
            bg.signal(signal.SIGINT)
            res = bg.finish()
        finally:
            bg.kill()
        self.assertEqual(res.rc, 0, res)
        clitest.check_clean(self, res.err)


class Tree(Base):
    def make(self, objects):
        """objects: [(name, parent or None, p)], set in the order given."""
        for name, parent, p in objects:
            msg = {"op": "set", "name": name, "p": p, "ack": True, "id": name[-30:]}
            if parent:
                msg["parent"] = parent
            self.assertEqual(self.c.request(msg)["op"], "ack", msg)

    def rows(self, out):
        """[(indent, name, [x, y, z], parent= or None)] of tree's lines."""
        rows = []
        for l in out.split("\n"):
            if l:
                m = re.match(r"^( *)(\S+) +(\S+) +(\S+) +(\S+)(?: +parent=(\S+))?$", l)
                self.assertTrue(m, "not a tree line: %r" % l)
                rows.append((len(m.group(1)), m.group(2), floats(m.group(3, 4, 5)), m.group(6)))
        return rows

    def test_tree_prints_roots_first_children_indented_under_their_parent_sorted(self):
        self.make([("tr/b", None, [0, 0, 1]), ("tr/a", None, [1, 0, 0]),
                   ("tr/a/zeta", "tr/a", [0, 1, 0]), ("tr/a/alpha", "tr/a", [0, 0, 2]),
                   ("tr/a/alpha/tip", "tr/a/alpha", [0.5, 0, -0.25])])
        r = self.ok("tree", "tr/*")
        self.assertEqual(self.rows(r.out), [
            (0, "tr/a", [1, 0, 0], None),
            (2, "tr/a/alpha", [0, 0, 2], None),
            (4, "tr/a/alpha/tip", [0.5, 0, -0.25], None),
            (2, "tr/a/zeta", [0, 1, 0], None),
            (0, "tr/b", [0, 0, 1], None)])
        # the numbers start in one column whatever the indentation
        starts = {re.match(r"^ *\S+ +", l).end() - (0 if l[re.match(r"^ *\S+ +", l).end()] ==
                                                       "-" else 1) for l in r.lines()}
        self.assertEqual(len(starts), 1, r.out)
        j = json.loads(self.ok("--json", "tree", "tr/*").out)
        self.assertEqual([(o["name"], o["parent"], o["depth"]) for o in j["objects"]], [
            ("tr/a", None, 0), ("tr/a/alpha", "tr/a", 1), ("tr/a/alpha/tip", "tr/a/alpha", 2),
            ("tr/a/zeta", "tr/a", 1), ("tr/b", None, 0)])
        self.assertEqual(j["objects"][2]["p"], [0.5, 0, -0.25])
        self.assertEqual(j["objects"][2]["q"], [1, 0, 0, 0])

    def test_an_object_whose_parent_the_glob_does_not_match_is_a_root_naming_it(self):
        self.make([("to/a", None, [0, 0, 0]), ("to/a/x", "to/a", [1, 0, 0]),
                   ("to/a/x/y", "to/a/x", [2, 0, 0]), ("to/a/w", "to/a", [3, 0, 0])])
        r = self.ok("tree", "to/a/*")
        self.assertEqual(self.rows(r.out), [
            (0, "to/a/w", [3, 0, 0], "to/a"),
            (0, "to/a/x", [1, 0, 0], "to/a"),
            (2, "to/a/x/y", [2, 0, 0], None)])
        j = json.loads(self.ok("--json", "tree", "to/a/x/y").out)
        self.assertEqual(j["objects"], [{"name": "to/a/x/y", "parent": "to/a/x", "depth": 0,
                                         "p": [2, 0, 0], "q": [1, 0, 0, 0]}])

    def test_tree_shows_the_local_pose_after_a_move_and_several_globs(self):
        self.make([("tm/p", None, [0, 0, 1]), ("tm/q", None, [5, 0, 0])])
        self.ok("set", "tm/q", "--parent", "tm/p")  # world kept: local = (5, 0, -1)
        self.assertEqual(self.rows(self.ok("tree", "tm/p", "tm/q").out),
                         [(0, "tm/p", [0, 0, 1], None), (2, "tm/q", [5, 0, -1], None)])

    def test_tree_of_nothing_prints_nothing_and_tree_unsubscribes(self):
        r = self.ok("-v", "tree", "nothing/*")
        self.assertEqual(r.out, "")
        self.assertIn("tree: 0 objects", r.err)
        self.assertTrue(wait_until(lambda: self.c.stats()["subscribers"] == 0, 3.0))


class TreeParts(unittest.TestCase):
    def test_a_tree_in_a_frame_of_several_parts_is_whole(self):
        with Daemon("--mode", "snap", "--payload-size", "1024") as d, d.client() as c:
            names = ["tp/%02d-%s" % (i, "x" * 50) for i in range(40)]
            for i, n in enumerate(names):
                msg = {"op": "set", "name": n, "p": [i, 0, 0], "ack": True, "id": i}
                if i % 4:
                    msg["parent"] = names[i - i % 4]
                self.assertEqual(c.request(msg)["op"], "ack")
            r = run("-p", d.port, "-v", "tree")
            clitest.check_clean(self, r.err)
            self.assertEqual(r.rc, 0, r)
            parts = int(re.search(r"\((\d+) parts\)", r.err).group(1))
            self.assertGreater(parts, 1, "one part only: collecting parts untested")
            lines = r.lines()
            self.assertEqual([l.split()[0] for l in lines], names)
            self.assertEqual([len(l) - len(l.lstrip()) for l in lines],
                             [0 if i % 4 == 0 else 2 for i in range(40)])


if __name__ == "__main__":
    unittest.main()
