"""The examples in the orient package's docstrings and in python/README.md, run as doctests
against a real orientd: this test starts one on a free port and points $ORIENT_HOST and
$ORIENT_PORT (the defaults of orient.Client()) at it. Every example may assume `import
orient`."""
import doctest
import os
import unittest

import support
import orient
import orient.client
import orient.pose
import orient.protocol
import orient.subscription

MODULES = (orient, orient.client, orient.pose, orient.subscription, orient.protocol)
README = os.path.join(support.PYTHON_DIR, "README.md")
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


class Doctests(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = support.Daemon()
        cls.env = {k: os.environ.get(k) for k in ("ORIENT_HOST", "ORIENT_PORT")}
        os.environ["ORIENT_HOST"], os.environ["ORIENT_PORT"] = cls.d.host, str(cls.d.port)

    @classmethod
    def tearDownClass(cls):
        for k, v in cls.env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        cls.d.stop()

    def test_the_docstrings(self):
        attempted = 0
        for m in MODULES:
            with self.subTest(module=m.__name__):
                r = doctest.testmod(m, extraglobs={"orient": orient}, optionflags=FLAGS)
                self.assertEqual(r.failed, 0, m.__name__)
                attempted += r.attempted
        self.assertGreater(attempted, 25)

    def test_the_readme(self):
        r = doctest.testfile(README, module_relative=False, globs={"orient": orient},
                             optionflags=FLAGS)
        self.assertEqual(r.failed, 0)
        self.assertGreater(r.attempted, 10)


if __name__ == "__main__":
    unittest.main()
