"""What ships with orientd besides the binaries: the systemd unit passes `systemd-analyze verify`
(with its Documentation= man pages found) and its hardening scores as systemd's "OK"; the man
pages render without a warning under `man -l` and name every flag and every command; the
settings file shows every setting commented out at its true default (uncommented, it starts a
daemon whose settings are those of a daemon without it); the Debian package (cpack, as `make
deb` builds it) holds every piece, declares its conffile and dependencies, and, unpacked into a
scratch root with `dpkg-deb -x`, its orientd and orientctl run and print their version."""
import os
import re
import shutil
import subprocess
import tempfile
import unittest

import harness
from harness import Daemon

BUILD = os.environ.get("ORIENT_BUILD") or os.path.join(harness.REPO, "build")
ORIENTCTL = os.environ.get("ORIENTCTL") or os.path.join(BUILD, "client", "orientctl")
MAN = os.path.join(BUILD, "man")
UNIT = os.path.join(BUILD, "systemd", "orientd-build.service")
CONF = os.path.join(harness.REPO, "systemd", "orientd.conf")


def run(*cmd, env=None):
    e = dict(os.environ, **(env or {}))
    return subprocess.run(list(cmd), capture_output=True, text=True, env=e, timeout=60)


def flags():
    """Every long flag of orientd --help, without its dashes."""
    out = run(harness.ORIENTD, "--help").stdout
    return re.findall(r"^\s+(?:-\w, )?--([a-z-]+)", out, re.M)


@unittest.skipUnless(shutil.which("systemd-analyze"), "no systemd-analyze")
class Unit(unittest.TestCase):
    def test_the_unit_verifies_with_its_man_pages(self):
        r = run("systemd-analyze", "verify", UNIT, env={"MANPATH": MAN})
        self.assertEqual((r.returncode, r.stdout + r.stderr), (0, ""))

    def test_the_unit_is_hardened(self):
        r = run("systemd-analyze", "security", "--offline=yes", "--no-pager", UNIT)
        if "--offline" in r.stderr:
            self.skipTest("systemd-analyze security has no --offline here")
        m = re.search(r"Overall exposure level for \S+: ([0-9.]+) (\w+)", r.stdout)
        self.assertIsNotNone(m, r.stdout[-2000:] + r.stderr)
        self.assertLess(float(m.group(1)), 2.0, r.stdout)  # systemd calls up to 2.0 "OK"
        with open(UNIT) as f:
            unit = f.read()
        for line in ("Type=notify", "WatchdogSec=", "DynamicUser=yes", "StateDirectory=orientd",
                     "ProtectSystem=strict", "NoNewPrivileges=yes",
                     "RestrictAddressFamilies=AF_INET AF_INET6 AF_UNIX"):
            self.assertIn(line, unit)


@unittest.skipUnless(shutil.which("man"), "no man")
class ManPages(unittest.TestCase):
    def render(self, page):
        r = run("man", "--warnings", "-l", page, env={"MANWIDTH": "80", "MAN_KEEP_FORMATTING": ""})
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stderr, "", "groff warnings in %s" % page)
        return r.stdout

    def test_orientd_8_names_every_flag_and_the_service_sections(self):
        text = self.render(os.path.join(MAN, "man8", "orientd.8"))
        for f in flags():
            self.assertIn("--" + f, text)
        for section in ("SYNOPSIS", "OPTIONS", "CONFIGURATION FILE", "SIGNALS", "ENVIRONMENT",
                        "FILES", "EXIT STATUS", "SEE ALSO"):
            self.assertIn("\n" + section + "\n", text)

    def test_orientctl_1_names_every_command_with_its_help(self):
        text = self.render(os.path.join(MAN, "man1", "orientctl.1"))
        out = run(ORIENTCTL, "--help").stdout
        commands = re.findall(r"^  (\w+)\s", out.split("Commands:")[1], re.M)
        self.assertGreater(len(commands), 10)
        for c in commands:
            self.assertIn("\n   %s\n" % c, text)  # its subsection
            self.assertIn("orientctl [OPTIONS] %s" % c, text)


def version():
    return run(harness.ORIENTD, "--version").stdout.split()[-1]


@unittest.skipUnless(shutil.which("cpack") and shutil.which("dpkg-deb"), "no cpack or dpkg-deb")
class DebianPackage(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="orient-deb-")
        manifest = os.path.join(BUILD, "install_manifest.txt")
        saved = None
        if os.path.exists(manifest):
            with open(manifest, "rb") as f:
                saved = f.read()
        try:
            r = run("cpack", "-G", "DEB", "-B", cls.tmp, "--config",
                    os.path.join(BUILD, "CPackConfig.cmake"))
        finally:
            if saved is None:
                if os.path.exists(manifest):
                    os.unlink(manifest)
            else:
                with open(manifest, "wb") as f:
                    f.write(saved)
        assert r.returncode == 0, r.stdout + r.stderr
        cls.deb = os.path.join(cls.tmp, "orientd_%s_%s.deb" % (
            version(), run("dpkg", "--print-architecture").stdout.strip()))
        cls.root = os.path.join(cls.tmp, "root")
        r = run("dpkg-deb", "-x", cls.deb, cls.root)
        assert r.returncode == 0, r.stderr

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def field(self, name):
        return run("dpkg-deb", "--field", self.deb, name).stdout.strip()

    def test_the_unpacked_programs_run(self):
        for prog in ("orientd", "orientctl"):
            r = run(os.path.join(self.root, "usr", "bin", prog), "--version")
            self.assertEqual((r.returncode, r.stdout), (0, "%s %s\n" % (prog, version())))

    def test_it_holds_every_piece_with_the_settings_as_a_conffile(self):
        files = {os.path.relpath(os.path.join(d, f), self.root)
                 for d, _, fs in os.walk(self.root) for f in fs}
        for want in ("usr/bin/orientd", "usr/bin/orientctl", "usr/include/orient/orient.h",
                     "usr/share/man/man8/orientd.8", "usr/share/man/man1/orientctl.1",
                     "usr/lib/systemd/system/orientd.service", "etc/orientd/orientd.conf",
                     "usr/lib/python3/dist-packages/orient/__init__.py"):
            self.assertIn(want, files)
        self.assertTrue(any(f.endswith("liborient.so.0") for f in files), files)
        self.assertTrue(any(f.endswith("pkgconfig/liborient.pc") for f in files), files)
        with open(os.path.join(self.root, "usr", "lib", "systemd", "system",
                               "orientd.service")) as f:
            self.assertIn("ExecStart=/usr/bin/orientd --config /etc/orientd/orientd.conf ",
                          f.read())
        r = run("dpkg-deb", "--ctrl-tarfile", self.deb)
        self.assertEqual(r.returncode, 0)
        ctrl = os.path.join(self.tmp, "control")
        self.assertEqual(run("dpkg-deb", "-e", self.deb, ctrl).returncode, 0)
        with open(os.path.join(ctrl, "conffiles")) as f:
            self.assertEqual(f.read().split(), ["/etc/orientd/orientd.conf"])

    def test_it_depends_on_the_libraries_it_links(self):
        depends = self.field("Depends")
        for lib in ("libuv1", "libcjson1", "libsodium23", "libsystemd0", "python3"):
            self.assertIn(lib, depends)
        self.assertEqual(self.field("Package"), "orientd")
        self.assertEqual(self.field("Version"), version())


class SettingsFile(unittest.TestCase):
    def test_every_setting_is_there_at_its_default(self):
        with open(CONF) as f:
            text = f.read()
        shown = dict(re.findall(r"^# ([a-z-]+) = (\S+)", text, re.M))
        for f in flags():
            if f not in ("help", "version", "config", "state", "http-root"):
                self.assertIn(f, shown, "orientd.conf does not show %s" % f)
        with Daemon() as d, d.client() as c:
            defaults = c.stats()["settings"]
        uncommented = "".join(
            "%s = %s\n" % (k, v) for k, v in shown.items() if defaults.get(k) is not None)
        # http-root's default is where this build installs the viewer: the file names it in words
        want = {k for k, v in defaults.items() if v is not None and k != "http-root"}
        self.assertEqual({line.split(" = ")[0] for line in uncommented.splitlines()}, want)
        tmp = tempfile.mkdtemp(prefix="orient-conf-")
        try:
            path = os.path.join(tmp, "orientd.conf")
            with open(path, "w") as f:
                f.write(uncommented)
            with Daemon("--config", path) as d, d.client() as c:
                got = c.stats()["settings"]
        finally:
            shutil.rmtree(tmp)
        self.assertEqual(got["config"], path)
        got["config"] = defaults["config"]
        self.assertEqual(got, defaults)


if __name__ == "__main__":
    unittest.main()
