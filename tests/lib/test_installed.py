"""The installed liborient, as a user outside the source tree gets it: `cmake --install BUILD
--prefix TMP`, then tests/lib/installed/consumer.c compiled with nothing but
`cc consumer.c $(pkg-config --cflags --libs liborient)` (PKG_CONFIG_PATH=TMP/lib/pkgconfig),
run against a real orientd; the installed orientctl and Python package work from the prefix;
and removing what install_manifest.txt lists (make uninstall's way) leaves the prefix empty.
The build folder's own install_manifest.txt is kept as it was."""
import glob
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "integration"))
import harness  # noqa: E402  (after the path is set)

BUILD = os.environ["ORIENT_BUILD_DIR"]
CC = os.environ.get("CC", "cc")
# The sanitizer build's library needs its runtime in the program too.
CFLAGS = os.environ.get("ORIENT_CONSUMER_CFLAGS", "").split()


def run(cmd, **kw):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120, **kw)
    if p.returncode != 0:
        raise AssertionError("%s exited %d:\n%s%s" % (cmd, p.returncode, p.stdout, p.stderr))
    return p.stdout


class Installed(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="orient-install-")
        cls.prefix = os.path.join(cls.tmp, "prefix")
        manifest = os.path.join(BUILD, "install_manifest.txt")
        saved = None
        if os.path.exists(manifest):
            with open(manifest, "rb") as f:
                saved = f.read()
        try:
            run(["cmake", "--install", BUILD, "--prefix", cls.prefix])
            with open(manifest, encoding="utf-8") as f:
                cls.files = [line for line in f.read().split("\n") if line]
        finally:
            if saved is None:
                os.unlink(manifest)
            else:
                with open(manifest, "wb") as f:
                    f.write(saved)
        pcs = glob.glob(os.path.join(cls.prefix, "lib*", "**", "liborient.pc"), recursive=True)
        assert len(pcs) == 1, pcs
        cls.pcdir = os.path.dirname(pcs[0])
        cls.libdir = os.path.dirname(cls.pcdir)
        cls.env = dict(os.environ, PKG_CONFIG_PATH=cls.pcdir, LD_LIBRARY_PATH=cls.libdir)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def test_a_program_outside_the_tree_builds_with_pkg_config_alone(self):
        flags = run(["pkg-config", "--cflags", "--libs", "liborient"], env=self.env).split()
        self.assertIn("-lorient", flags)
        exe = os.path.join(self.tmp, "consumer")
        src = os.path.join(self.tmp, "consumer.c")   # copied out: no source-tree include path
        shutil.copy(os.path.join(HERE, "installed", "consumer.c"), src)
        run([CC, "-Wall", "-Werror"] + CFLAGS + [src, "-o", exe] + flags + ["-lm"], env=self.env)
        with harness.Daemon("--tick-hz", "50") as d:
            out = run([exe, str(d.port)], env=self.env)
        self.assertRegex(out, r"^ok \d+\.\d+\.\d+\n$")

    def test_the_prefix_holds_every_piece(self):
        rel = sorted(os.path.relpath(f, self.prefix) for f in self.files)
        for want in ("bin/orientd", "bin/orientctl", "include/orient/orient.h",
                     "include/orient/orient_uv.h", "include/orient/quat.h",
                     "lib/python3/dist-packages/orient/__init__.py", "share/man/man8/orientd.8",
                     "share/man/man1/orientctl.1", "lib/systemd/system/orientd.service",
                     "etc/orientd/orientd.conf"):
            self.assertIn(want, rel)
        self.assertTrue(any(r.endswith("liborient.a") for r in rel))
        self.assertTrue(any(r.endswith("liborient.so.0") for r in rel))
        with open(os.path.join(self.pcdir, "liborient.pc"), encoding="utf-8") as f:
            self.assertIn("prefix=" + self.prefix + "\n", f.read())

    def test_the_unit_starts_the_installed_orientd_with_the_installed_settings(self):
        with open(os.path.join(self.prefix, "lib", "systemd", "system", "orientd.service")) as f:
            unit = f.read()
        self.assertIn("ExecStart=%s/bin/orientd --config %s/etc/orientd/orientd.conf "
                      % (self.prefix, self.prefix), unit)

    def test_a_second_install_keeps_the_administrators_settings(self):
        conf = os.path.join(self.tmp, "again", "etc", "orientd", "orientd.conf")
        manifest = os.path.join(BUILD, "install_manifest.txt")
        saved = open(manifest, "rb").read() if os.path.exists(manifest) else None
        try:
            run(["cmake", "--install", BUILD, "--prefix", os.path.join(self.tmp, "again")])
            with open(conf, "w") as f:
                f.write("tick-hz = 30\n")
            out = run(["cmake", "--install", BUILD, "--prefix", os.path.join(self.tmp, "again")])
        finally:
            if saved is None:
                os.unlink(manifest)
            else:
                with open(manifest, "wb") as f:
                    f.write(saved)
        self.assertIn("Kept: " + conf, out)
        with open(conf) as f:
            self.assertEqual(f.read(), "tick-hz = 30\n")

    def test_the_installed_programs_and_package_run(self):
        with harness.Daemon() as d:
            run([os.path.join(self.prefix, "bin", "orientctl"), "-p", str(d.port), "ping"])
            code = ("import orient, sys; c = orient.Client('127.0.0.1', %d); c.ping(); "
                    "assert orient.__file__.startswith(sys.argv[1]), orient.__file__" % d.port)
            site = os.path.join(self.prefix, "lib", "python3", "dist-packages")
            run([sys.executable, "-c", code, site], env=dict(self.env, PYTHONPATH=site),
                cwd=self.tmp)

    def test_what_the_manifest_lists_is_all_there_is_to_remove(self):
        copy = os.path.join(self.tmp, "copy")
        shutil.copytree(self.prefix, copy, symlinks=True)
        for f in self.files:
            os.unlink(os.path.join(copy, os.path.relpath(f, self.prefix)))
        left = [os.path.join(r, f) for r, _, fs in os.walk(copy) for f in fs]
        self.assertEqual(left, [])


if __name__ == "__main__":
    unittest.main()
