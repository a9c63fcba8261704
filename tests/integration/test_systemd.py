"""orientd under a service manager, over a notify socket of our own (the protocol systemd
speaks: one datagram of VAR=value lines per sd_notify): READY=1 once the socket is bound and
the state loaded, with a STATUS= counting the objects; WATCHDOG=1 at half of WATCHDOG_USEC and
none while the loop is stopped; STATUS= following the objects and subscribers; RELOADING=1 and
READY=1 around a SIGHUP; STOPPING=1 on SIGTERM; a notify socket that is gone is logged once and
changes nothing else."""
import os
import select
import shutil
import signal
import socket
import tempfile
import time
import unittest

from harness import Daemon, wait_until

WATCHDOG_S = 1.0


class NotifySocket:
    """An AF_UNIX datagram socket where orientd's sd_notify messages arrive."""

    def __init__(self, directory):
        self.path = os.path.join(directory, "notify")
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(self.path)
        self.messages = []  # (arrival, {VAR: value})

    def pump(self, timeout=0.0):
        while True:
            r, _, _ = select.select([self.sock], [], [], timeout)
            if not r:
                return
            data = self.sock.recv(4096).decode()
            fields = dict(line.split("=", 1) for line in data.split("\n") if line)
            self.messages.append((time.monotonic(), fields))
            timeout = 0.0

    def wait_for(self, var, value=None, timeout=5.0, after=0):
        """The first message from index `after` on that sets var (to value, if given)."""
        deadline = time.monotonic() + timeout
        while True:
            for i in range(after, len(self.messages)):
                f = self.messages[i][1]
                if var in f and (value is None or f[var] == value):
                    return i, f
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError("no %s=%s in %r" % (var, value, self.messages))
            self.pump(min(left, 0.05))

    def close(self):
        self.sock.close()


class Notify(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="orient-notify-")
        self.ns = NotifySocket(self.dir)
        self.env = {"NOTIFY_SOCKET": self.ns.path, "WATCHDOG_USEC": str(int(WATCHDOG_S * 1e6))}

    def tearDown(self):
        self.ns.close()
        shutil.rmtree(self.dir)

    def test_ready_after_the_state_is_loaded_then_status_reload_and_stopping(self):
        state = os.path.join(self.dir, "state")
        with Daemon("--state", state, "--mode", "snap") as d, d.client() as c:
            for name in ("a", "b", "c"):
                c.request({"op": "set", "name": name, "q": [1, 0, 0, 0], "ack": True})
        self.ns.pump()
        self.ns.messages.clear()
        d = Daemon("--state", state, env=self.env)
        try:
            _, ready = self.ns.wait_for("READY", "1")
            self.assertIn("serving 3 objects to 0 subscribers on udp://127.0.0.1:%d" % d.port,
                          ready["STATUS"])
            with d.client() as c:
                c.subscribe()
                c.request({"op": "set", "name": "d", "q": [1, 0, 0, 0], "ack": True})
                self.ns.wait_for("STATUS", "serving 4 objects to 1 subscriber on udp://127.0.0.1:%d"
                                 % d.port)
            n = len(self.ns.messages)
            d.proc.send_signal(signal.SIGHUP)
            i, reloading = self.ns.wait_for("RELOADING", "1", after=n)
            self.assertGreater(int(reloading["MONOTONIC_USEC"]), 0)
            self.ns.wait_for("READY", "1", after=i + 1)
        finally:
            d.stop()
        self.ns.wait_for("STOPPING", "1")

    def test_the_watchdog_is_pinged_at_half_its_interval_from_the_tick(self):
        with Daemon(env=self.env) as d:
            self.ns.wait_for("READY", "1")
            self.assertIn("systemd watchdog: 1.000 s, pinged every 0.500 s", d.stderr_text())
            start = time.monotonic()
            while time.monotonic() - start < 2.6:
                self.ns.pump(0.1)
            pings = [t for t, f in self.ns.messages if f.get("WATCHDOG") == "1"]
            self.assertGreaterEqual(len(pings), 4, self.ns.messages)
            gaps = [b - a for a, b in zip(pings, pings[1:])]
            # never more often than half the interval, never late enough for systemd to act
            self.assertGreater(min(gaps), WATCHDOG_S / 2 * 0.9, gaps)
            self.assertLess(max(gaps), WATCHDOG_S, gaps)
            # a stopped loop stops pinging (systemd would then restart it)
            d.proc.send_signal(signal.SIGSTOP)
            self.ns.pump(0.1)
            n = len(self.ns.messages)
            self.ns.pump(WATCHDOG_S * 1.5)
            self.assertEqual(len(self.ns.messages), n)
            d.proc.send_signal(signal.SIGCONT)
            self.ns.wait_for("WATCHDOG", "1", after=n)

    def test_without_a_watchdog_no_pings_and_a_missing_socket_is_logged_once(self):
        env = {"NOTIFY_SOCKET": self.ns.path}
        with Daemon(env=env) as d:
            self.ns.wait_for("READY", "1")
            self.ns.pump(0.7)
            self.assertFalse([f for _, f in self.ns.messages if "WATCHDOG" in f])
            self.assertNotIn("watchdog", d.stderr_text())
        gone = os.path.join(self.dir, "gone")
        with Daemon(env={"NOTIFY_SOCKET": gone, "WATCHDOG_USEC": "200000"}) as d, d.client() as c:
            self.assertTrue(wait_until(lambda: "sd_notify:" in d.stderr_text()))
            ticks = c.stats()["ticks"]  # 30 ticks at 60 Hz: five pings due, all failing
            self.assertTrue(wait_until(lambda: c.stats()["ticks"] >= ticks + 30))
            self.assertEqual(d.stderr_text().count("sd_notify:"), 1)
            self.assertEqual(c.request({"op": "ping", "id": 1})["op"], "pong")


if __name__ == "__main__":
    unittest.main()
