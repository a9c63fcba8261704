"""orientd as a process: the listening line (IPv4 and IPv6), --help and --version, usage
errors, a port in use, SIGTERM/SIGINT stopping within one tick, cleanly (exit 0, and no
leak or other report in the sanitizer build), SIGHUP, SIGUSR1 and SIGUSR2 logged and survived,
and SIGQUIT logged and then quitting by the signal."""
import os
import re
import resource
import signal
import socket
import subprocess
import time
import unittest

import harness
from harness import Daemon

README = os.path.join(os.path.dirname(__file__), "..", "..", "README.md")


def run(*args):
    return subprocess.run([harness.ORIENTD] + list(args), capture_output=True, text=True,
                          timeout=10)


def help_flags():
    """The flags orientd --help prints (its one flag table), each with the default it shows."""
    r = run("--help")
    flags = {}
    for m in re.finditer(r"^  (?:-\w, )?\s*(--[\w-]+).*?(?:\(default (\S+)\))?$", r.stdout, re.M):
        flags[m.group(1)] = m.group(2)
    return r, flags


def readme_flags():
    """The flags of the README's flag table, with the default it documents."""
    flags = {}
    for line in open(README, encoding="utf-8"):
        m = re.match(r"^\| `(?:-\w, )?(--[\w-]+)[^`]*` \| ([^|]*?) \|", line)
        if m:
            flags[m.group(1)] = m.group(2)
    return flags


class Process(unittest.TestCase):
    def test_help_lists_every_flag_with_its_default(self):
        r, flags = help_flags()
        self.assertEqual(r.returncode, 0)
        self.assertGreaterEqual(len(flags), 20)
        for f, default in flags.items():
            if f not in ("--help", "--version"):
                self.assertIsNotNone(default, f + " has no default in --help")
        for default in ("127.0.0.1", "47800", "(default 60)", "(default follow)",
                        "(default 100)", "(default 65536)", "(default 1024)", "(default 1000)",
                        "(default 10000)", "(default info)", "(default 1e-06)"):
            self.assertIn(default, r.stdout)

    def test_the_readme_documents_every_flag_with_the_default_of_help(self):
        _, flags = help_flags()
        doc = readme_flags()
        self.assertEqual(sorted(doc), sorted(f for f in flags if f not in ("--help", "--version")))
        for f, default in doc.items():
            said, shown = default.split()[0], flags[f]
            if said.startswith("PREFIX/"):  # an install path: the build's prefix decides it
                self.assertTrue(shown.endswith(said[len("PREFIX"):]), (f, shown))
                continue
            try:
                same = float(said) == float(shown)
            except ValueError:
                same = said == shown
            self.assertTrue(same, f"{f}: README says {default!r}, --help {shown!r}")

    def test_version_prints_the_version(self):
        r = run("--version")
        self.assertEqual(r.returncode, 0)
        self.assertRegex(r.stdout, r"^orientd \d+\.\d+\.\d+\n$")

    def test_a_bad_flag_or_value_is_one_line_and_exit_2(self):
        for args in (["--bogus"], ["--tick-hz", "0"], ["--tick-hz", "1001"], ["--port", "x"],
                     ["--mode", "fast"], ["--bind", "localhost"], ["--smoothing-ms"],
                     ["--log-level", "loud"], ["extra"]):
            r = run(*args)
            self.assertEqual(r.returncode, 2, args)
            self.assertEqual(len(r.stderr.strip().splitlines()), 1, (args, r.stderr))
            self.assertEqual(r.stdout, "")

    def test_the_first_line_names_the_bound_ipv4_address_and_real_port(self):
        with Daemon() as d:
            self.assertRegex(d.listening_line, r"^orientd listening on udp://127\.0\.0\.1:\d+$")
            self.assertNotEqual(d.port, 0)
            with d.client() as c:
                self.assertEqual(c.request({"op": "ping", "id": 1})["op"], "pong")

    def test_ipv6_binds_and_prints_brackets(self):
        try:
            socket.socket(socket.AF_INET6, socket.SOCK_DGRAM).bind(("::1", 0))
        except OSError:
            self.skipTest("no IPv6 loopback here")
        with Daemon("--bind", "::1") as d:
            self.assertRegex(d.listening_line, r"^orientd listening on udp://\[::1\]:\d+$")
            with d.client() as c:
                self.assertEqual(c.family, socket.AF_INET6)
                self.assertEqual(c.request({"op": "ping", "id": 1})["op"], "pong")
                self.assertEqual(c.subscribe()["op"], "subscribed")
                self.assertTrue(c.frames(n=1)[0].full)

    def test_binding_the_ipv6_any_address_serves_ipv4_too(self):
        try:
            socket.socket(socket.AF_INET6, socket.SOCK_DGRAM).bind(("::1", 0))
        except OSError:
            self.skipTest("no IPv6 loopback here")
        with Daemon("--bind", "::") as d:
            self.assertRegex(d.listening_line, r"^orientd listening on udp://\[::\]:\d+$")
            for host in ("127.0.0.1", "::1"):
                with harness.Client((host, d.port)) as c:
                    self.assertEqual(c.request({"op": "ping", "id": 1})["op"], "pong", host)
                    self.assertEqual(c.subscribe()["op"], "subscribed", host)

    def test_a_port_in_use_is_a_runtime_error(self):
        with Daemon() as d:
            r = run("--port", str(d.port))
            self.assertEqual(r.returncode, 1)
            self.assertIn("address already in use", r.stderr.lower())

    def test_the_socket_buffer_size_obtained_is_logged(self):
        d = Daemon("--rcvbuf", "1048576")
        err = d.stop()
        self.assertRegex(err, r"socket buffers: receive \d+ bytes \(asked 1048576\)")

    def stop_after_activity(self, sig):
        with Daemon("--tick-hz", "1", "--mode", "interp") as d, d.client() as c:
            for i in range(50):
                c.send({"op": "set", "name": "o%d" % i, "q": [1, 0, 0, 0], "t": i * 0.01})
            c.subscribe(["o*"])
            c.request({"op": "delete", "name": "o1", "id": 1})
            self.assertTrue(harness.wait_until(lambda: c.stats()["objects"] == 49))
            t0 = time.monotonic()
            err = d.stop(sig=sig)  # asserts exit 0 and no sanitizer report
            took = time.monotonic() - t0
        self.assertLess(took, 1.0, "did not stop within one tick (1 s at --tick-hz 1)")
        return err

    def test_sigterm_stops_within_one_tick_and_exits_0_cleanly(self):
        err = self.stop_after_activity(signal.SIGTERM)
        self.assertIn("SIGTERM", err)

    def test_sigint_stops_too(self):
        err = self.stop_after_activity(signal.SIGINT)
        self.assertIn("SIGINT", err)

    def test_sighup_and_sigusr_are_logged_and_survived_and_sigquit_quits_by_the_signal(self):
        # SIGQUIT's default action dumps core: a core limit of 0 for this daemon keeps a core
        # file out of the working directory (the build tree, or the repository). harness.Daemon
        # takes no preexec_fn, so the limit is lowered here around its start (fork + exec
        # inherit it) and restored at once; nothing else runs meanwhile. The sanitizer build
        # behaves the same: ASan and UBSan handle no SIGQUIT (only crash signals such as SIGSEGV)
        # and ASan turns core dumps off itself on 64-bit (disable_coredump); a death by signal
        # runs no leak check, so its stderr holds no report either.
        cwd_before = set(os.listdir("."))
        soft, hard = resource.getrlimit(resource.RLIMIT_CORE)
        resource.setrlimit(resource.RLIMIT_CORE, (0, hard))
        try:
            d = Daemon()
        finally:
            resource.setrlimit(resource.RLIMIT_CORE, (soft, hard))
        try:
            with d.client() as c:
                for sig, line in ((signal.SIGHUP, "reload: 0 setting(s) changed"),
                                  (signal.SIGUSR1, "SIGUSR1: ignored"),
                                  (signal.SIGUSR2, "SIGUSR2: ignored")):
                    d.proc.send_signal(sig)
                    self.assertTrue(harness.wait_until(lambda: line in d.stderr_text()),
                                    "no %r in the log: %s" % (line, d.stderr_text()))
                    self.assertTrue(d.alive(), sig)
                    pong = c.request({"op": "ping", "id": int(sig)})
                    self.assertEqual((pong or {}).get("op"), "pong", (sig, pong))
                    self.assertEqual(d.stderr_text().count(line), 1, d.stderr_text())
            d.proc.send_signal(signal.SIGQUIT)
            rc = d.proc.wait(10)
            err = d.stderr_text()
        finally:
            if d.alive():
                d.proc.kill()
                d.proc.wait()
            try:
                d.stop()  # closes its pipes; it raises as the exit status is not 0, by design
            except AssertionError:
                pass
        self.assertEqual(rc, -signal.SIGQUIT, err)
        self.assertIn("orientd error: SIGQUIT: quitting with a core dump\n", err)
        self.assertNotIn("stopped after", err)  # not a clean stop
        for m in harness._SANITIZER_MARKS:
            self.assertNotIn(m, err)
        new = set(os.listdir(".")) - cwd_before
        self.assertEqual([f for f in new if f.startswith("core")], [])


if __name__ == "__main__":
    unittest.main()
