"""orientctl's command line without a daemon: the general and per-command help, --version,
and usage errors (exit 2, one line naming the problem and pointing to --help), each caught
before anything is sent (a silent socket stands where the daemon would be and must receive
nothing)."""
import json
import unittest

import clitest
from clitest import Silent, run

COMMANDS = ["set", "rotate", "get", "list", "tf", "tree", "delete", "stats", "ping", "watch",
            "monitor", "spin", "send"]


class Help(unittest.TestCase):
    def test_general_help_lists_every_command_and_the_exit_statuses(self):
        r = run("--help")
        self.assertEqual(r.rc, 0, r)
        self.assertTrue(r.out.startswith("Usage: orientctl "), r)
        for c in COMMANDS:
            self.assertRegex(r.out, r"\n  %s +\S" % c)
        for opt in ("--host", "--port", "--timeout", "--json", "-v", "--version",
                    "ORIENT_HOST", "ORIENT_PORT"):
            self.assertIn(opt, r.out)
        self.assertIn("3 no answer within the timeout", r.out)
        self.assertEqual(r.err, "")

    def test_every_command_has_its_own_help_also_as_h_and_help_command(self):
        spellings = [[c, "--help"] for c in COMMANDS]
        spellings += [["get", "-h"], ["help", "watch"], ["-h", "spin"], ["--json", "help", "set"]]
        for args in spellings:
            c = args[0] if args[0] in COMMANDS else args[-1]
            r = run(*args)
            self.assertEqual(r.rc, 0, (args, r))
            self.assertTrue(r.out.startswith("Usage: orientctl [OPTIONS] %s" % c), (args, r))
            self.assertEqual(r.err, "", args)

    def test_help_documents_the_output_formats(self):
        self.assertIn("TICK NAME W X Y Z", run("watch", "--help").out)
        self.assertIn("NDJSON", run("watch", "--help").out)
        self.assertIn("q.euler", run("get", "--help").out)
        self.assertIn("rtt_ms=", run("ping", "--help").out)
        self.assertIn("UPD/S FRM/S LOST AGE", run("monitor", "--help").out)
        self.assertIn("world_p", run("get", "--help").out)
        self.assertIn("[p X Y Z] [parent P] [omega X Y Z vel X Y Z]", run("watch", "--help").out)
        self.assertIn("T W X Y Z PX PY PZ [A B C]", run("tf", "--help").out)
        self.assertIn("NAME X Y Z [parent=P]", run("tree", "--help").out)
        for c in ("set", "rotate"):
            self.assertIn("--parent NAME", run(c, "--help").out)
            self.assertIn("--detach", run(c, "--help").out)
        self.assertIn("--pos X Y Z", run("set", "--help").out)
        self.assertIn("--translate X Y Z", run("rotate", "--help").out)
        for c in ("set", "rotate"):
            h = run(c, "--help").out
            self.assertIn("[--tau-ms MS] [--delay-ms MS]", h)  # the synopsis
            self.assertIn("--tau-ms MS|default", h)
            self.assertIn("--delay-ms MS|auto|default", h)
            self.assertIn("0..3600000 ms", h)
            self.assertIn("0..60000 ms", h)
        for key in ("tau_ms", "delay_ms", "delay     auto|fixed", "interval_ms", "spread_ms"):
            self.assertIn(key, run("get", "--help").out)
        self.assertIn("[tau_ms T]", run("tap", "--help").out)
        self.assertIn("[delay_ms D|auto]", run("tap", "--help").out)
        self.assertIn("tau_ms, delay_ms", run("replay", "--help").out)

    def test_version_prints_the_version(self):
        r = run("--version")
        self.assertEqual(r.rc, 0)
        self.assertRegex(r.out, r"^orientctl \d+\.\d+\.\d+\n$")


class UsageErrors(unittest.TestCase):
    """Each bad command line exits 2 with one stderr line and sends nothing."""

    CASES = [
        ([], "no command given"),
        (["frobnicate"], "unknown command"),
        (["ping", "--frob"], "--frob is not an option of ping"),
        (["--quat", "1", "0", "0", "0", "set", "a"], "--quat must follow a command"),
        (["set", "a"], "needs an orientation"),
        (["set"], "missing argument"),
        (["set", "a", "b", "--quat", "1", "0", "0", "0"], "too many arguments"),
        (["set", "a", "--quat", "1", "0", "0"], "--quat needs 4 values"),
        (["set", "a", "--quat", "1", "0", "0", "zero"], '"zero" is not a finite'),
        (["set", "a", "--quat", "1", "0", "0", "1e999"], '"1e999" is not a finite'),
        (["set", "a", "--quat", "nan", "0", "0", "0"], '"nan" is not a finite'),
        (["set", "a", "--quat", "0x1p3", "0", "0", "0"], '"0x1p3" is not a finite'),
        (["set", "a", "--axis-angle", "0", "0", "1"], "--axis-angle needs 4 values"),
        (["set", "a", "--axis-angle", "0", "0", "0", "1"], "the axis has length zero"),
        (["set", "a", "--rotvec", "1", "2"], "--rotvec needs 3 values"),
        (["set", "a", "--euler", "1", "2", "3", "--order", "XYQ"], '"XYQ" is not an Euler'),
        (["set", "a", "--euler", "1", "2", "3", "--order", "XyZ"], '"XyZ" is not an Euler'),
        (["set", "a", "--euler", "1", "2", "3", "--order", "XXY"], '"XXY" is not an Euler'),
        (["set", "a", "--quat", "1", "0", "0", "0", "--order", "XYZ"], "--order goes with"),
        (["set", "a", "--quat", "1", "0", "0", "0", "--rotvec", "0", "0", "1"], "only one of"),
        (["set", "a", "--quat", "1", "0", "0", "0", "--mode", "fast"], '"fast" is not one of'),
        (["set", "a", "--quat", "1", "0", "0", "0", "--seq", "-1"], "--seq"),
        (["set", "a", "--quat", "1", "0", "0", "0", "--seq", "4294967296"], "--seq"),
        (["set", "a", "--quat", "1", "0", "0", "0", "--local"], "--local is not an option"),
        (["set", "n" * 65, "--quat", "1", "0", "0", "0"], "longer than 64"),
        (["get", "a", "--euler", "ABC"], '"ABC" is not an Euler'),
        (["get", "a", "b"], "too many arguments"),
        (["get"], "missing argument"),
        (["delete"], "missing argument"),
        (["list", "a*", "b*"], "too many arguments"),
        (["stats", "x"], "too many arguments"),
        (["ping", "--count", "0"], "--count"),
        (["ping", "--count", "1.5"], "--count"),
        (["watch", "--hz", "0"], "--hz"),
        (["watch", "--hz", "abc"], "--hz"),
        (["watch", "--duration", "-1"], "--duration"),
        (["watch", "--euler", "zyz1"], "is not an Euler"),
        (["spin", "s", "--dps", "10"], "--axis"),
        (["spin", "s", "--axis", "0", "0", "0", "--dps", "10"], "--axis"),
        (["spin", "s", "--axis", "0", "0", "1"], "--dps"),
        (["spin", "s", "--axis", "0", "0", "1", "--dps", "x"], "--dps"),
        (["send"], "missing argument"),
        (["ping", "--timeout", "0"], "--timeout"),
        (["ping", "--port", "65536"], "--port"),
        (["ping", "--port", "http"], "--port"),
        (["ping", "--host", ""], "--host: empty"),
        (["rotate", "a"], "needs an orientation"),
        (["set", "a", "--mode", "snap"], "needs an orientation"),
        (["set", "a", "--pos", "1", "2"], "--pos needs 3 values"),
        (["set", "a", "--pos", "1", "2", "x"], '"x" is not a finite'),
        (["set", "a", "--pos", "1", "2", "3", "--pos", "1", "2", "3"], "--pos only once"),
        (["set", "a", "--translate", "1", "2", "3"], "--translate is not an option of set"),
        (["rotate", "a", "--pos", "1", "2", "3"], "--pos is not an option of rotate"),
        (["rotate", "a", "--translate", "1", "inf", "0"], '"inf" is not a finite'),
        (["set", "a", "--parent", "b", "--detach"], "only one of --parent and --detach"),
        (["set", "a", "--parent", "has space"], "is not a name"),
        (["set", "a", "--parent", "p" * 65], "is not a name"),
        (["set", "a", "--parent"], "--parent needs 1 value"),
        (["get", "a", "--pos", "1", "2", "3"], "--pos is not an option of get"),
        (["watch", "--detach"], "--detach is not an option of watch"),
        (["monitor", "--count", "3"], "--count is not an option of monitor"),
        (["tf", "a"], "missing argument"),
        (["tf", "a", "b", "c"], "too many arguments"),
        (["tf", "a", "has space"], 'TO "has space" is not a name'),
        (["tf", "x" * 65, "b"], "FROM is longer than 64"),
        (["tf", "a", "b", "--count", "3"], "go with --follow"),
        (["tf", "a", "b", "--hz", "5"], "go with --follow"),
        (["tf", "a", "b", "--follow", "--hz", "0"], "--hz"),
        (["tf", "a", "b", "--local"], "--local is not an option of tf"),
        (["tree", "--local"], "--local is not an option of tree"),
        (["tree", "--hz", "5"], "--hz is not an option of tree"),
        (["set", "a", "--quat", "1", "0", "0", "0", "--tau-ms", "-1"],
         '--tau-ms: "-1" is not a number of milliseconds in 0..3600000 or default'),
        (["set", "a", "--quat", "1", "0", "0", "0", "--tau-ms", "3600001"],
         '"3600001" is not a number of milliseconds'),
        (["set", "a", "--quat", "1", "0", "0", "0", "--tau-ms", "auto"],
         '--tau-ms: "auto" is not a number'),
        (["set", "a", "--quat", "1", "0", "0", "0", "--tau-ms", "nan"], '"nan" is not a number'),
        (["set", "a", "--quat", "1", "0", "0", "0", "--tau-ms", "1e999"],
         '"1e999" is not a number'),
        (["set", "a", "--quat", "1", "0", "0", "0", "--tau-ms"], "--tau-ms needs 1 value"),
        (["rotate", "a", "--rotvec", "0", "0", "1", "--delay-ms", "60000.5"],
         '--delay-ms: "60000.5" is not a number of milliseconds in 0..60000, auto or default'),
        (["rotate", "a", "--rotvec", "0", "0", "1", "--delay-ms", "Auto"], '"Auto" is not a'),
        (["rotate", "a", "--rotvec", "0", "0", "1", "--delay-ms=null"], '"null" is not a'),
        (["set", "a", "--tau-ms", "50"], "set needs an orientation"),
        (["rotate", "a", "--delay-ms", "auto"], "rotate needs an orientation"),
        (["get", "a", "--tau-ms", "5"], "--tau-ms is not an option of get"),
        (["spin", "s", "--axis", "0", "0", "1", "--dps", "9", "--delay-ms", "5"],
         "--delay-ms is not an option of spin"),
    ]

    def test_bad_command_lines_exit_2_with_one_line_and_send_nothing(self):
        s = Silent()
        try:
            for args, why in self.CASES:
                r = run("-p", s.port, *args)
                self.assertEqual(r.rc, 2, (args, r))
                self.assertEqual(r.out, "", args)
                self.assertEqual(r.err.count("\n"), 1, (args, r.err))
                self.assertTrue(r.err.startswith("orientctl: "), (args, r.err))
                self.assertIn(why, r.err, args)
                self.assertIn("--help", r.err, args)
                clitest.check_clean(self, r.err)
            self.assertEqual(s.received(), [], "a usage error sent something")
        finally:
            s.close()

    def test_a_bad_orient_port_environment_variable_is_a_usage_error(self):
        r = run("ping", env={"ORIENT_PORT": "99999"})
        self.assertEqual(r.rc, 2, r)
        self.assertIn("ORIENT_PORT", r.err)
        self.assertEqual(r.err.count("\n"), 1, r.err)
        self.assertIn("--help", r.err)

    def test_a_bad_orient_port_is_ignored_when_the_command_line_does_not_use_it(self):
        for args in (["--help"], ["ping", "--help"], ["help", "ping"], ["--version"]):
            r = run(*args, env={"ORIENT_PORT": "abc"})
            self.assertEqual(r.rc, 0, (args, r))
            self.assertNotEqual(r.out, "", args)
            self.assertEqual(r.err, "", args)
        s = Silent()
        try:  # -p overrides it: parsed, sent to -p's port, unanswered
            r = run("-p", s.port, "--timeout", "50", "ping", env={"ORIENT_PORT": "abc"})
            self.assertEqual(r.rc, 3, r)
            self.assertEqual(len(s.received()), 1)
            clitest.check_clean(self, r.err)
        finally:
            s.close()

    def test_a_pose_without_an_orientation_is_sent_without_q(self):
        # What each update puts on the wire: no "q" unless an orientation is given, "p" for
        # set's position, "dp" and "frame" for rotate's translation, "parent" a name or null.
        cases = [
            (["set", "a", "--pos", "-1", "-0.5", "2e-3"], {"p": [-1, -0.5, 0.002]}),
            (["set", "a", "--parent", "base"], {"parent": "base"}),
            (["set", "a", "--detach", "--quat", "1", "0", "0", "0"],
             {"parent": None, "q": [1, 0, 0, 0]}),
            (["rotate", "a", "--translate", "0", "0", "1", "--local"],
             {"dp": [0, 0, 1], "frame": "local"}),
            (["rotate", "a", "--translate", "1", "0", "0", "--detach"],
             {"dp": [1, 0, 0], "parent": None}),
        ]
        s = Silent()
        try:
            for args, want in cases:
                r = run("-p", s.port, "--timeout", "50", *args)
                self.assertEqual(r.rc, 3, (args, r))  # parsed, sent, unanswered
                (got,) = [json.loads(d) for d in s.received()]
                self.assertEqual(got["op"], args[0])
                self.assertEqual((got["name"], got["ack"]), ("a", True))
                extra = {k: v for k, v in got.items() if k not in ("op", "name", "ack", "id")}
                self.assertEqual(extra, want, args)
        finally:
            s.close()

    def test_the_smoothing_settings_are_sent_as_numbers_auto_or_null(self):
        # --tau-ms and --delay-ms as "tau_ms" and "delay_ms": a number, "auto", or null for
        # default; absent when not given (the object keeps its own)
        q = ["--quat", "1", "0", "0", "0"]
        cases = [
            (["set", "a"] + q + ["--tau-ms", "250.5"], {"tau_ms": 250.5}),
            (["set", "a"] + q + ["--tau-ms", "0", "--delay-ms", "60000"],
             {"tau_ms": 0, "delay_ms": 60000}),
            (["set", "a"] + q + ["--delay-ms", "auto", "--tau-ms", "default"],
             {"delay_ms": "auto", "tau_ms": None}),
            (["set", "a", "--pos", "1", "2", "3", "--delay-ms=default"],
             {"p": [1, 2, 3], "delay_ms": None}),
            (["rotate", "a", "--rotvec", "0", "0", "0.5", "--tau-ms", "3600000", "--delay-ms",
              "12.5"], {"q": None, "tau_ms": 3600000, "delay_ms": 12.5}),
            (["set", "a", "--detach", "--tau-ms", "-0"], {"parent": None, "tau_ms": 0}),
            (["set", "a"] + q, {}),
        ]
        s = Silent()
        try:
            for args, want in cases:
                r = run("-p", s.port, "--timeout", "50", *args)
                self.assertEqual(r.rc, 3, (args, r))  # parsed, sent, unanswered
                (raw,) = s.received()
                got = json.loads(raw)
                for k in ("tau_ms", "delay_ms"):
                    self.assertEqual(got.get(k, "absent"), want.get(k, "absent"), (args, got))
                self.assertNotIn(b'_ms":-', raw)  # -0 goes as 0
                if "p" in want:
                    self.assertEqual(got["p"], want["p"])
                if "parent" in want:
                    self.assertIsNone(got["parent"])
        finally:
            s.close()

    def test_negative_numbers_are_values_not_options(self):
        s = Silent()
        try:
            r = run("-p", s.port, "--timeout", "50", "set", "a", "--quat", "-1", "-0.5", "-0",
                    "-1e-3")
            self.assertEqual(r.rc, 3, r)  # parsed, sent, unanswered
            self.assertEqual(len(s.received()), 1)
        finally:
            s.close()


if __name__ == "__main__":
    unittest.main()
