"""orientctl's request/reply commands against a real orientd: set, rotate, get, list, delete,
stats, ping and send, in human and --json form; an object's own smoothing (set/rotate --tau-ms
and --delay-ms) and the smoothing get shows in effect; the exit statuses 0, 1 and 3; the cookie
handshake done transparently; IPv6, host names and $ORIENT_HOST/$ORIENT_PORT; a timeout that
expires at once never hangs; monitor of a daemon without objects."""
import json
import math
import os
import re
import socket
import subprocess
import tempfile
import time
import unittest

import clitest
from clitest import Silent, euler_to_quat, floats, free_port, parse_keys, run
from harness import Daemon, axis_angle, qangle, qmul, qnormalize

EPS = 1e-8  # the daemon writes quaternions with 10 decimals


class Commands(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = Daemon("--mode", "snap", "--payload-size", "1024")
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

    def target(self, name):
        g = self.c.handshake({"op": "get", "name": name, "id": "t-" + name})
        self.assertEqual(g["op"], "object", g)
        return g["target"]

    # ---- set and get ----------------------------------------------------------------------

    def test_set_prints_nothing_and_every_orientation_form_gives_its_quaternion(self):
        h = math.sqrt(0.5)
        cases = [
            (["--quat", "2", "0", "0", "2"], [h, 0, 0, h]),
            (["--axis-angle", "0", "0", "2", "1.5"], axis_angle([0, 0, 1], 1.5)),
            (["--axis-angle", "1", "0", "0", "90", "--deg"], axis_angle([1, 0, 0], math.pi / 2)),
            (["--rotvec", "0", "0.3", "0.4"], axis_angle([0, 0.6, 0.8], 0.5)),
            (["--rotvec", "0", "0", "-45", "--deg"], axis_angle([0, 0, -1], math.pi / 4)),
            (["--euler", "0.1", "0.2", "0.3"], euler_to_quat("ZYX", [0.1, 0.2, 0.3])),
            (["--euler", "10", "20", "30", "--order", "xyz", "--deg"],
             euler_to_quat("xyz", [math.radians(a) for a in (10, 20, 30)])),
            (["--euler", "0.5", "1.0", "-0.5", "--order", "ZXZ"],
             euler_to_quat("ZXZ", [0.5, 1.0, -0.5])),
        ]
        for i, (orient, want) in enumerate(cases):
            name = "form/%d" % i
            r = self.ok("set", name, *orient)
            self.assertEqual((r.out, r.err), ("", ""), orient)
            self.assertLess(qangle(self.target(name), want), EPS, orient)

    def test_set_with_v_confirms_and_with_json_prints_the_ack(self):
        r = self.ok("-v", "set", "ack/v", "--quat", "1", "0", "0", "0")
        self.assertIn("set ack/v", r.err)
        self.assertIn("acknowledged", r.err)
        r = self.ok("--json", "set", "ack/j", "--quat", "1", "0", "0", "0", "--seq", "5")
        ack = json.loads(r.out)
        self.assertEqual(ack["op"], "ack")
        self.assertEqual(ack["seq"], 5)

    def test_a_zero_quaternion_is_the_daemons_error_exit_1(self):
        r = self.ctl("set", "zero/a", "--quat", "0", "0", "0", "0")
        self.assertEqual(r.rc, 1, r)
        self.assertIn("zero_quaternion", r.err)

    def test_a_bad_name_is_refused_before_sending_exit_2(self):
        # orientctl checks names with the daemon's own rule (msg_name_valid) before sending.
        r = self.ctl("set", "has space", "--quat", "1", "0", "0", "0")
        self.assertEqual(r.rc, 2, r)
        self.assertIn("is not a name", r.err)

    def test_a_bad_name_is_the_daemons_error_exit_1(self):
        r = self.ctl("send", '{"op":"set","name":"has space","q":[1,0,0,0],"ack":true}')
        self.assertEqual(r.rc, 1, r)
        self.assertIn("bad_name", r.err)

    def test_get_shows_both_orientations_axis_angle_euler_age_updates_and_mode(self):
        q = euler_to_quat("ZYX", [math.radians(30), math.radians(-20), math.radians(10)])
        self.ok("set", "get/a", "--euler", "30", "-20", "10", "--deg")
        r = self.ok("get", "get/a", "--euler", "ZYX", "--deg")
        k = parse_keys(r.out)
        self.assertEqual(k["name"], ["get/a"])
        self.assertLess(qangle(floats(k["q"]), q), EPS)
        self.assertLess(qangle(floats(k["target"]), q), EPS)
        self.assertEqual(k["q.euler"][0], "ZYX")
        for got, want in zip(floats(k["q.euler"][1:]), [30, -20, 10]):
            self.assertAlmostEqual(got, want, places=6)
        axis, angle = floats(k["q.axis"][:3]), float(k["q.axis"][3])
        self.assertLess(qangle(axis_angle(axis, math.radians(angle)), q), 1e-7)
        self.assertIn("target.euler", k)
        self.assertGreaterEqual(float(k["age"][0]), 0.0)
        self.assertEqual(k["updates"], ["1"])
        self.assertEqual(k["mode"], ["snap"])
        # radians without --deg, and no Euler lines unless asked
        k = parse_keys(self.ok("get", "get/a").out)
        self.assertNotIn("q.euler", k)
        self.assertLess(abs(float(k["q.axis"][3]) - 2 * math.acos(min(1, abs(q[0])))), 1e-7)

    def test_get_numbers_round_trip(self):
        self.c.request({"op": "set", "name": "rt/a", "q": [0.1234567891, 0.5, -0.25, 0.8],
                        "ack": True, "id": 1})
        k = parse_keys(self.ok("get", "rt/a").out)
        # exactly the doubles of the daemon's reply, not merely close to them
        self.assertEqual(floats(k["q"]), self.c.handshake(
            {"op": "get", "name": "rt/a", "id": "rt"})["q"])

    def test_get_json_prints_the_daemons_reply(self):
        self.ok("set", "get/j", "--quat", "0", "1", "0", "0")
        r = self.ok("--json", "get", "get/j")
        self.assertEqual(len(r.lines()), 1)
        g = json.loads(r.out)
        self.assertEqual(g["op"], "object")
        self.assertEqual(g["name"], "get/j")
        self.assertLess(qangle(g["q"], [0, 1, 0, 0]), EPS)

    # ---- the object's own smoothing ---------------------------------------------------------

    def smoothing(self, name):
        """get's smoothing lines: {key: value} of tau_ms, delay_ms, delay, interval_ms and
        spread_ms (those it printed)."""
        k = parse_keys(self.ok("get", name).out)
        keys = ("tau_ms", "delay_ms", "delay", "interval_ms", "spread_ms")
        return {key: k[key][0] for key in keys if key in k}

    def test_get_shows_the_daemons_smoothing_until_the_object_has_its_own(self):
        q = ["--quat", "1", "0", "0", "0"]
        self.ok("set", "own/a", *q)
        self.assertEqual(self.smoothing("own/a"),
                         {"tau_ms": "100", "delay_ms": "100", "delay": "fixed"})
        r = self.ok("-v", "set", "own/a", *q, "--tau-ms", "250.5", "--delay-ms", "12.5")
        self.assertIn("set own/a q 1 0 0 0 tau_ms 250.5 delay_ms 12.5: acknowledged", r.err)
        self.assertEqual(self.smoothing("own/a"),
                         {"tau_ms": "250.5", "delay_ms": "12.5", "delay": "fixed"})
        # an update without them keeps them, like the mode
        self.ok("set", "own/a", "--pos", "1", "0", "0")
        self.assertEqual(self.smoothing("own/a")["tau_ms"], "250.5")
        r = self.ok("-v", "rotate", "own/a", "--rotvec", "0", "0", "0.1", "--tau-ms", "default")
        self.assertIn(" tau_ms default: acknowledged", r.err)
        self.assertEqual(self.smoothing("own/a"),
                         {"tau_ms": "100", "delay_ms": "12.5", "delay": "fixed"})
        self.ok("set", "own/a", *q, "--delay-ms", "auto")
        got = self.smoothing("own/a")
        self.assertEqual((got["tau_ms"], got["delay"]), ("100", "auto"))
        self.assertNotIn("interval_ms", got)  # nothing measured yet: a follow object
        self.ok("set", "own/a", *q, "--delay-ms", "default", "--tau-ms", "0")
        self.assertEqual(self.smoothing("own/a"),
                         {"tau_ms": "0", "delay_ms": "100", "delay": "fixed"})
        g = json.loads(self.ok("--json", "get", "own/a").out)
        self.assertEqual((g["tau_ms"], g["delay_ms"], g["delay"]), (0, 100, "fixed"))

    def test_the_daemon_refuses_nothing_orientctl_sends_at_the_limits(self):
        q = ["--quat", "1", "0", "0", "0"]
        self.ok("set", "own/max", *q, "--tau-ms", "3600000", "--delay-ms", "60000")
        self.assertEqual(self.smoothing("own/max"),
                         {"tau_ms": "3600000", "delay_ms": "60000", "delay": "fixed"})
        self.ok("rotate", "own/max", "--rotvec", "0", "0", "0.1", "--tau-ms", "0", "--delay-ms",
                "0")
        self.assertEqual(self.smoothing("own/max"),
                         {"tau_ms": "0", "delay_ms": "0", "delay": "fixed"})

    def test_get_shows_the_adaptive_delays_interval_and_spread_once_measured(self):
        with Daemon("--interp-delay-ms", "auto", "--smoothing-ms", "40") as d, d.client() as c:
            def get(name):
                r = run("-p", d.port, "get", name)
                clitest.check_clean(self, r.err)
                self.assertEqual(r.rc, 0, r)
                return parse_keys(r.out)

            c.request({"op": "set", "name": "auto/a", "q": [1, 0, 0, 0], "ack": True, "id": 1})
            k = get("auto/a")  # the daemon's: auto, not yet measured
            self.assertEqual((k["tau_ms"], k["delay"]), (["40"], ["auto"]))
            self.assertNotIn("interval_ms", k)
            for i in range(40):  # 100 Hz with the sender's clock
                c.send({"op": "set", "name": "auto/a", "q": axis_angle([0, 0, 1], 0.01 * i),
                        "t": 0.01 * i, "mode": "interp"})
                time.sleep(0.01)
            ack = c.request({"op": "set", "name": "auto/a", "q": [1, 0, 0, 0], "t": 0.4,
                             "ack": True, "id": 2})
            self.assertEqual(ack["op"], "ack", ack)
            k = get("auto/a")
            self.assertEqual((k["mode"], k["delay"]), (["interp"], ["auto"]))
            self.assertTrue(5 <= float(k["interval_ms"][0]) <= 40, k)
            self.assertGreaterEqual(float(k["spread_ms"][0]), 0)
            self.assertTrue(0 < float(k["delay_ms"][0]) <= 500, k)
            # its own fixed delay ends the estimate's lines
            r = run("-p", d.port, "set", "auto/a", "--quat", "1", "0", "0", "0", "--delay-ms",
                    "30")
            self.assertEqual(r.rc, 0, r)
            k = get("auto/a")
            self.assertEqual(k["delay"], ["fixed"])
            self.assertNotIn("interval_ms", k)
            self.assertNotIn("spread_ms", k)

    def test_get_of_an_unknown_name_exits_1_with_the_code_on_stderr(self):
        r = self.ctl("get", "no/such")
        self.assertEqual(r.rc, 1, r)
        self.assertEqual(r.out, "")
        self.assertIn("unknown_name", r.err)

    # ---- rotate -----------------------------------------------------------------------------

    def test_rotate_composes_in_the_world_frame_and_with_local_in_the_objects_frame(self):
        q0 = qnormalize([0.9, 0.1, 0.3, -0.2])
        delta = axis_angle([0, 0, 1], 0.7)
        for name, extra, want in (("rot/w", [], qmul(delta, q0)),
                                  ("rot/l", ["--local"], qmul(q0, delta))):
            self.ok("set", name, "--quat", *q0)
            r = self.ok("rotate", name, "--axis-angle", "0", "0", "1", "0.7", *extra)
            self.assertEqual(r.out, "")
            self.assertLess(qangle(self.target(name), want), EPS, name)
        self.assertGreater(qangle(qmul(delta, q0), qmul(q0, delta)), 0.1)

    def test_rotate_with_v_confirms_and_with_json_prints_the_ack(self):
        r = self.ok("-v", "rotate", "rot/v", "--euler", "0", "0", "10", "--deg", "--local")
        self.assertEqual(r.out, "")
        self.assertIn("rotate rot/v", r.err)
        self.assertIn("(local)", r.err)
        ack = json.loads(self.ok("--json", "rotate", "rot/v", "--rotvec", "0", "0", "0.1").out)
        self.assertEqual(ack["op"], "ack")

    def test_rotate_of_an_unknown_name_starts_from_identity(self):
        self.ok("rotate", "rot/new", "--rotvec", "0.2", "0", "0")
        self.assertLess(qangle(self.target("rot/new"), axis_angle([1, 0, 0], 0.2)), EPS)

    # ---- list and delete --------------------------------------------------------------------

    def test_list_follows_pages_and_filters_with_a_glob(self):
        names = ["page/%02d-%s" % (i, "x" * 48) for i in range(30)]
        for i, n in enumerate(names):
            ack = self.c.request({"op": "set", "name": n, "q": [1, 0, 0, 0], "ack": True,
                                  "id": i})
            self.assertEqual(ack["op"], "ack", ack)
        r = self.ok("-v", "-v", "list", "page/*")
        self.assertEqual(sorted(r.lines()), names)
        self.assertGreater(r.err.count('> {"op":"list"'), 1, "one page only: paging untested")
        r = self.ok("list", "page/1*")
        self.assertEqual(sorted(r.lines()), [n for n in names if n.startswith("page/1")])
        everything = self.ok("list").lines()
        self.assertTrue(set(names) <= set(everything))
        self.assertEqual(len(everything), len(set(everything)))

    def test_list_with_a_filter_gets_every_match_once_across_pages_with_none(self):
        # orientd examines at most 1024 objects per list request: between two far-apart matches
        # there are pages with no names that still say more, each with its "next" cursor
        names = ["scan/%04d" % i for i in range(2400)]
        with Daemon("--mode", "snap") as d, d.client() as c:
            for i in range(0, len(names), 200):  # each batch closed by an ack: no overflow
                for n in names[i:i + 199]:
                    c.send({"op": "set", "name": n, "q": [1, 0, 0, 0]})
                ack = c.request({"op": "set", "name": names[i + 199], "q": [1, 0, 0, 0],
                                 "ack": True, "id": i}, timeout=5)
                self.assertEqual(ack["op"], "ack", ack)
            r = run("-p", d.port, "-v", "-v", "list", "scan/[02]1[05]7")
            clitest.check_clean(self, r.err)
            self.assertEqual(r.rc, 0, r)
            self.assertEqual(r.lines(), ["scan/0107", "scan/0157", "scan/2107", "scan/2157"])
            self.assertIn('< {"op":"names","names":[],"more":true', r.err)  # an empty page
            r = run("-p", d.port, "--json", "list", "scan/2*")
            clitest.check_clean(self, r.err)
            self.assertEqual(r.rc, 0, r)
            self.assertEqual(json.loads(r.out)["names"], names[2000:])

    def test_list_json_prints_all_names_in_one_object(self):
        self.ok("set", "lj/a", "--quat", "1", "0", "0", "0")
        self.ok("set", "lj/b", "--quat", "1", "0", "0", "0")
        r = self.ok("--json", "list", "lj/*")
        self.assertEqual(len(r.lines()), 1)
        self.assertEqual(sorted(json.loads(r.out)["names"]), ["lj/a", "lj/b"])
        self.assertEqual(json.loads(self.ok("--json", "list", "nothing/*").out), {"names": []})

    def test_delete_removes_the_object_and_a_second_delete_exits_1(self):
        self.ok("set", "del/a", "--quat", "1", "0", "0", "0")
        r = self.ok("-v", "delete", "del/a")
        self.assertEqual(r.out, "")
        self.assertIn("deleted del/a", r.err)
        self.assertEqual(self.ok("list", "del/*").out, "")
        r = self.ctl("delete", "del/a")
        self.assertEqual(r.rc, 1, r)
        self.assertIn("unknown_name", r.err)
        self.ok("set", "del/j", "--quat", "1", "0", "0", "0")
        self.assertEqual(json.loads(self.ok("--json", "delete", "del/j").out)["op"], "ack")

    # ---- stats, ping, send ------------------------------------------------------------------

    def test_stats_prints_a_table_and_json_the_reply(self):
        r = self.ok("stats")
        rows = {}
        for line in r.lines():
            self.assertRegex(line, r"^\S+ +\S+$")
            k, v = line.split()
            rows[k] = v
        for key in ("objects", "subscribers", "ticks", "uptime", "rejected.bad_json"):
            float(rows[key])
        self.assertEqual(rows["version"], run("--version").out.split()[-1])
        self.assertIn(rows["settings.mode"], ("snap", "follow", "interp"))
        self.assertEqual(rows["settings.keys"], "-")  # unset
        self.assertEqual(rows["settings.state-reset"], "false")
        widths = {len(l) - len(l.split()[-1]) for l in r.lines()}
        self.assertEqual(len(widths), 1, "the value column is not aligned")
        j = json.loads(self.ok("--json", "stats").out)
        self.assertEqual(j["op"], "stats")
        self.assertIn("objects", j)

    def test_stats_config_is_a_file_orientd_runs_with_the_same_settings(self):
        flags = ["--mode", "interp", "--smoothing-ms", "0.1", "--anonymous", "read:public/*",
                 "--anonymous", "admin", "--tap-rate", "77", "--log-level", "warn"]
        with Daemon(*flags) as d1:
            r = run("-p", d1.port, "stats", "--config")
            self.assertEqual(r.rc, 0, r)
            with d1.client() as c:
                want = c.stats()["settings"]
        lines = [l for l in r.lines() if not l.startswith("#")]
        for l in lines:
            self.assertRegex(l, r"^[a-z-]+ = \S(.*\S)?$")
        keys = [l.split()[0] for l in lines]
        self.assertNotIn("keys", keys)  # unset: left out
        self.assertNotIn("config", keys)
        self.assertIn("anonymous = read:public/* admin", lines)
        path = os.path.join(tempfile.mkdtemp(prefix="orient-cfg-"), "orientd.conf")
        with open(path, "w") as f:
            f.write(r.out.replace("port = %d" % d1.port, "port = 0"))
        with Daemon("--config", path) as d2:
            with d2.client() as c:
                got = c.stats()["settings"]
        os.unlink(path)
        os.rmdir(os.path.dirname(path))
        for k in want:
            if k not in ("port", "config"):
                self.assertEqual(got[k], want[k], k)

    def test_ping_prints_the_round_trip_time_per_pong(self):
        r = self.ok("ping", "--count", "3")
        self.assertEqual(len(r.lines()), 3)
        for line in r.lines():
            self.assertRegex(line, r"^pong 127\.0\.0\.1 %d rtt_ms=\d+\.\d{3} t=[0-9.e+-]+$"
                             % self.d.port)
        j = [json.loads(l) for l in self.ok("--json", "ping", "-c", "2").lines()]
        self.assertEqual(len(j), 2)
        self.assertEqual(j[0]["op"], "pong")
        self.assertEqual(j[0]["port"], self.d.port)
        self.assertLess(j[0]["rtt_ms"], 1000)
        self.assertLessEqual(j[0]["t"], j[1]["t"])

    def test_send_prints_the_raw_reply_in_both_forms(self):
        for extra in ([], ["--json"]):
            r = self.ok(*extra, "send", '{"op":"ping","id":"raw-1"}')
            self.assertEqual(len(r.lines()), 1)
            p = json.loads(r.out)
            self.assertEqual((p["op"], p["id"]), ("pong", "raw-1"))

    def test_send_of_a_bad_request_prints_the_error_and_exits_1(self):
        r = self.ctl("send", '{"op":"frobnicate","id":2,"pad":"%s"}' % ("x" * 60))
        self.assertEqual(r.rc, 1, r)
        self.assertEqual(json.loads(r.out)["code"], "unknown_op")
        self.assertIn("unknown_op", r.err)

    def test_send_of_an_update_without_ack_expects_no_reply_and_exits_0(self):
        r = self.ok("--timeout", "200", "send",
                    '{"op":"set","name":"send/a","q":[0,0,1,0]}')
        self.assertEqual(r.out, "")
        self.assertLess(qangle(self.target("send/a"), [0, 0, 1, 0]), EPS)

    def test_send_shows_a_challenge_as_is(self):
        r = self.ok("send", '{"op":"subscribe","id":"s","pad":"%s"}' % ("x" * 80))
        self.assertEqual(json.loads(r.out)["op"], "challenge")

    def test_send_of_a_tiny_request_gets_its_challenge(self):
        # {"op":"stats"} is 14 bytes: unpadded, the challenge (about 64 bytes) would exceed 3x
        # its size and orientd would answer nothing at all (exit 3, "no answer"); send pads it
        for req in ('{"op":"stats"}', '{"op":"subscribe"}'):
            r = self.ok("send", req)
            self.assertEqual(len(r.lines()), 1, r)
            self.assertIn("challenge", r.out)
            self.assertEqual(json.loads(r.out)["op"], "challenge", req)
            self.assertEqual(r.err, "")

    def test_json_output_stays_json_when_it_holds_escapes(self):
        # --json and send print the daemon's JSON as it came, only terminal controls escaped:
        # its own escapes (a quote, a backslash, \n in a string id) must come through unchanged.
        for ident in ('a"b', 'back\\slash', 'new\nline'):
            req = json.dumps({"op": "ping", "id": ident}, separators=(",", ":"))
            r = self.ok("send", req)
            self.assertEqual(json.loads(r.out)["id"], ident, r.out)

    def test_send_with_a_1_ms_timeout_always_returns(self):
        # An update without ack gets no reply, so each run ends by its timeout. With 1 ms the
        # timer may fire before the loop first polls; the reply callback must stop uv_run then,
        # or the loop polls with no timer left and waits for ever (half the runs before the
        # fix). A run that takes 3 s has hung; the first one fails the test.
        req = '{"op":"set","name":"t/a","q":[1,0,0,0]}'
        for i in range(50):
            try:
                r = run("-p", self.d.port, "--timeout", "1", "send", req, timeout=3)
            except subprocess.TimeoutExpired:
                self.fail("run %d of 50 hung (killed after 3 s)" % (i + 1))
            clitest.check_clean(self, r.err)
            self.assertEqual((r.rc, r.out), (0, ""), (i + 1, r))
        self.assertLess(qangle(self.target("t/a"), [1, 0, 0, 0]), EPS)

    # ---- the handshake ----------------------------------------------------------------------

    def test_the_cookie_handshake_is_done_transparently(self):
        name = "hs/" + "a" * 40  # long enough that the object reply exceeds 3x the request
        self.ok("set", name, "--quat", "0.1", "0.2", "0.3", "0.4")
        for args in (["get", name], ["stats"]):
            r = self.ok("-v", "-v", *args)
            self.assertIn('< {"op":"challenge"', r.err, args)
            self.assertIn('"cookie":"', r.err.split('< {"op":"challenge"')[1], args)
            self.assertRegex(r.err, r'> \{"op":"%s".*"cookie":' % args[0])
            self.assertNotIn('"op":"challenge"', r.out)

    # ---- environment and addresses -------------------------------------------------------

    def test_orient_host_and_port_are_the_defaults_and_options_override_them(self):
        r = run("ping", env={"ORIENT_HOST": "127.0.0.1", "ORIENT_PORT": str(self.d.port)})
        self.assertEqual(r.rc, 0, r)
        s = Silent()
        try:
            r = run("-p", self.d.port, "ping", env={"ORIENT_PORT": str(s.port)})
            self.assertEqual(r.rc, 0, r)
        finally:
            s.close()

    def test_host_names_resolve(self):
        r = run("-H", "localhost", "-p", self.d.port, "ping")
        self.assertEqual(r.rc, 0, r)
        self.assertTrue(r.out.startswith("pong localhost "), r)


class EmptyDaemon(unittest.TestCase):
    def test_monitor_of_a_daemon_without_objects_exits_0_cleanly(self):
        # Its table of no rows used to qsort a NULL array of 0 entries: undefined behaviour,
        # which the sanitizer build reports (and aborts on). 1.5 s, not 1: the table comes every
        # 1000 ms, and a --duration of exactly 1 s would race the first one.
        with Daemon() as d:
            for form in ([], ["--json"]):
                r = run("-p", d.port, *form, "monitor", "--duration", "1.5", timeout=10)
                clitest.check_clean(self, r.err)
                self.assertEqual(r.rc, 0, (form, r))
                self.assertEqual(r.err, "", form)
                if form:
                    line = json.loads(r.lines()[-1])
                    self.assertEqual(line["objects"], [], r)
                    self.assertEqual(line["stats"]["objects"], 0, r)
                else:
                    # each table the daemon's counters, a header and the summary row, no
                    # object rows
                    kinds = [l.split()[0] for l in r.lines() if not l.startswith(" ")]
                    self.assertEqual(kinds[:3], ["daemon:", "NAME", "(all)"], r)
                    self.assertEqual(set(kinds), {"daemon:", "NAME", "(all)"}, r)
                    self.assertIn("objects=0", r.out)


class NoAnswer(unittest.TestCase):
    """Exit 3: the message names host and port and suggests checking that orientd runs."""

    def assert_no_answer(self, r, port):
        self.assertEqual(r.rc, 3, r)
        self.assertEqual(r.out, "")
        self.assertIn("127.0.0.1 port %d" % port, r.err)
        self.assertIn("orientd running", r.err)
        self.assertEqual(r.err.count("\n"), 1, r.err)
        clitest.check_clean(self, r.err)

    def test_every_command_exits_3_against_a_port_that_never_answers(self):
        s = Silent()
        try:
            for args in (["ping"], ["set", "a", "--quat", "1", "0", "0", "0"],
                         ["rotate", "a", "--rotvec", "0", "0", "1"], ["get", "a"], ["list"],
                         ["delete", "a"], ["stats"], ["send", '{"op":"ping"}'], ["watch"],
                         ["monitor"], ["spin", "a", "--axis", "0", "0", "1", "--dps", "10"]):
                r = run("--timeout", "150", "-p", s.port, *args)
                self.assert_no_answer(r, s.port)
                self.assertIn("within 150 ms", r.err)
                self.assertLess(r.elapsed, 3.0, args)
                self.assertTrue(s.received(), "%s sent nothing" % args)
        finally:
            s.close()

    def test_a_port_where_nothing_listens_exits_3_at_once(self):
        port = free_port()
        r = run("--timeout", "5000", "-p", port, "ping")
        self.assert_no_answer(r, port)
        self.assertLess(r.elapsed, 3.0, "the refusal should end the wait early")

    def test_an_unknown_host_exits_3_naming_it(self):
        r = run("-H", "no-such-host.invalid", "ping")
        self.assertEqual(r.rc, 3, r)
        self.assertIn("no-such-host.invalid", r.err)


class IPv6(unittest.TestCase):
    def test_commands_work_over_ipv6(self):
        with Daemon(family=socket.AF_INET6) as d:
            for host in ("::1", "[::1]"):
                r = run("-H", host, "-p", d.port, "ping")
                self.assertEqual(r.rc, 0, r)
                self.assertTrue(r.out.startswith("pong ::1 %d " % d.port), r)
            self.assertEqual(run("-H", "::1", "-p", d.port, "set", "v6/a", "--quat", "0", "0",
                                 "0", "1").rc, 0)
            k = parse_keys(run("-H", "::1", "-p", d.port, "get", "v6/a").out)
            self.assertLess(qangle(floats(k["target"]), [0, 0, 0, 1]), EPS)
            w = run("-H", "::1", "-p", d.port, "watch", "--count", "1")
            self.assertEqual(w.rc, 0, w)
            self.assertRegex(w.out, r"^\d+ +v6/a +")


if __name__ == "__main__":
    unittest.main()
