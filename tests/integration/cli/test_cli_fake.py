"""orientctl against a scripted fake daemon (clitest.FakeDaemon), for replies a real orientd
does not send but the network may: numbers out of any sane range (the reply parser accepts
any JSON number, 1e999 being infinity), which must be shown as unknown and never reach a
double-to-integer conversion (undefined behaviour, reported by the sanitizer build); and list
paging where a real daemon would need a race: the cursor deleted between pages, empty pages that
still say more, a "next" cursor that is not the page's last name, a daemon that says more for
ever; text from the daemon with terminal control characters, which must reach the terminal
escaped; the padding of a tiny raw request (send); get of a daemon from before the objects' own
smoothing, and the smoothing settings replay sends."""
import json
import os
import re
import subprocess
import tempfile
import unittest

import clitest
import harness
from clitest import FakeDaemon, Silent, run


def cli_h(name):
    """An integer limit of orientctl, read from client/cli.h (as harness reads proto/msg.h)."""
    with open(os.path.join(harness.REPO, "client", "cli.h"), encoding="utf-8") as f:
        m = re.search(r"^#define %s\s+(\d+)\s*$" % name, f.read(), re.M)
    assert m, name + " is not in client/cli.h"
    return int(m.group(1))


def run_bytes(*args, timeout=10.0):
    """Runs orientctl to completion; (rc, stdout bytes, stderr bytes), nothing decoded, so that
    a raw control byte cannot hide behind a decoding."""
    p = subprocess.run([clitest.ORIENTCTL] + [str(a) for a in args], stdin=subprocess.DEVNULL,
                       capture_output=True, env=clitest.child_env(None), timeout=timeout)
    return p.returncode, p.stdout, p.stderr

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
            asked = [q["name"] for q in d.ops("get")]
        # every object probed (for its age and publish rate) once a pass, a pass a second
        self.assertEqual(sorted(set(asked)), sorted(AGES))
        self.assertTrue(all(1 <= asked.count(n) <= 3 for n in AGES), asked)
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
        block = r.out.strip().split("\n\n")[-1].split("\n")
        self.assertTrue(block[0].startswith("daemon: objects=4"), block)
        head, *rows, summary = block[1:]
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

    def test_a_daemon_that_always_says_more_is_given_up_after_the_page_limit(self):
        # Every page says more with a valid cursor that differs from the last one (it alternates
        # between two names), so the "cursor did not move" check never fires: only the bound on
        # pages (CLI_LIST_PAGES_MAX; the 60 s bound is not reached, the fake answers at once)
        # ends it. Before the bound, list asked for ever.
        pages_max = cli_h("CLI_LIST_PAGES_MAX")

        def answer(req):
            nxt = "lie/b" if req.get("after") == "lie/a" else "lie/a"
            return [names_reply([], True, nxt)]

        with FakeDaemon(answer) as d:
            try:  # about 3 s here for the 20000 round trips
                r = run("-p", d.port, "list", timeout=20)
            except subprocess.TimeoutExpired:
                self.fail("list did not stop within 20 s (%d pages asked)" % len(d.ops("list")))
            clitest.check_clean(self, r.err)
            self.assertEqual(r.rc, 1, r)
            self.assertEqual(r.out, "")
            self.assertIn("still more after %d pages" % pages_max, r.err)
            self.assertEqual(r.err.count("\n"), 1, r.err)
            self.assertEqual(len(d.ops("list")), pages_max)
            self.assertEqual(self.lists(d)[:4], [None, "lie/a", "lie/b", "lie/a"])


# A detail with terminal controls, JSON-escaped as a daemon would send it: ESC [31m (red), CR,
# LF and U+0085 (NEL, a C1 control; \u0085 decodes to the UTF-8 bytes C2 85).
EVIL_DETAIL = r"\u001b[31mred\r\n\u0085x"
EVIL_SHOWN = rb"\x1b[31mred\x0d\x0a\u0085x"  # as out_text writes it
RAW_CONTROLS = (b"\x1b", b"\r", b"\xc2\x85")


class Escaping(unittest.TestCase):
    """What the daemon says reaches the terminal escaped (out_text in client/output.c): C0
    controls as \\xHH, C1 controls as \\uHHHH, bytes that are not UTF-8 as \\xHH."""

    def assert_no_raw_controls(self, data):
        for b in RAW_CONTROLS:
            self.assertNotIn(b, data)

    def test_an_error_detail_with_control_characters_is_escaped_on_stderr(self):
        error = ('{"op":"error","code":"unknown_name","detail":"%s","id":{id}}' % EVIL_DETAIL)
        with FakeDaemon(lambda req: [error]) as d:
            rc, out, err = run_bytes("-p", d.port, "get", "esc/a")
        clitest.check_clean(self, err.decode(errors="replace"))
        self.assertEqual(rc, 1, err)
        self.assertEqual(out, b"")
        self.assert_no_raw_controls(err)
        self.assertEqual(err, b"orientctl: orientd answered error unknown_name: " + EVIL_SHOWN
                         + b"\n")

    def test_an_error_sent_during_a_watch_is_escaped_on_stderr(self):
        # an error that answers nothing of ours (another id) while watching: session.c says so
        def answer(req):
            if req.get("op") == "subscribe":
                return ['{"op":"subscribed","expires":10,"hz":10,"every":1,"id":{id}}',
                        '{"op":"error","code":"rate_limited","detail":"%s","id":"other"}'
                        % EVIL_DETAIL]
            return ['{"op":"ack","id":{id}}']

        with FakeDaemon(answer) as d:
            rc, out, err = run_bytes("-p", d.port, "watch", "--duration", "0.3")
        clitest.check_clean(self, err.decode(errors="replace"))
        self.assertEqual(rc, 0, err)
        self.assert_no_raw_controls(err)
        self.assertIn(b"orientctl: orientd sent error rate_limited: " + EVIL_SHOWN + b"\n", err)

    def test_send_prints_a_raw_reply_with_control_bytes_escaped(self):
        # not JSON at all, so send prints it as received, but escaped: an OSC title, BEL, a
        # clear screen, CR, U+0085 in UTF-8, a lone 0x85 (not UTF-8); the euro sign stays
        raw = b"\x1b]0;title\x07\x1b[2J\r\xc2\x85\x85 ok \xe2\x82\xac"
        with FakeDaemon(lambda req: [raw]) as d:
            rc, out, err = run_bytes("-p", d.port, "send", '{"op":"ping","id":"e"}')
        clitest.check_clean(self, err.decode(errors="replace"))
        self.assertEqual(rc, 0, err)
        self.assert_no_raw_controls(out)
        self.assertNotIn(b"\x07", out)
        self.assertEqual(out, rb"\x1b]0;title\x07\x1b[2J\x0d\u0085\x85 ok " + b"\xe2\x82\xac\n")


class SendPadding(unittest.TestCase):
    """send pads a request shorter than MSG_PAD_MIN (msg_pad), so that orientd may answer it
    (a challenge or an error) within 3x its size; a longer one, or one that is not an object,
    goes as given."""

    def sent(self, json_text):
        """The datagram that send puts on the wire for json_text."""
        s = Silent()
        try:
            r = run("-p", s.port, "--timeout", "100", "send", json_text)
            self.assertEqual(r.rc, 3, r)  # nothing answers
            got = s.received()
        finally:
            s.close()
        self.assertEqual(len(got), 1, got)
        return got[0]

    def test_a_tiny_request_is_padded_to_the_minimum(self):
        data = self.sent('{"op":"stats"}')
        self.assertGreaterEqual(len(data), harness.PAD_MIN, data)
        self.assertIn(b'"pad":"', data)
        m = json.loads(data)
        self.assertEqual(m.pop("op"), "stats")
        self.assertEqual(set(m["pad"]), {"x"})
        self.assertEqual(sorted(m), ["pad"])
        self.assertTrue(data.startswith(b'{"op":"stats",'), data)

    def test_a_long_request_or_one_that_is_not_an_object_is_sent_as_given(self):
        for text in ('{"op":"stats","id":"a-request-that-is-already-long-enough"}', '[1,2]',
                     'not json'):
            self.assertEqual(self.sent(text), text.encode(), text)

    def test_the_fake_daemon_gets_the_padded_request_and_its_reply_is_printed(self):
        with FakeDaemon(lambda req: ['{"op":"stats","objects":0}']) as d:
            r = run("-p", d.port, "send", '{"op":"stats"}')
            clitest.check_clean(self, r.err)
            self.assertEqual(r.rc, 0, r)
            self.assertEqual(json.loads(r.out), {"op": "stats", "objects": 0})
            self.assertEqual(len(d.requests), 1)
            req = d.requests[0]
        self.assertEqual(req["op"], "stats")
        self.assertIn("pad", req)
        # orientctl writes compact ASCII JSON: re-encoded compactly, it is the datagram
        self.assertGreaterEqual(len(json.dumps(req, separators=(",", ":"))), harness.PAD_MIN)


# A tap entry whose source and key hold terminal escapes, with a raw newline (legal JSON
# whitespace) between two of its tokens: what a hostile daemon or a damaged path could send.
HOSTILE_ENTRY = (b'{"op":"tap","kind":"set","name":"fk/a","q":[1,0,0,0],"parent":null,\n'
                 b'"mode":"snap","at":1,"arrival":1,"source":"\x1b]0;pwned\x07\x1b[31m",'
                 b'"key":"\x1b[2J"}')


def tapper(entry, tap=True):
    """An answer function: subscribe gets a tap's subscribed reply (or, tap=False, an ordinary
    one, as a daemon without taps would answer) and one entry; stats a version."""
    def answer(req):
        op = req.get("op")
        if op == "subscribe" and tap:
            return ['{"op":"subscribed","expires":10,"tap":true,"rate":100,"id":{id}}', entry]
        if op == "subscribe":
            return ['{"op":"subscribed","expires":10,"hz":60,"every":1,"id":{id}}']
        if op == "stats":
            return ['{"op":"stats","version":"9.9.9","id":{id}}']
        return ['{"op":"ack","id":{id}}']
    return answer


class HostileTaps(unittest.TestCase):
    def test_a_tap_entrys_strings_reach_the_terminal_escaped(self):
        with FakeDaemon(tapper(HOSTILE_ENTRY)) as d:
            rc, out, err = run_bytes("-p", d.port, "tap", "--count", 1)
        self.assertEqual(rc, 0, err)
        self.assertNotIn(b"\x1b", out)
        self.assertIn(b"\\x1b]0;pwned\\x07", out)
        self.assertIn(b" fk/a 1 0 0 0 ", out)

    def test_record_writes_an_entry_with_control_bytes_as_one_line_replay_reads(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "r.ndjson")
            with FakeDaemon(tapper(HOSTILE_ENTRY)) as d:
                r = run("-p", d.port, "record", path, "--count", 1)
            self.assertEqual(r.rc, 0, r)
            with open(path, "rb") as f:
                lines = f.read().split(b"\n")
            self.assertEqual(len(lines), 3)  # header, entry, the final newline's empty rest
            self.assertEqual(json.loads(lines[0])["version"], "9.9.9")
            entry = json.loads(lines[1])
            self.assertEqual(entry["source"], "\x1b]0;pwned\x07\x1b[31m")
            with FakeDaemon(tapper(HOSTILE_ENTRY)) as d:
                r = run("-p", d.port, "replay", path)
            self.assertEqual(r.rc, 0, r)
            sets = [q for q in d.requests if q.get("op") == "set"]
            self.assertEqual([(q["name"], q["q"]) for q in sets], [("fk/a", [1, 0, 0, 0])])

    def test_a_daemon_that_does_not_tap_is_an_error_not_silence(self):
        with FakeDaemon(tapper(b"", tap=False)) as d:
            r = run("-p", d.port, "tap", "--count", 1, timeout=10)
            ops = [q.get("op") for q in d.requests]
        self.assertEqual(r.rc, 1, r)
        self.assertIn("does not tap", r.err)
        self.assertIn("unsubscribe", ops)  # what it granted instead is given back


class Smoothing(unittest.TestCase):
    def test_get_of_an_older_daemon_leaves_out_the_smoothing_it_does_not_send(self):
        old = ('{"op":"object","name":"old/a","q":[1,0,0,0],"p":[0,0,0],"target":[1,0,0,0],'
               '"target_p":[0,0,0],"world_q":[1,0,0,0],"world_p":[0,0,0],"parent":null,'
               '"children":0,"omega":[0,0,0],"vel":[0,0,0],"age":1,"updates":2,"mode":"interp"'
               '%s,"id":{id}}')
        cases = [("", {}),
                 (',"tau_ms":1e999,"delay_ms":33.5,"delay":"auto","interval_ms":10,'
                  '"spread_ms":1e999', {"delay_ms": ["33.5"], "delay": ["auto"],
                                        "interval_ms": ["10"]})]
        for extra, want in cases:
            with FakeDaemon(lambda req: [old % extra]) as d:
                r = run("-p", d.port, "get", "old/a")
            clitest.check_clean(self, r.err)
            self.assertEqual(r.rc, 0, r)
            k = clitest.parse_keys(r.out)
            self.assertEqual(k["mode"], ["interp"])  # the last line of an older daemon's get
            self.assertEqual({key: v for key, v in k.items() if key in (
                "tau_ms", "delay_ms", "delay", "interval_ms", "spread_ms")}, want, extra)

    def test_replay_sends_the_recorded_settings_and_null_where_an_entry_has_none(self):
        entry = ('{"op":"tap","kind":"%s","name":"rs/a","q":[1,0,0,0],"parent":null,'
                 '"mode":"interp"%s,"at":%d,"arrival":%d,"source":"127.0.0.1:1"}\n')
        entries = [("set", ',"tau_ms":300,"delay_ms":"auto"'), ("rotate", ',"delay_ms":12.5'),
                   ("set", ""), ("set", ',"tau_ms":0.25')]
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "r.ndjson")
            with open(path, "w") as f:
                f.write('{"orientd_record":1}\n')
                for i, (kind, extra) in enumerate(entries):
                    f.write(entry % (kind, extra, i, i))
                f.write('{"op":"tap","kind":"delete","name":"rs/a","at":4,"arrival":4,'
                        '"source":"127.0.0.1:1"}\n')
            with FakeDaemon(lambda req: ['{"op":"ack","id":{id}}']) as d:
                r = run("-p", d.port, "replay", path, "--speed", 100)
                clitest.check_clean(self, r.err)
                self.assertEqual(r.rc, 0, r)
                got = [(q["op"], q.get("tau_ms", "absent"), q.get("delay_ms", "absent"))
                       for q in d.requests]
        self.assertEqual(got, [("set", 300, "auto"), ("set", None, 12.5), ("set", None, None),
                               ("set", 0.25, None), ("delete", "absent", "absent")])


if __name__ == "__main__":
    unittest.main()
