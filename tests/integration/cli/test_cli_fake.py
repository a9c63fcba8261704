"""orientctl against a scripted fake daemon (clitest.FakeDaemon), for replies a real orientd
does not send but the network may: numbers out of any sane range (the reply parser accepts
any JSON number, 1e999 being infinity), which must be shown as unknown and never reach a
double-to-integer conversion (undefined behaviour, reported by the sanitizer build)."""
import json
import unittest

import clitest
from clitest import FakeDaemon, run

# The daemon's age of each object, as raw JSON: out of range, then one real age for contrast.
AGES = {"fk/negative": "-1", "fk/huge": "1e300", "fk/infinite": "1e999", "fk/known": "2.5"}
UNKNOWN = ("fk/negative", "fk/huge", "fk/infinite")


def subscription(expires="10", ages=AGES):
    """An answer function: subscribe gets `expires` (raw JSON) and one full frame of the
    objects in ages, get the age from ages, stats and unsubscribe what orientd would say."""
    objects = ",".join('{"name":"%s","q":[1,0,0,0]}' % n for n in sorted(ages))

    def answer(req):
        op = req.get("op")
        if op == "subscribe":
            return ['{"op":"subscribed","expires":%s,"hz":10,"every":1,"id":{id}}' % expires,
                    '{"op":"state","tick":7,"t":0.7,"full":true,"part":[0,1],"objects":[%s],'
                    '"removed":[]}' % objects]
        if op == "get":
            return ['{"op":"object","name":"%s","q":[1,0,0,0],"target":[1,0,0,0],"age":%s,'
                    '"updates":1,"mode":"snap","id":{id}}' % (req["name"], ages[req["name"]])]
        if op == "stats":
            return ['{"op":"stats","objects":%d,"id":{id}}' % len(ages)]
        if op == "unsubscribe":
            return ['{"op":"ack","id":{id}}']
        return ['{"op":"error","code":"unknown_op","detail":"fake","id":{id}}']

    return answer


class OutOfRangeNumbers(unittest.TestCase):
    def monitor(self, *args):
        with FakeDaemon(subscription()) as d:
            r = run("-p", d.port, *args, "monitor", "--duration", "2.2")
            clitest.check_clean(self, r.err)
            self.assertEqual(r.rc, 0, r)
            asked = sorted(q["name"] for q in d.ops("get"))
        self.assertEqual(asked, sorted(AGES))  # every age was asked for, once
        return r

    def test_monitor_shows_a_negative_huge_or_infinite_age_as_unknown_in_json(self):
        r = self.monitor("--json")
        rows = {o["name"]: o for o in json.loads(r.lines()[-1])["objects"]}
        self.assertEqual(sorted(rows), sorted(AGES))
        for name in UNKNOWN:
            self.assertIsNone(rows[name]["age"], (name, r.out))
        self.assertGreater(rows["fk/known"]["age"], 2.5)  # the daemon's age plus the wait
        self.assertLess(rows["fk/known"]["age"], 10)

    def test_monitor_shows_a_negative_huge_or_infinite_age_as_a_dash_in_its_table(self):
        r = self.monitor()
        head, *rows, summary = r.out.strip().split("\n\n")[-1].split("\n")
        self.assertEqual(head.split()[4], "AGE")
        ages = {row.split()[0]: row.split()[4] for row in rows}
        self.assertEqual(sorted(ages), sorted(AGES))
        for name in UNKNOWN:
            self.assertEqual(ages[name], "-", (name, r.out))
        self.assertGreater(float(ages["fk/known"]), 2.5)
        self.assertTrue(summary.startswith("(all) "))

    def test_a_negative_huge_or_infinite_expiry_neither_crashes_nor_floods_renewals(self):
        for expires in ("-1", "0", "1e300", "1e999"):
            with FakeDaemon(subscription(expires)) as d:
                r = run("-p", d.port, "--json", "watch", "--duration", "0.5")
                clitest.check_clean(self, r.err)
                self.assertEqual(r.rc, 0, (expires, r))
                self.assertEqual(len(r.lines()), 1, (expires, r))  # the one frame sent
                # -1 and 0 are taken as 1 s, renewed after 0.6 s; the others as very long
                self.assertEqual(len(d.ops("subscribe")), 1, (expires, d.requests[:5]))
                self.assertEqual(len(d.ops("unsubscribe")), 1, expires)


if __name__ == "__main__":
    unittest.main()
