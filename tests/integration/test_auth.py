"""orientd with --keys over loopback, and orientctl's --key: a relay between client and daemon
records an authenticated set and replays it later (replayed, or bad_cookie from elsewhere); any
single flipped byte is refused; a wrong, unknown or missing key is refused when anonymous writes
are off; write and read globs hold (a subscriber never receives a name it may not read, a get of
one is forbidden); forged unsigned datagrams from a key's address cannot make its updates stale;
SIGHUP adds and removes a key without dropping subscribers; the Python snippet of
docs/PROTOCOL.md runs as written; and orientctl keygen, --key, --key-file and $ORIENT_KEY."""
import hashlib
import json
import os
import re
import signal
import socket
import stat
import subprocess
import tempfile
import threading
import time
import unittest

import harness
from harness import Daemon

ORIENTCTL = os.environ.get("ORIENTCTL") or os.path.join(harness.REPO, "build", "client",
                                                        "orientctl")
PROTOCOL = os.path.join(harness.REPO, "docs", "PROTOCOL.md")
SECRET = bytes(range(32))
OTHER = bytes(range(1, 33))


def key_line(name, secret, *perms):
    return "%s %s %s\n" % (name, secret.hex(), " ".join(perms))


class Keys:
    """A key file in a private temporary directory (mode 600), rewritable for SIGHUP."""

    def __init__(self, text):
        self.dir = tempfile.mkdtemp(prefix="orient-auth-")
        self.path = os.path.join(self.dir, "keys")
        self.write(text)

    def write(self, text):
        with open(self.path, "w") as f:
            f.write(text)
        os.chmod(self.path, 0o600)

    def close(self):
        for name in os.listdir(self.dir):
            os.unlink(os.path.join(self.dir, name))
        os.rmdir(self.dir)


_last_ctr = [0]


def signed(msg, key="arm", secret=SECRET, ctr=None):
    """The bytes of msg signed as docs/PROTOCOL.md says: tag last, over "tag":"". The counter
    is the time in microseconds, strictly increasing, as orientctl's (and the snippet's)."""
    if ctr is None:
        ctr = max(time.time_ns() // 1000, _last_ctr[0] + 1)
        _last_ctr[0] = ctr
    body = json.dumps(dict(msg, key=key, ctr=ctr, tag=""), separators=(",", ":")).encode()
    tag = hashlib.blake2b(body, key=secret, digest_size=16).hexdigest().encode()
    return body[:-3] + b'"' + tag + b'"}'


class Relay:
    """A UDP relay between one client and the daemon that keeps every client datagram, so a
    test can send one again later, from the relay's own address."""

    def __init__(self, daemon_addr):
        self.daemon = daemon_addr
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.addr = self.sock.getsockname()
        self.client = None
        self.recorded = []
        self.stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self.stop:
            try:
                data, src = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            if src == self.daemon:
                if self.client:
                    self.sock.sendto(data, self.client)
            else:
                self.client = src
                self.recorded.append(data)
                self.sock.sendto(data, self.daemon)

    def replay(self, data):
        self.sock.sendto(data, self.daemon)

    def close(self):
        self.stop = True
        self.thread.join()
        self.sock.close()


class Authenticated(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.keys = Keys(key_line("arm", SECRET, "write:arm/*", "read:arm/*") +
                        key_line("ops", SECRET, "admin", "read:*", "write:public/*"))
        cls.d = Daemon("--keys", cls.keys.path, "--anonymous", "read:public/*")

    @classmethod
    def tearDownClass(cls):
        cls.d.stop()
        cls.keys.close()

    def setUp(self):
        self.c = self.d.client()

    def tearDown(self):
        self.c.close()

    def test_a_recorded_set_replayed_later_is_refused(self):
        relay = Relay(self.d.addr)
        try:
            via = harness.Client(relay.addr)
            cookie = via.cookie()
            dgram = signed({"op": "set", "name": "arm/replay", "q": [1, 0, 0, 0], "ack": True,
                            "cookie": cookie, "id": 1})
            via.send(dgram)
            self.assertEqual(via.recv_json()["op"], "ack")
            n = len(relay.recorded)
            relay.replay(relay.recorded[n - 1])  # the same bytes, from the same address
            self.assertEqual(via.recv_json()["code"], "replayed")
            other = self.d.client()
            other.send(dgram)  # from another address: its cookie proves nothing there
            self.assertEqual(other.recv_json()["code"], "bad_cookie")
            other.close()
            via.close()
        finally:
            relay.close()

    def test_any_single_flipped_byte_is_refused(self):
        cookie = self.c.cookie()
        dgram = signed({"op": "set", "name": "arm/flip", "q": [1, 0, 0, 0], "ack": True,
                        "cookie": cookie, "id": 2})
        applied = 0
        for i in range(len(dgram)):
            b = bytearray(dgram)
            b[i] ^= 0x01
            self.c.send(bytes(b))
            r = self.c.recv_json(timeout=1.0)
            self.assertIsNotNone(r, i)
            applied += r.get("op") == "ack"
        self.assertEqual(applied, 0)
        self.c.send(dgram)
        self.assertEqual(self.c.recv_json()["op"], "ack")  # the untouched one is fine

    def test_wrong_unknown_or_missing_keys_and_anonymous_writes_are_refused(self):
        before = self.ops_stats()
        cookie = self.c.cookie()
        base = {"op": "set", "name": "arm/k", "q": [1, 0, 0, 0], "ack": True, "cookie": cookie}
        cases = [
            (signed(base, secret=OTHER), "bad_auth"),  # the key exists: counted against it
            (signed(base, key="nobody"), "bad_auth"),
            (json.dumps(dict(base, key="arm", ctr=5)).encode(), "bad_auth"),  # no tag
            (json.dumps(base).encode(), "forbidden"),  # anonymous may not write
        ]
        for dgram, code in cases:
            self.c.send(dgram)
            r = self.c.recv_json()
            self.assertEqual((r["op"], r["code"]), ("error", code), dgram)
        after = self.ops_stats()
        self.assertEqual(after["rejected"]["bad_auth"] - before["rejected"]["bad_auth"], 3)
        self.assertEqual(after["rejected"]["forbidden"] - before["rejected"]["forbidden"], 1)
        self.assertEqual(after["keys"]["arm"]["rejects"] - before["keys"]["arm"]["rejects"], 1)
        self.assertEqual(after["keys"]["arm"]["updates"], before["keys"]["arm"]["updates"])
        r = self.c.request({"op": "get", "name": "arm/k", "id": "g"})
        self.assertEqual(r["code"], "forbidden")  # anonymous may read public/* only

    def ops_stats(self):
        cookie = self.c.cookie()
        self.c.send(signed({"op": "stats", "cookie": cookie, "id": "st"}, key="ops"))
        r = self.c.recv_json()
        self.assertEqual(r["op"], "stats", r)
        return r

    def test_write_and_read_globs_hold_for_get_set_and_frames(self):
        cookie = self.c.cookie()
        self.c.send(signed({"op": "set", "name": "leg/x", "q": [1, 0, 0, 0], "ack": True,
                            "cookie": cookie}))
        self.assertEqual(self.c.recv_json()["code"], "forbidden")
        self.c.send(signed({"op": "set", "name": "arm/seen", "q": [0, 1, 0, 0], "ack": True,
                            "cookie": cookie}))
        self.assertEqual(self.c.recv_json()["op"], "ack")
        self.c.send(signed({"op": "get", "name": "public/anything", "cookie": cookie}))
        self.assertEqual(self.c.recv_json()["code"], "forbidden")
        # An anonymous viewer subscribes to everything and sees only public/ names; the arm
        # key's subscription sees only arm/ names; a list is filtered the same way.
        viewer = self.d.client()
        self.assertEqual(viewer.subscribe(filter="*")["op"], "subscribed")
        arm = self.d.client()
        arm_cookie = arm.cookie()
        arm.send(signed({"op": "subscribe", "filter": "*", "cookie": arm_cookie, "id": "s"}))
        self.assertEqual(arm.recv_json()["op"], "subscribed")
        self.c.send(signed({"op": "set", "name": "arm/hidden", "q": [0, 0, 1, 0],
                            "cookie": cookie}))
        self.c.send(signed({"op": "set", "name": "public/door", "q": [0, 0, 0, 1],
                            "cookie": cookie}, key="ops"))
        seen = {"viewer": set(), "arm": set()}
        for who, cl in (("viewer", viewer), ("arm", arm)):
            want = "public/door" if who == "viewer" else "arm/hidden"
            for f in cl.frames(until=lambda f: want in f.objects, timeout=2.0):
                seen[who].update(f.objects)
        self.assertEqual(seen["viewer"], {"public/door"})
        self.assertTrue({"arm/seen", "arm/hidden"} <= seen["arm"], seen["arm"])
        self.assertEqual([n for n in seen["arm"] if not n.startswith("arm/")], [])
        r = viewer.handshake({"op": "list", "id": "l"})
        self.assertEqual(r["names"], ["public/door"])
        viewer.close()
        arm.close()

    def test_the_python_snippet_of_the_protocol_document_runs(self):
        with open(PROTOCOL, encoding="utf-8") as f:
            text = f.read()
        i = text.index("In Python (standard library only):")
        code = text[text.index("```python", i) + 9:text.index("```", text.index("```python", i) + 9)]
        code = code.replace('ADDR = ("127.0.0.1", 47800)', "ADDR = %r" % (self.d.addr,))
        code = code.replace('key="arm-controller"', 'key="arm"')
        out = subprocess.run(["python3", "-c", code], capture_output=True, text=True, timeout=10)
        self.assertEqual(out.returncode, 0, out.stderr)
        self.assertIn('"op":"ack"', out.stdout)


class Forgery(unittest.TestCase):
    """The worst case for a key's seq: anonymous writes allowed, so a forged unsigned datagram
    with the key's own address and a seq far ahead is applied (as anonymous)."""

    def test_forged_unsigned_datagrams_from_a_keys_address_cannot_make_it_stale(self):
        keys = Keys(key_line("arm", SECRET, "write:arm/*", "read:arm/*"))
        try:
            with Daemon("--keys", keys.path, "--anonymous", "write:* read:*") as d, \
                    d.client() as c:
                cookie = c.cookie()
                for s in range(1, 6):
                    c.send(signed({"op": "set", "name": "arm/seq", "q": [1, 0, 0, 0], "seq": s,
                                   "cookie": cookie}))
                forged = {"op": "set", "name": "arm/seq", "q": [0, 0, 0, 1], "seq": 2147483000,
                          "ack": True, "id": "forged"}
                self.assertEqual(c.request(forged)["op"], "ack")
                for s in range(6, 11):
                    q = [0, 1, 0, 0] if s % 2 else [0, 0, 1, 0]
                    c.send(signed({"op": "set", "name": "arm/seq", "q": q, "seq": s, "ack": True,
                                   "cookie": cookie, "id": s, "teleport": True}))
                    self.assertEqual(c.recv_json()["op"], "ack", s)  # never stale
                    r = c.handshake({"op": "get", "name": "arm/seq", "id": "g%d" % s})
                    self.assertEqual(r["q"], q)
                # Without a key the same forgery works, as the protocol documents for seq.
                c.send({"op": "set", "name": "anon", "q": [1, 0, 0, 0], "seq": 1})
                c.send({"op": "set", "name": "anon", "q": [1, 0, 0, 0], "seq": 2147483000})
                r = c.request({"op": "set", "name": "anon", "q": [0, 1, 0, 0], "seq": 2,
                               "ack": True, "id": "late"})
                self.assertEqual(r["code"], "stale")
        finally:
            keys.close()


class Reload(unittest.TestCase):
    def test_sighup_adds_and_removes_a_key_without_dropping_subscribers(self):
        keys = Keys(key_line("old", SECRET, "read:*", "write:*"))
        try:
            with Daemon("--keys", keys.path) as d, d.client() as viewer, d.client() as c:
                cookie = viewer.cookie()
                viewer.send(signed({"op": "subscribe", "cookie": cookie, "id": "sub"}, key="old"))
                self.assertEqual(viewer.request({"op": "ping", "id": "x"}) is not None, True)
                keys.write(key_line("new", OTHER, "read:*", "write:*"))
                d.proc.send_signal(signal.SIGHUP)
                self.assertTrue(harness.wait_until(lambda: "reloaded" in d.stderr_text()))
                cookie = c.cookie()
                c.send(signed({"op": "set", "name": "n/a", "q": [1, 0, 0, 0], "ack": True,
                               "cookie": cookie}, key="new", secret=OTHER))
                self.assertEqual(c.recv_json()["op"], "ack")
                c.send(signed({"op": "set", "name": "n/b", "q": [1, 0, 0, 0], "ack": True,
                               "cookie": cookie}, key="old"))
                self.assertEqual(c.recv_json()["code"], "bad_auth")  # removed
                frames = viewer.frames(until=lambda f: "n/a" in f.objects, timeout=2.0)
                self.assertTrue(any("n/a" in f.objects for f in frames))  # still subscribed
                keys.write("broken\n")
                d.proc.send_signal(signal.SIGHUP)
                self.assertTrue(harness.wait_until(lambda: "not reloaded" in d.stderr_text()))
                c.send(signed({"op": "set", "name": "n/c", "q": [1, 0, 0, 0], "ack": True,
                               "cookie": c.cookie()}, key="new", secret=OTHER))
                self.assertEqual(c.recv_json()["op"], "ack")  # the old keys stayed in force
        finally:
            keys.close()

    def test_a_bad_key_file_stops_the_daemon_at_start_naming_it(self):
        keys = Keys(key_line("a", SECRET, "read:*") + "b nothex read:*\n")
        try:
            p = subprocess.run([harness.ORIENTD, "--port", "0", "--keys", keys.path],
                               capture_output=True, text=True, timeout=10)
            self.assertEqual(p.returncode, 1)
            self.assertIn(keys.path + ":2:", p.stderr)
            keys.write(key_line("a", SECRET, "read:*"))
            os.chmod(keys.path, 0o644)
            p = subprocess.run([harness.ORIENTD, "--port", "0", "--keys", keys.path],
                               capture_output=True, text=True, timeout=10)
            self.assertEqual(p.returncode, 1)
            self.assertIn("readable or writable by group or others", p.stderr)
        finally:
            keys.close()


class Orientctl(unittest.TestCase):
    def ctl(self, *args, env=None):
        e = dict(os.environ)
        e.update(env or {})
        return subprocess.run([ORIENTCTL, "-p", str(self.d.port)] + list(args),
                              capture_output=True, text=True, timeout=10, env=e)

    def test_keygen_key_and_key_file_sign_every_command(self):
        p = subprocess.run([ORIENTCTL, "keygen", "arm", "write:arm/*", "read:*"],
                           capture_output=True, text=True, timeout=10)
        self.assertEqual(p.returncode, 0, p.stderr)
        line = p.stdout
        self.assertRegex(line, r"^arm [0-9a-f]{64} write:arm/\* read:\*\n$")
        keys = Keys(line)
        try:
            with Daemon("--keys", keys.path) as self.d:
                r = self.ctl("set", "arm/a", "--quat", "1", "0", "0", "0")
                self.assertEqual(r.returncode, 1)
                self.assertIn("forbidden", r.stderr)
                r = self.ctl("--key", "arm", "--key-file", keys.path, "set", "arm/a", "--quat",
                             "0", "1", "0", "0")
                self.assertEqual(r.returncode, 0, r.stderr)
                r = self.ctl("get", "arm/a", env={"ORIENT_KEY": "arm",
                                                  "ORIENT_KEY_FILE": keys.path})
                self.assertEqual(r.returncode, 0, r.stderr)
                self.assertIn("q               0 1 0 0", r.stdout)
                r = self.ctl("--key-file", keys.path, "send",
                             '{"op":"set","name":"arm/b","q":[1,0,0,0],"ack":true}')
                self.assertEqual(r.returncode, 0, r.stderr)  # one key in the file: it is used
                self.assertIn('"op":"ack"', r.stdout)
                r = self.ctl("--key", "arm", "--key-file", keys.path, "set", "leg/a", "--quat",
                             "1", "0", "0", "0")
                self.assertEqual(r.returncode, 1)
                os.chmod(keys.path, 0o644)
                r = self.ctl("--key", "arm", "--key-file", keys.path, "ping")
                self.assertEqual(r.returncode, 2)
                self.assertIn("readable or writable by group or others", r.stderr)
        finally:
            keys.close()


if __name__ == "__main__":
    unittest.main()
