"""The orient package without a daemon: its constants against proto/msg.h, signing against
PROTOCOL.md's worked example, padding, the checks made before sending, key files, Pose
mathematics (against scipy when it is installed), and Python 3.9 syntax."""
import ast
import importlib.util
import json
import math
import os
import re
import stat
import tempfile
import unittest

import support
import orient
from orient import protocol
from orient.pose import Pose, qmul

MSG_H = os.path.join(support.REPO, "proto", "msg.h")


def msg_h_define(name):
    with open(MSG_H, encoding="utf-8") as f:
        m = re.search(r"^#define %s\s+(\S+)" % name, f.read(), re.M)
    assert m, name
    return float(m.group(1)) if "." in m.group(1) else int(m.group(1))


class ConstantsMatchTheCodec(unittest.TestCase):
    def test_every_limit_is_the_one_proto_msg_h_compiles_in(self):
        for const, define in [("DEFAULT_PORT", "MSG_DEFAULT_PORT"), ("NAME_MAX", "MSG_NAME_MAX"),
                              ("GLOB_MAX", "MSG_GLOB_MAX"), ("FILTER_MAX", "MSG_FILTER_MAX"),
                              ("REQUEST_MAX", "MSG_REQUEST_MAX_DEFAULT"),
                              ("BATCH_MAX", "MSG_BATCH_MAX"), ("SEQ_MAX", "MSG_SEQ_MAX"),
                              ("HZ_MIN", "MSG_HZ_MIN"), ("HZ_MAX", "MSG_HZ_MAX"),
                              ("COOKIE_HEX_MAX", "MSG_COOKIE_HEX_MAX"),
                              ("PAD_MIN", "MSG_PAD_MIN"), ("AMPLIFICATION", "MSG_AMPLIFICATION"),
                              ("KEY_NAME_MAX", "MSG_KEY_NAME_MAX"), ("CTR_MAX", "MSG_CTR_MAX"),
                              ("TAU_MS_MAX", "MSG_TAU_MS_MAX"),
                              ("DELAY_MS_MAX", "MSG_DELAY_MS_MAX")]:
            self.assertEqual(getattr(protocol, const), msg_h_define(define), const)

    def test_the_error_codes_are_those_of_msg_errors_in_order(self):
        with open(MSG_H, encoding="utf-8") as f:
            text = f.read()
        table = text[text.index("#define MSG_ERRORS(X)"):]
        table = table[:table.index("\n\n")]
        codes = tuple(re.findall(r'X\(\w+, "(\w+)"', table))
        self.assertEqual(orient.ERROR_CODES, codes)

    def test_the_challenged_ops_are_those_of_msg_ops(self):
        with open(MSG_H, encoding="utf-8") as f:
            rows = re.findall(r'X\(\w+, "(\w+)", \w+, (true|false)\)', f.read())
        self.assertEqual(protocol.CHALLENGED_OPS, {op for op, ch in rows if ch == "true"})


class Signing(unittest.TestCase):
    SECRET = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f"

    def test_the_worked_example_of_protocol_md_gives_its_tag_byte_for_byte(self):
        key = protocol.Key("arm-controller", self.SECRET)
        sent = key.sign({"op": "set", "name": "arm/wrist", "q": [0.9238795325, 0, 0.3826834324, 0],
                         "seq": 17, "cookie": "9b1f0c7e5a3d4e2f8a6b1c0d2e3f4a5b"},
                        ctr=1765800000000001)
        with open(os.path.join(support.REPO, "docs", "PROTOCOL.md"), encoding="utf-8") as f:
            doc = re.search(r"^    sent:   (.*)$", f.read(), re.M).group(1)
        self.assertEqual(sent.decode(), doc)
        self.assertTrue(sent.endswith(b'"tag":"052b4e1f484018adeffc487724457f46"}'))

    def test_counters_are_microseconds_and_strictly_increase_even_within_one(self):
        import time
        before = time.time_ns() // 1000
        ctrs = [protocol.next_counter("ctr-test") for _ in range(2000)]
        self.assertEqual(ctrs, sorted(set(ctrs)))
        self.assertGreaterEqual(ctrs[0], before)
        self.assertLess(ctrs[-1], protocol.CTR_MAX)

    def test_a_key_never_prints_its_secret(self):
        key = protocol.Key("k", self.SECRET)
        self.assertNotIn(self.SECRET[:16], repr(key))

    def test_bad_key_names_and_secrets_are_refused(self):
        for name, secret in [("has space", self.SECRET), ("x" * 33, self.SECRET),
                             ("k", self.SECRET[:-2]), ("k", "zz" * 32), ("k", b"short")]:
            with self.assertRaises(ValueError, msg=(name, secret)):
                protocol.Key(name, secret)


class Padding(unittest.TestCase):
    def test_a_short_request_is_padded_to_48_bytes_exactly(self):
        for data in (b'{}', b'{"op":"get","name":"a","id":1}', b'{"op":"stats"}'):
            padded = protocol.pad(data)
            self.assertEqual(len(padded), protocol.PAD_MIN, data)
            self.assertIn(b'"pad":"', padded)
            self.assertIsInstance(__import__("json").loads(padded), dict)

    def test_a_request_long_enough_is_unchanged(self):
        data = b'{"op":"get","name":"a/long/enough/name/here/x","id":1}'
        self.assertGreaterEqual(len(data), 48)
        self.assertEqual(protocol.pad(data), data)


class ChecksBeforeSending(unittest.TestCase):
    """Each refusal has the daemon's code and sends nothing (a silent port sees nothing)."""

    @classmethod
    def setUpClass(cls):
        cls.silent = support.Silent()
        cls.c = orient.Client("127.0.0.1", cls.silent.port, timeout=0.2)

    @classmethod
    def tearDownClass(cls):
        cls.c.close()
        cls.silent.close()

    def assert_local(self, code, fn, *args, **kw):
        with self.assertRaises(orient.Error) as cm:
            fn(*args, **kw)
        self.assertEqual(cm.exception.code, code, cm.exception)
        self.assertTrue(cm.exception.local)
        self.assertEqual(self.silent.received(), [])

    def test_names(self):
        self.assert_local("bad_name", self.c.set, "has space", q=(1, 0, 0, 0))
        self.assert_local("bad_name", self.c.set, "x" * 65, q=(1, 0, 0, 0))
        self.assert_local("bad_name", self.c.set, "", q=(1, 0, 0, 0))
        self.assert_local("bad_type", self.c.get, 7)
        self.assert_local("bad_name", self.c.set, "a", q=(1, 0, 0, 0), parent="b c")
        self.assert_local("bad_name", self.c.lookup, "a", "b c")

    def test_numbers(self):
        self.assert_local("non_finite", self.c.set, "a", q=(math.nan, 0, 0, 1))
        self.assert_local("non_finite", self.c.set, "a", p=(math.inf, 0, 0))
        self.assert_local("non_finite", self.c.set, "a", p=(10 ** 400, 0, 0))
        self.assert_local("bad_type", self.c.set, "a", p=("1", 0, 0))
        self.assert_local("bad_type", self.c.set, "a", q=(True, 0, 0, 0))
        self.assert_local("bad_value", self.c.set, "a", p=(1, 2))
        self.assert_local("bad_type", self.c.set, "a", p=5)

    def test_orientations(self):
        self.assert_local("bad_orientation", self.c.set, "a", q=(1, 0, 0))
        self.assert_local("zero_quaternion", self.c.set, "a", q=(0, 0, 0, 1e-12))
        self.assert_local("bad_orientation", self.c.set, "a", q=(1, 0, 0, 0), rotvec=(0, 0, 1))
        self.assert_local("missing_field", self.c.set, "a", axis=(0, 0, 1))
        self.assert_local("missing_field", self.c.set, "a", euler=(0, 0, 1))
        self.assert_local("bad_order", self.c.set, "a", euler=(0, 0, 1), order="XyZ")
        self.assert_local("missing_field", self.c.set, "a")
        self.assert_local("missing_field", self.c.rotate, "a")

    def test_other_fields(self):
        self.assert_local("bad_value", self.c.set, "a", q=(1, 0, 0, 0), mode="smooth")
        self.assert_local("bad_value", self.c.set, "a", q=(1, 0, 0, 0), seq=-1)
        self.assert_local("bad_value", self.c.set, "a", q=(1, 0, 0, 0), seq=2 ** 32)
        self.assert_local("bad_type", self.c.set, "a", q=(1, 0, 0, 0), seq=1.5)
        self.assert_local("bad_value", self.c.rotate, "a", dq=(1, 0, 0, 0), frame="body")
        self.assert_local("bad_value", self.c.list, "has space")
        self.assert_local("bad_value", self.c.list, ["a*"] * 17)
        self.assert_local("bad_value", self.c.subscribe, hz=0.01)
        self.assert_local("bad_value", self.c.subscribe, space="body")

    def test_smoothing_settings(self):
        q = (1, 0, 0, 0)
        self.assert_local("bad_value", self.c.set, "a", q=q, tau_ms=-1)
        self.assert_local("bad_value", self.c.set, "a", q=q, tau_ms=3600000.5)
        self.assert_local("bad_type", self.c.set, "a", q=q, tau_ms="auto")  # the delay's only
        self.assert_local("bad_type", self.c.set, "a", q=q, tau_ms=True)
        self.assert_local("bad_type", self.c.set, "a", q=q, tau_ms=[5])
        self.assert_local("non_finite", self.c.set, "a", q=q, tau_ms=math.inf)
        self.assert_local("non_finite", self.c.rotate, "a", dq=q, delay_ms=math.nan)
        self.assert_local("bad_value", self.c.rotate, "a", dq=q, delay_ms=60000.001)
        self.assert_local("bad_value", self.c.rotate, "a", dq=q, delay_ms="Auto")
        self.assert_local("bad_value", self.c.batch().set, "a", q=q, delay_ms=-0.5)
        self.assert_local("bad_value", self.c.batch().rotate, "a", dq=q, tau_ms=10 ** 7)
        # settings alone are no update (the daemon's missing_field too)
        self.assert_local("missing_field", self.c.set, "a", tau_ms=5)
        self.assert_local("missing_field", self.c.rotate, "a", delay_ms="auto")

    def test_smoothing_settings_on_the_wire(self):
        # absent unless given; None is null; numbers go as the shortest JSON
        q = (1, 0, 0, 0)
        cases = [({}, {}), ({"tau_ms": 250.5}, {"tau_ms": 250.5}),
                 ({"tau_ms": 300.0, "delay_ms": "auto"}, {"tau_ms": 300, "delay_ms": "auto"}),
                 ({"tau_ms": None, "delay_ms": None}, {"tau_ms": None, "delay_ms": None}),
                 ({"tau_ms": -0.0, "delay_ms": 60000}, {"tau_ms": 0, "delay_ms": 60000}),
                 ({"delay_ms": orient.UNCHANGED}, {})]
        for kw, want in cases:
            for send in (lambda: self.c.set("a", q=q, **kw),
                         lambda: self.c.rotate("a", dq=q, **kw)):
                send()
                (raw,) = support.wait_until(self.silent.received, timeout=2)
                got = json.loads(raw)
                self.assertEqual({k: v for k, v in got.items() if k.endswith("_ms")}, want, kw)
                self.assertNotIn(b'_ms":-', raw)
        b = self.c.batch()
        b.set("a", q=q, tau_ms=7, delay_ms="auto")
        b.rotate("a", dq=q, tau_ms=None, seq=1)
        b.send()
        (raw,) = support.wait_until(self.silent.received, timeout=2)
        items = json.loads(raw)["items"]
        self.assertEqual([(i.get("tau_ms", "-"), i.get("delay_ms", "-")) for i in items],
                         [(7, "auto"), (None, "-")])

    def test_a_batch_item_too_large_for_the_request_limit_is_refused_and_kept(self):
        b = self.c.batch(max_bytes=256)
        b.set("a", q=(1, 0, 0, 0))
        b.set("b" * 64, q=(0.1234567890123, 0.1234567890123, 0.1234567890123, 0.5),
              p=(1.2345678901234567, 1.2345678901234567, 1.2345678901234567), t=12345.678901,
              parent="c" * 64)
        self.assert_local("too_large", b.send)
        self.assertEqual(len(b), 2)

    def test_an_exception_in_a_batch_block_sends_nothing(self):
        with self.assertRaises(RuntimeError):
            with self.c.batch() as b:
                b.set("a", q=(1, 0, 0, 0))
                raise RuntimeError("stop")
        self.assertEqual(self.silent.received(), [])
        self.assertIsNone(b.result)

    def test_a_batch_splits_at_4096_items_even_when_the_bytes_would_fit(self):
        b = orient.Batch(self.c, max_bytes=10 ** 7)
        for i in range(5000):
            b.delete("n/%d" % i)
        chunks = list(b._chunks(self.c._conn, b.items))
        self.assertEqual([len(c) for c in chunks], [4096, 904])

    def test_a_batch_splits_where_the_bytes_run_out_and_never_beyond(self):
        b = orient.Batch(self.c, max_bytes=1200, ack=True)
        for i in range(100):
            b.set("split/%03d" % i, q=(0.9238795325, 0, 0.3826834324, 0), p=(i, 0.5, -1),
                  seq=i)
        chunks = list(b._chunks(self.c._conn, b.items))
        self.assertGreater(len(chunks), 1)
        self.assertEqual(sum(chunks, []), b.items)
        for c in chunks:
            msg = {"op": "batch", "items": c, "ack": True, "id": 999999999999,
                   "cookie": "f" * 64}
            self.assertLessEqual(len(protocol.dumps(msg)), 1200)
        # each chunk but the last was full: the next item would not have fitted
        for c, nxt in zip(chunks, chunks[1:]):
            msg = {"op": "batch", "items": c + nxt[:1], "ack": True, "id": 999999999999,
                   "cookie": "f" * 64}
            self.assertGreater(len(protocol.dumps(msg)), 1200)


class KeyFiles(unittest.TestCase):
    SECRET = bytes(range(32))

    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.path = os.path.join(self.dir.name, "keys")

    def tearDown(self):
        self.dir.cleanup()

    def write(self, text, mode=0o600):
        return support.write_key_file(self.path, text, mode)

    def test_the_key_of_that_name_or_the_only_one(self):
        self.write("# a comment\n\n" + support.key_line("one", self.SECRET, "read:*")
                   + support.key_line("two", bytes(32), "write:a/*", "admin") + "  # end\n")
        k = protocol.load_key_file(self.path, "two")
        self.assertEqual((k.name, k.secret), ("two", bytes(32)))
        with self.assertRaisesRegex(orient.KeyFileError, "several keys"):
            protocol.load_key_file(self.path)
        with self.assertRaisesRegex(orient.KeyFileError, "no key of that name"):
            protocol.load_key_file(self.path, "three")
        self.write(support.key_line("only", self.SECRET, "admin"))
        self.assertEqual(protocol.load_key_file(self.path).secret, self.SECRET)

    def test_a_file_group_or_others_may_read_or_write_is_refused(self):
        for mode in (0o640, 0o604, 0o620, 0o602, 0o644, 0o666):
            self.write(support.key_line("k", self.SECRET, "admin"), mode)
            with self.assertRaisesRegex(orient.KeyFileError, "chmod 600", msg=oct(mode)):
                protocol.load_key_file(self.path)
            with self.assertRaises(orient.KeyFileError):
                orient.Client(key_file=self.path)
        self.write(support.key_line("k", self.SECRET, "admin"), 0o400)
        self.assertEqual(protocol.load_key_file(self.path).name, "k")

    def test_malformed_lines_name_the_file_and_line(self):
        good = support.key_line("k", self.SECRET, "admin")
        for line, why in [("k 0011 admin\n", "64 hex digits"),
                          ("bad/name %s admin\n" % self.SECRET.hex(), "the name"),
                          ("k %s\n" % self.SECRET.hex(), "at least one permission"),
                          ("k %s root\n" % self.SECRET.hex(), "read:GLOB"),
                          (good, "duplicate")]:
            self.write(good + line)
            with self.assertRaisesRegex(orient.KeyFileError, "keys:2: .*" + why, msg=line):
                protocol.load_key_file(self.path)

    def test_a_missing_file_or_a_directory(self):
        with self.assertRaises(orient.KeyFileError):
            protocol.load_key_file(self.path)
        with self.assertRaisesRegex(orient.KeyFileError, "not a regular file"):
            protocol.load_key_file(self.dir.name)

    def test_the_client_needs_a_file_or_a_secret_with_a_key_name(self):
        with self.assertRaises(ValueError):
            orient.Client(key="k")
        with self.assertRaises(ValueError):
            orient.Client(secret=self.SECRET)
        c = orient.Client(key="k", secret=self.SECRET.hex())
        self.assertEqual(c.key_name, "k")
        c.close()


class Poses(unittest.TestCase):
    def test_xyzw_round_trips_and_puts_the_scalar_last(self):
        q = (0.5, -0.5, 0.5, 0.5)
        self.assertEqual(orient.to_xyzw(q), (-0.5, 0.5, 0.5, 0.5))
        self.assertEqual(orient.from_xyzw(orient.to_xyzw(q)), q)
        self.assertEqual(Pose(q=q).xyzw, orient.to_xyzw(q))

    def test_as_matrix_rotates_and_translates_like_apply(self):
        s = math.sqrt(0.5)
        pose = Pose(q=(s, s, 0, 0), p=(1, 2, 3))     # 90 degrees about x
        m = pose.as_matrix()
        self.assertEqual(m[3], [0.0, 0.0, 0.0, 1.0])
        for v in [(1, 0, 0), (0, 1, 0), (0.3, -2, 5)]:
            by_matrix = [sum(m[r][c] * x for c, x in enumerate(v)) + m[r][3] for r in range(3)]
            for a, b in zip(by_matrix, pose.apply(v)):
                self.assertAlmostEqual(a, b, places=12)
        self.assertEqual([round(c, 12) for c in pose.apply((0, 1, 0))], [1.0, 2.0, 4.0])

    def test_composition_and_inverse_are_the_tree_rules(self):
        parent = Pose(q=(math.cos(0.4), 0, 0, math.sin(0.4)), p=(1, 0, 2), name="arm")
        local = Pose(q=(math.cos(0.1), math.sin(0.1), 0, 0), p=(0.5, 0.2, 0), name="hand")
        world = parent * local
        self.assertEqual(world.name, "hand")
        back = parent.inverse() * world
        for a, b in zip(back.q, local.q):
            self.assertAlmostEqual(a, b, places=12)
        for a, b in zip(back.p, local.p):
            self.assertAlmostEqual(a, b, places=12)
        self.assertEqual(world.q, tuple(c / math.sqrt(sum(x * x for x in world.q))
                                        for c in qmul(parent.q, local.q)))

    def test_poses_are_immutable_and_compare_by_value(self):
        a, b = Pose(q=(1, 0, 0, 0), name="x"), Pose(q=[1.0, 0, 0, 0], name="x")
        self.assertEqual(a, b)
        self.assertEqual(hash(a), hash(b))
        with self.assertRaises(AttributeError):
            a.q = (0, 1, 0, 0)
        self.assertEqual(repr(a), "Pose(name='x', q=(1.0, 0.0, 0.0, 0.0), p=(0.0, 0.0, 0.0))")

    @unittest.skipUnless(importlib.util.find_spec("scipy"), "scipy is not installed")
    def test_conventions_are_scipys_with_the_scalar_moved(self):
        from scipy.spatial.transform import Rotation
        import random
        rnd = random.Random(13)
        for _ in range(200):
            r = Rotation.from_rotvec([rnd.uniform(-3, 3) for _ in range(3)])
            pose = Pose(q=orient.from_xyzw(r.as_quat()), p=(1, -2, 0.5))
            m = pose.as_matrix()
            want = r.as_matrix()
            for i in range(3):
                for j in range(3):
                    self.assertAlmostEqual(m[i][j], want[i][j], places=12)
            v = [rnd.uniform(-1, 1) for _ in range(3)]
            for a, b in zip(pose.apply(v), r.apply(v) + [1, -2, 0.5]):
                self.assertAlmostEqual(a, b, places=12)
            r2 = Rotation.from_quat(pose.xyzw)
            self.assertLess((r2 * r.inv()).magnitude(), 1e-12)


class Python39(unittest.TestCase):
    def test_every_module_parses_as_python_3_9(self):
        pkg = os.path.join(support.PYTHON_DIR, "orient")
        files = [os.path.join(pkg, f) for f in os.listdir(pkg) if f.endswith(".py")]
        files += [os.path.join(support.HERE, f) for f in os.listdir(support.HERE)
                  if f.endswith(".py")]
        for path in files:
            with open(path, encoding="utf-8") as f:
                ast.parse(f.read(), path, feature_version=(3, 9))

    def test_the_package_needs_no_build_step(self):
        pkg = os.path.join(support.PYTHON_DIR, "orient")
        self.assertEqual(sorted(f for f in os.listdir(pkg) if not f.endswith(".py")
                                and f != "__pycache__"), [])
        self.assertTrue(stat.S_ISREG(os.stat(os.path.join(pkg, "__init__.py")).st_mode))


if __name__ == "__main__":
    unittest.main()
