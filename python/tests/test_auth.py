"""orient against orientd --keys: signed requests from a key file (mode 600), permissions,
wrong secrets, anonymous access, signed fire-and-forget updates, subscriptions that carry
only readable names, and one key shared by a client and its subscription without a single
replayed counter."""
import os
import tempfile
import unittest

import support
import orient

ADMIN = bytes(range(32))
ARM = bytes(range(32, 64))
VIEWER = bytes(range(64, 96))


class Auth(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.TemporaryDirectory()
        cls.keys = support.write_key_file(
            os.path.join(cls.dir.name, "keys"),
            support.key_line("ops", ADMIN, "admin", "read:*", "write:*")
            + support.key_line("arm-controller", ARM, "write:arm/*", "read:arm/*")
            + support.key_line("viewer", VIEWER, "read:pub/*"))
        cls.d = support.Daemon("--keys", cls.keys, "--anonymous", "read:pub/*")
        cls.ops = support.client(cls.d, key="ops", key_file=cls.keys)

    @classmethod
    def tearDownClass(cls):
        cls.ops.close()
        cls.d.stop()
        cls.dir.cleanup()

    def client(self, **kw):
        c = support.client(self.d, **kw)
        self.addCleanup(c.close)
        return c

    def key_file(self, name, secret, *perms, mode=0o600):
        path = os.path.join(self.dir.name, "key-" + name)
        return support.write_key_file(path, support.key_line(name, secret, *perms), mode)

    def test_a_key_file_signs_every_request(self):
        arm = self.client(key="arm-controller", key_file=self.keys)
        arm.set("arm/wrist", q=(1, 0, 0, 0), ack=True)
        arm.rotate("arm/wrist", axis=(0, 0, 1), angle=10, deg=True, seq=1, ack=True)
        self.assertEqual(arm.get("arm/wrist").name, "arm/wrist")
        self.assertIn("arm/wrist", arm.list("arm/*"))
        self.assertGreater(arm.ping(), 0)
        with arm.batch(ack=True) as b:
            b.set("arm/elbow", q=(1, 0, 0, 0))
            b.delete("arm/elbow")
        self.assertEqual(b.result.applied, 2)
        s = self.ops.stats()
        self.assertEqual(s["keys"]["arm-controller"]["rejects"], 0)
        self.assertGreaterEqual(s["keys"]["arm-controller"]["updates"], 3)

    def test_a_file_with_one_key_needs_no_name_and_a_secret_can_be_given_directly(self):
        c = self.client(key_file=self.key_file("arm-controller", ARM, "write:arm/*"))
        c.set("arm/one", q=(1, 0, 0, 0), ack=True)
        c = self.client(key="arm-controller", secret=ARM)
        c.delete("arm/one")

    def test_a_key_file_others_may_read_is_refused_before_anything_is_sent(self):
        path = self.key_file("arm-controller", ARM, "write:arm/*", mode=0o644)
        with self.assertRaisesRegex(orient.KeyFileError, "chmod 600"):
            orient.Client(self.d.host, self.d.port, key_file=path)

    def test_permissions_are_the_keys(self):
        arm = self.client(key="arm-controller", key_file=self.keys)
        for fn, args in [(arm.set, ("base/x",)), (arm.delete, ("base/x",))]:
            with self.assertRaises(orient.Error) as cm:
                fn(*args, **({"q": (1, 0, 0, 0), "ack": True} if fn == arm.set else {}))
            self.assertEqual(cm.exception.code, "forbidden")
        self.ops.set("base/x", q=(1, 0, 0, 0), ack=True)
        with self.assertRaises(orient.Error) as cm:
            arm.get("base/x")
        self.assertEqual(cm.exception.code, "forbidden")
        with self.assertRaises(orient.Error) as cm:
            arm.stats()
        self.assertEqual(cm.exception.code, "forbidden")

    def test_a_wrong_secret_is_bad_auth(self):
        c = self.client(key="arm-controller", secret=bytes(32))
        with self.assertRaises(orient.Error) as cm:
            c.set("arm/w", q=(1, 0, 0, 0), ack=True)
        self.assertEqual(cm.exception.code, "bad_auth")

    def test_without_a_key_only_the_anonymous_permissions_hold(self):
        anon = self.client()
        self.assertGreater(anon.ping(), 0)
        with self.assertRaises(orient.Error) as cm:
            anon.set("pub/x", q=(1, 0, 0, 0), ack=True)
        self.assertEqual(cm.exception.code, "forbidden")
        self.ops.set("pub/x", q=(1, 0, 0, 0), ack=True)
        self.assertEqual(anon.get("pub/x").name, "pub/x")

    def test_a_signed_fire_and_forget_update_fetches_a_cookie_first(self):
        arm = self.client(key="arm-controller", key_file=self.keys)
        arm.set("arm/ff", q=(0, 1, 0, 0))
        self.assertTrue(support.wait_until(lambda: self.ops.delete_if_exists("arm/ff"), 2))
        self.assertEqual(arm.collect_errors(), [])

    def test_a_subscription_carries_only_the_names_its_key_may_read(self):
        self.ops.set("pub/seen", q=(1, 0, 0, 0), ack=True)
        self.ops.set("secret/unseen", q=(1, 0, 0, 0), ack=True)
        viewer = self.client(key="viewer", key_file=self.keys)
        sub = viewer.subscribe()
        self.addCleanup(sub.close)
        self.assertTrue(sub.wait_until(lambda s: "pub/seen" in s.world, 2))
        list(sub.frames(count=3))
        self.assertTrue(all(n.startswith("pub/") for n in sub.world), sub.world)

    def test_a_client_and_its_subscription_share_a_key_without_a_replayed_counter(self):
        arm = self.client(key="arm-controller", key_file=self.keys)
        sub = arm.subscribe("arm/*")
        self.addCleanup(sub.close)
        for i in range(50):
            arm.set("arm/share", q=(1, 0, 0, 0), seq=i, ack=True)
            if i % 5 == 0:
                sub._renew_at = 0       # a renewal, signed, between the client's requests
            sub.poll(0)
        sub.poll(0.2)
        self.assertGreaterEqual(sub.renewals, 10)
        s = self.ops.stats()
        self.assertEqual(s["rejected"]["replayed"], 0)
        self.assertEqual(s["keys"]["arm-controller"]["rejects"], 0)


if __name__ == "__main__":
    unittest.main()
