"""orientd --state over loopback: objects, poses, parents and their own smoothing settings
survive a clean restart exactly; a kill -9 at 50 random moments during continuous updates never
leaves a corrupt file, and each restart loads a snapshot no older than two snapshot intervals; a
truncated, a bit-flipped, an empty and a foreign file are refused at start (exit 1) with a message
naming the file and what is wrong; --state-reset moves a bad file aside and starts empty."""
import os
import random
import shutil
import signal
import subprocess
import tempfile
import threading
import time
import unittest

import harness
from harness import Daemon, axis_angle, qangle

INTERVAL_MS = 50


class StateDir:
    def __init__(self):
        self.dir = tempfile.mkdtemp(prefix="orient-state-")
        self.path = os.path.join(self.dir, "state")

    def close(self):
        shutil.rmtree(self.dir)


def start(path, *extra):
    return Daemon("--state", path, "--snapshot-ms", str(INTERVAL_MS), "--mode", "snap", *extra)


def kill9(d):
    """kill -9: no clean stop, the file stays as the kill left it."""
    d.proc.send_signal(signal.SIGKILL)
    d.proc.wait()
    try:
        d.stop()
    except AssertionError as e:  # exited -9, as asked: anything else is a failure
        if "orientd exited -9" not in str(e) or "sanitizer" in str(e):
            raise


def refused(path, *extra):
    """Runs orientd on a bad file; returns (exit status, stderr)."""
    p = subprocess.run([harness.ORIENTD, "--port", "0", "--state", path] + list(extra),
                       capture_output=True, text=True, timeout=10)
    return p.returncode, p.stderr


class Restart(unittest.TestCase):
    def setUp(self):
        self.s = StateDir()

    def tearDown(self):
        self.s.close()

    def test_objects_poses_and_parents_survive_a_clean_restart_exactly(self):
        q = axis_angle([1, 2, 3], 0.7)
        with start(self.s.path) as d, d.client() as c:
            c.request({"op": "set", "name": "base", "q": q, "p": [1.25, -2.5, 1e-9],
                       "ack": True, "id": 1})
            c.request({"op": "set", "name": "tool", "p": [0, 0, 0.3], "parent": "base",
                       "mode": "follow", "tau_ms": 250.5, "delay_ms": "auto", "ack": True,
                       "id": 2})
            before = {n: c.handshake({"op": "get", "name": n, "id": "g"}) for n in ("base", "tool")}
            self.assertEqual((before["tool"]["tau_ms"], before["tool"]["delay"]), (250.5, "auto"))
        # SIGTERM: the last snapshot is written at the stop, whatever the interval
        with start(self.s.path) as d, d.client() as c:
            for n in ("base", "tool"):
                r = c.handshake({"op": "get", "name": n, "id": "g"})
                self.assertEqual(r["op"], "object", r)
                for k in ("q", "p", "target", "target_p", "world_q", "world_p", "parent", "mode",
                          "tau_ms", "delay"):
                    self.assertEqual(r[k], before[n][k], (n, k))
            self.assertIn("loaded", d.stderr_text())

    def test_a_kill_9_at_50_moments_never_corrupts_and_loses_at_most_two_intervals(self):
        rng = random.Random(50)
        sent = {}  # k -> monotonic time it was sent
        worst = 0.0
        for trial in range(50):
            d = start(self.s.path)
            stop = threading.Event()
            first = max(sent) + 1 if sent else 1

            def sender(k=first):
                with d.client() as c:
                    while not stop.is_set():
                        sent[k] = time.monotonic()
                        c.send({"op": "set", "name": "clock", "p": [k, 0, 0]})
                        k += 1
                        time.sleep(0.001)

            with d.client() as c:
                if trial > 0:  # the snapshot that survived the last kill
                    got = c.handshake({"op": "get", "name": "clock", "id": "g"})
                    self.assertEqual(got["op"], "object", got)
            t = threading.Thread(target=sender)
            t.start()
            time.sleep(rng.uniform(0.1, 0.35))
            killed_at = time.monotonic()
            kill9(d)
            stop.set()
            t.join()
            # the survivor: readable (else the next start would fail), and recent enough
            d2 = start(self.s.path)
            with d2.client() as c:
                r = c.handshake({"op": "get", "name": "clock", "id": "g"})
            kill9(d2)
            self.assertEqual(r["op"], "object", r)
            k = int(r["p"][0])
            age = killed_at - sent[k]
            worst = max(worst, age)
            self.assertLessEqual(age, 2 * INTERVAL_MS / 1000.0, "trial %d: k=%d" % (trial, k))
        print("\nkill -9 x 50: the loaded snapshot was at most %.1f ms old (interval %d ms)"
              % (worst * 1000, INTERVAL_MS))


class BadFiles(unittest.TestCase):
    def setUp(self):
        self.s = StateDir()
        with start(self.s.path) as d, d.client() as c:
            for i in range(20):
                c.request({"op": "set", "name": "o%02d" % i, "q": axis_angle([0, 0, 1], i),
                           "ack": True, "id": i})
        with open(self.s.path, "rb") as f:
            self.good = f.read()

    def tearDown(self):
        self.s.close()

    def write(self, data):
        with open(self.s.path, "wb") as f:
            f.write(data)

    def test_truncated_flipped_empty_and_foreign_files_are_refused_naming_the_problem(self):
        cases = [
            (self.good[: len(self.good) // 2], "damaged or was cut short"),
            (self.good[:-1], "damaged or was cut short"),
            (self.good[:40] + bytes([self.good[40] ^ 4]) + self.good[41:],
             "damaged or was cut short"),
            (b"", "empty (0 bytes)"),
            (b'{"objects":[]}\n', "not an orientd state file"),
            (self.good[:8] + b"\x09\x00\x00\x00" + self.good[12:], "newer orientd"),
        ]
        for data, why in cases:
            self.write(data)
            rc, err = refused(self.s.path)
            self.assertEqual(rc, 1, err)
            self.assertIn(self.s.path, err)
            self.assertIn(why, err)
            self.assertIn("--state-reset", err)

    def test_state_reset_moves_a_bad_file_aside_and_starts_empty(self):
        self.write(self.good[:-3])
        with start(self.s.path, "--state-reset") as d, d.client() as c:
            self.assertEqual(c.stats()["objects"], 0)
            self.assertIn("moved aside", d.stderr_text())
        aside = [n for n in os.listdir(self.s.dir) if n.startswith("state.bad-")]
        self.assertEqual(len(aside), 1)
        with open(os.path.join(self.s.dir, aside[0]), "rb") as f:
            self.assertEqual(f.read(), self.good[:-3])  # kept for a post-mortem


if __name__ == "__main__":
    unittest.main()
