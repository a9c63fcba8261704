"""orientd as a service, over loopback: SIGHUP rereads --config and the flags, applies what may
change at runtime (the stats reply's settings and the daemon's behaviour both show it), logs
what needs a restart, and keeps every setting when the file has become bad; flags still override
the file after a reload; the stats reply carries the version."""
import os
import shutil
import signal
import subprocess
import tempfile
import unittest

import harness
from harness import Daemon, axis_angle, qangle, wait_until


def write(path, text):
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)  # a reload never sees half a file


def settings(d):
    with d.client() as c:
        return c.stats()["settings"]


def hup_and_wait(d, line):
    """SIGHUP, then waits for a log line holding `line` that was not there before."""
    before = d.stderr_text().count(line)
    d.proc.send_signal(signal.SIGHUP)
    ok = wait_until(lambda: d.stderr_text().count(line) > before, timeout=5)
    if not ok:
        raise AssertionError("no %r after SIGHUP; stderr:\n%s" % (line, d.stderr_text()[-3000:]))


class Reload(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="orient-conf-")
        self.conf = os.path.join(self.dir, "orientd.conf")

    def tearDown(self):
        shutil.rmtree(self.dir)

    def test_stats_carry_the_version_and_the_effective_settings(self):
        write(self.conf, "# a comment\nmode = snap\nrate-limit = 5000\n")
        with Daemon("--config", self.conf, "--smoothing-ms", "0.25") as d:
            with d.client() as c:
                st = c.stats()
            version = subprocess.run([harness.ORIENTD, "--version"], capture_output=True,
                                     text=True, check=True).stdout.split()[-1]
            self.assertEqual(st["version"], version)
            s = st["settings"]
            self.assertEqual(s["mode"], "snap")
            self.assertEqual(s["rate-limit"], 5000)
            self.assertEqual(s["smoothing-ms"], 0.25)
            self.assertEqual(s["port"], 0)  # as set: 0 asks for a free one
            self.assertEqual(s["config"], self.conf)
            self.assertIsNone(s["keys"])
            self.assertIs(s["state-reset"], False)
            self.assertNotIn("help", s)

    def test_sighup_applies_live_settings_and_logs_what_needs_a_restart(self):
        write(self.conf, "mode = follow\nsmoothing-ms = 3600000\n")
        with Daemon("--config", self.conf) as d, d.client() as c:
            q = axis_angle([0, 0, 1], 1.0)
            # follow with a tau of an hour: once it exists, a set barely moves the object
            c.request({"op": "set", "name": "a", "q": [1, 0, 0, 0], "id": 0})
            c.request({"op": "set", "name": "a", "q": q, "id": 1})
            got = c.handshake({"op": "get", "name": "a", "id": 2})
            self.assertGreater(qangle(got["q"], q), 0.9)
            write(self.conf, "mode = snap\nsmoothing-ms = 0.001\ntick-hz = 30\n")
            hup_and_wait(d, "reload: 2 setting(s) changed")
            err = d.stderr_text()
            self.assertIn("reload: --mode snap (was follow)", err)
            self.assertIn("reload: --smoothing-ms 0.001 (was 3600000)", err)
            self.assertIn("reload: --tick-hz 30 needs a restart; 60 stays", err)
            s = settings(d)
            self.assertEqual((s["mode"], s["smoothing-ms"], s["tick-hz"]), ("snap", 0.001, 60))
            # a: still follow (an object keeps its mode), now with a tau of 1 us: it arrives
            # within a tick or two
            near = lambda: qangle(c.handshake({"op": "get", "name": "a", "id": 5})["q"], q) < 1e-9
            self.assertTrue(wait_until(near, timeout=2))
            # b: new, so it takes the new --mode
            c.request({"op": "set", "name": "b", "q": q, "id": 6})
            self.assertEqual(c.handshake({"op": "get", "name": "b", "id": 7})["mode"], "snap")

    def test_flags_still_override_the_file_after_a_reload(self):
        write(self.conf, "smoothing-ms = 10\nmax-dps = 90\n")
        with Daemon("--config", self.conf, "--smoothing-ms", "50") as d:
            write(self.conf, "smoothing-ms = 999\nmax-dps = 45\n")
            hup_and_wait(d, "reload: 1 setting(s) changed")
            s = settings(d)
            self.assertEqual((s["smoothing-ms"], s["max-dps"]), (50, 45))

    def test_a_bad_file_keeps_every_setting(self):
        write(self.conf, "smoothing-ms = 40\n")
        with Daemon("--config", self.conf) as d:
            write(self.conf, "smoothing-ms = 20\nmax-dps = fast\n")
            hup_and_wait(d, "not reloaded")
            err = d.stderr_text()
            self.assertIn("reload: not reloaded, the settings stay: orientd: %s:2: --max-dps fast"
                          % self.conf, err)
            self.assertEqual(settings(d)["smoothing-ms"], 40)
            os.unlink(self.conf)
            hup_and_wait(d, "not reloaded")
            self.assertIn(self.conf, d.stderr_text().splitlines()[-1])
            self.assertEqual(settings(d)["smoothing-ms"], 40)
            self.assertTrue(d.alive())

    def test_sighup_applies_a_new_anonymous_and_rereads_the_key_file(self):
        keys = os.path.join(self.dir, "keys")
        with open(keys, "w") as f:
            f.write("arm %s write:* read:* admin\n" % ("11" * 32))
        os.chmod(keys, 0o600)
        write(self.conf, "keys = %s\nanonymous = read:*\n" % keys)
        with Daemon("--config", self.conf) as d, d.client() as c:
            set_a = {"op": "set", "name": "a", "q": [1, 0, 0, 0], "ack": True, "id": 1}
            self.assertEqual(c.request(set_a)["code"], "forbidden")
            write(self.conf, "keys = %s\nanonymous = read:* write:* admin\n" % keys)
            hup_and_wait(d, "reload: 1 setting(s) changed")
            self.assertEqual(c.request(dict(set_a, id=2))["op"], "ack")
            self.assertEqual(c.stats()["settings"]["anonymous"], "read:* write:* admin")
            # a key path that changes is reread from its new place
            moved = keys + ".new"
            os.rename(keys, moved)
            write(self.conf, "keys = %s\nanonymous = read:* write:* admin\n" % moved)
            hup_and_wait(d, "reload: 1 setting(s) changed")
            self.assertEqual(c.stats()["settings"]["keys"], moved)
            # turning authentication off needs a restart
            write(self.conf, "anonymous = read:* write:* admin\n")
            hup_and_wait(d, "needs a restart")
            self.assertIn("reload: --keys none needs a restart; %s stays" % moved,
                          d.stderr_text())

    def test_a_reload_without_changes_changes_nothing(self):
        write(self.conf, "tick-hz = 30\n")
        with Daemon("--config", self.conf) as d:
            before = settings(d)
            hup_and_wait(d, "reload: 0 setting(s) changed")
            self.assertEqual(settings(d), before)


if __name__ == "__main__":
    unittest.main()
