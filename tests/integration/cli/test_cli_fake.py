"""orientctl against a scripted fake daemon (clitest.FakeDaemon), for replies a real orientd
does not send but the network may: numbers out of any sane range (the reply parser accepts
any JSON number, 1e999 being infinity), which must be shown as unknown and never reach a
double-to-integer conversion (undefined behaviour, reported by the sanitizer build); and list
paging where a real daemon would need a race: the cursor deleted between pages, empty pages that
still say more, a "next" cursor that is not the page's last name."""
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


UNKNOWN_AFTER = '{"op":"error","code":"unknown_name","detail":"after: no such object","id":{id}}'


def names_reply(names, more, next_name=None):
    m = {"op": "names", "names": names, "more": more}
    if next_name is not None:
        m["next"] = next_name
    return json.dumps(m)[:-1] + ',"id":{id}}'


def pager(store, page=2, with_next=True, between=lambda n, store: None):
    """An answer function for list over store (a list of names, in the daemon's order), page
    names a page, with "next" or without (an older daemon: the last name is the cursor).
    between(n, store) runs after the n-th list request (from 1) is answered: a delete between
    pages. An "after" not in store is unknown_name, as orientd answers."""
    count = [0]

    def answer(req):
        if req.get("op") != "list":
            return ['{"op":"error","code":"unknown_op","detail":"fake","id":{id}}']
        after = req.get("after")
        if after is not None and after not in store:
            reply = UNKNOWN_AFTER
        else:
            start = store.index(after) + 1 if after is not None else 0
            names = store[start:start + page]
            more = start + page < len(store)
            reply = names_reply(names, more, names[-1] if more and with_next else None)
        count[0] += 1
        between(count[0], store)
        return [reply]

    return answer


def delete_after_first(victim):
    def between(n, store):
        if n == 1:
            store.remove(victim)
    return between


class ListPaging(unittest.TestCase):
    NAMES = ["pg/%d" % i for i in range(1, 8)]

    def lists(self, d):
        return [q.get("after") for q in d.ops("list")]

    def test_list_starts_over_once_when_its_cursor_is_deleted_and_prints_each_name_once(self):
        for with_next in (True, False):
            store = list(self.NAMES)
            with FakeDaemon(pager(store, 2, with_next, delete_after_first("pg/2"))) as d:
                r = run("-p", d.port, "-v", "list")
                clitest.check_clean(self, r.err)
                self.assertEqual(r.rc, 0, (with_next, r))
                self.assertEqual(r.lines(), self.NAMES, with_next)
                self.assertIn("pg/2 was deleted; listing again from the start", r.err)
                self.assertEqual(self.lists(d), [None, "pg/2", None, "pg/3", "pg/5"])

    def test_list_json_after_a_restart_has_each_name_once(self):
        store = list(self.NAMES)
        with FakeDaemon(pager(store, 3, True, delete_after_first("pg/3"))) as d:
            r = run("-p", d.port, "--json", "list")
            clitest.check_clean(self, r.err)
            self.assertEqual(r.rc, 0, r)
            self.assertEqual(r.err, "")
            self.assertEqual(json.loads(r.out), {"names": self.NAMES})
            self.assertEqual(self.lists(d), [None, "pg/3", None, "pg/4"])

    def test_a_second_lost_cursor_is_the_daemons_error_exit_1(self):
        def every_time(n, store):  # the first name after each restart's first page
            if n in (1, 3):
                store.remove(store[1])

        store = list(self.NAMES)
        with FakeDaemon(pager(store, 2, True, every_time)) as d:
            r = run("-p", d.port, "list")
            clitest.check_clean(self, r.err)
            self.assertEqual(r.rc, 1, r)
            self.assertIn("unknown_name", r.err)
            self.assertEqual(r.lines(), ["pg/1", "pg/2", "pg/3"])  # pg/1 once
            self.assertEqual(self.lists(d), [None, "pg/2", None, "pg/3"])

    def test_list_follows_next_across_empty_pages_until_more_is_false(self):
        # a bounded scan: pages with few names or none, next a name the filter did not select
        pages = {None: names_reply([], True, "sc/0999"),
                 "sc/0999": names_reply(["sc/m1"], True, "sc/1999"),
                 "sc/1999": names_reply([], True, "sc/2999"),
                 "sc/2999": names_reply(["sc/m2", "sc/m3"], True, "sc/3999"),
                 "sc/3999": names_reply([], False)}
        with FakeDaemon(lambda req: [pages[req.get("after")]]) as d:
            for form in ([], ["--json"]):
                r = run("-p", d.port, *form, "list", "sc/m*")
                clitest.check_clean(self, r.err)
                self.assertEqual(r.rc, 0, (form, r))
                names = json.loads(r.out)["names"] if form else r.lines()
                self.assertEqual(names, ["sc/m1", "sc/m2", "sc/m3"], form)
            self.assertEqual(self.lists(d), [None, "sc/0999", "sc/1999", "sc/2999", "sc/3999"] * 2)
            self.assertEqual({json.dumps(q["filter"]) for q in d.ops("list")}, {'["sc/m*"]'})

    def test_more_without_any_cursor_or_a_cursor_that_does_not_move_is_an_error(self):
        no_cursor = {None: names_reply([], True)}
        stuck = {None: names_reply(["x/a"], True, "x/b"), "x/b": names_reply([], True, "x/b")}
        for pages in (no_cursor, stuck):
            with FakeDaemon(lambda req, p=pages: [p[req.get("after")]]) as d:
                r = run("-p", d.port, "list")
                clitest.check_clean(self, r.err)
                self.assertEqual(r.rc, 1, (pages, r))
                self.assertEqual(r.err.count("\n"), 1, r.err)
                self.assertLessEqual(len(d.ops("list")), 2, pages)

    def test_a_next_that_is_not_a_name_makes_the_reply_malformed_and_ignored(self):
        with FakeDaemon(lambda req: [names_reply(["x/a"], True, "bad name")]) as d:
            r = run("-p", d.port, "-v", "--timeout", "200", "list")
            clitest.check_clean(self, r.err)
            self.assertEqual(r.rc, 3, r)  # no well-formed answer within the timeout
            self.assertIn("ignoring a malformed datagram (bad_name: next must be", r.err)
            self.assertEqual(r.out, "")


if __name__ == "__main__":
    unittest.main()
