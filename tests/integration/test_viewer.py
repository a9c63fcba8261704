"""tests/integration/test_viewer.py: the live 3D viewer (web/index.html, viewer.js) in headless
Chromium, against a real orientd serving it (--http-port auto --http-root web --tick-hz 60).

A 7-link arm is published over UDP with exact poses (snap, teleport). The page must list every
link with its world quaternion, Euler angles (in the order the select names) and position;
draw it (the canvas shows the red, green and blue of the axes, each pointing where the world
pose says, through the page's camera); redraw it when a link turns; draw a moving object
between its frames, never going back; count the update rate of an object that changes in
every frame (20 Hz) and drop one that is deleted; re-subscribe with the filter box's globs and
show the daemon's refusal of a bad one; freeze while paused; and show a closed connection's
code and reason (4002 idle, 1001 closing), then reconnect by itself. Every wait has a deadline
(WebDriverWait); nothing sleeps for a fixed time.

Needs Debian's python3-selenium, chromium and chromium-driver, and is run by /usr/bin/python3
(ctest: it_viewer). The whole file is skipped, saying why, only when Chromium or chromedriver
cannot start (ORIENT_CHROMIUM and ORIENT_CHROMEDRIVER override their paths).
tests/integration/viewer_screenshot.py reuses these helpers for docs/viewer.png.
"""
import math
import os
import re
import struct
import sys
import threading
import unittest
import urllib.parse
import zlib

from selenium import webdriver
from selenium.common.exceptions import TimeoutException, WebDriverException
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from selenium.webdriver.support.ui import Select, WebDriverWait

import harness
from harness import Daemon, axis_angle, pose_mul, qangle, qmul, qrotate

CHROMIUM = os.environ.get("ORIENT_CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("ORIENT_CHROMEDRIVER", "/usr/bin/chromedriver")
WEB = os.path.join(harness.REPO, "web")
WIDTH, HEIGHT = 1280, 800
WAIT = 10.0  # seconds: the deadline of every wait on the page

X, Y, Z = [1, 0, 0], [0, 1, 0], [0, 0, 1]
# The arm: (name, parent, axis, degrees, offset from the parent in its frame, metres).
ARM = [
    ("arm/base", None, Z, 20, [0, 0, 0]),
    ("arm/link1", "arm/base", Z, 35, [0, 0, 0.12]),
    ("arm/link2", "arm/link1", Y, 40, [0, 0, 0.10]),
    ("arm/link3", "arm/link2", Y, 70, [0, 0, 0.40]),
    ("arm/link4", "arm/link3", Z, 30, [0, 0, 0.32]),
    ("arm/link5", "arm/link4", Y, 45, [0, 0, 0.16]),
    ("arm/link6", "arm/link5", Z, 45, [0, 0, 0.14]),
]
NAMES = [a[0] for a in ARM]


def arm_local():
    """name -> (parent, q, p): each link's local pose."""
    return {name: (parent, axis_angle(axis, math.radians(deg)), p)
            for name, parent, axis, deg, p in ARM}


def world_poses(local):
    """name -> (q, p) world poses, composed down the chain as the daemon does."""
    out = {}
    for name in NAMES:
        parent, q, p = local[name]
        out[name] = (q, p) if parent is None else pose_mul(out[parent], (q, p))
    return out


def set_pose(client, name, q, p=None, parent=None, mode="snap"):
    """An acknowledged set that the frames show exactly, at once."""
    m = {"op": "set", "name": name, "q": q, "mode": mode, "teleport": True, "ack": True,
         "id": "set-" + name}
    if p is not None:
        m["p"] = p
    if parent is not None:
        m["parent"] = parent
    r = client.request(m, timeout=2.0)
    assert r is not None and r.get("op") == "ack", (name, r)


def publish_arm(client, local):
    for name in NAMES:
        parent, q, p = local[name]
        set_pose(client, name, q, p, parent)


def start_daemon(http_port="auto"):
    return Daemon("--http-port", str(http_port), "--http-root", WEB, "--tick-hz", "60")


def viewer_url(d):
    """The page's address: harness's http_url, else from the daemon's second stdout line."""
    if getattr(d, "http_url", None):
        return d.http_url
    line = d._read_line(5.0) or ""
    prefix = "orientd serving "
    assert line.startswith(prefix), "no 'orientd serving http://HOST:PORT/' line: %r" % line
    return line[len(prefix):]


def start_browser():
    """Headless Chromium at 1280x800 with WebGL on SwiftShader; SkipTest if it cannot start."""
    o = webdriver.ChromeOptions()
    o.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
              "--window-size=%d,%d" % (WIDTH, HEIGHT), "--use-angle=swiftshader",
              "--enable-unsafe-swiftshader", "--hide-scrollbars", "--mute-audio",
              "--no-first-run", "--disable-extensions"):
        o.add_argument(a)
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    try:
        driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=o)
    except WebDriverException as e:
        why = ("Chromium (%s) or chromedriver (%s) cannot start: %s"
               % (CHROMIUM, CHROMEDRIVER, str(e.msg or e).strip()))
        print("test_viewer: skipped: " + why, file=sys.stderr)  # ctest shows it as skipped
        raise unittest.SkipTest(why)
    # The viewport itself 1280x800 (the headless window's is smaller than its window size).
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                           {"width": WIDTH, "height": HEIGHT, "deviceScaleFactor": 1,
                            "mobile": False})
    return driver


def wait_for(driver, pred, what, timeout=WAIT):
    """pred(driver)'s first truthy value within timeout, else a failure naming what and the
    page's status line and console."""
    try:
        return WebDriverWait(driver, timeout, poll_frequency=0.05).until(pred)
    except TimeoutException:
        raise AssertionError("%s within %.0f s; status: %r; console: %s"
                             % (what, timeout, status(driver)[1], console(driver)))


def status(driver):
    """(data-state, text) of #status."""
    return tuple(driver.execute_script(
        "const s = document.getElementById('status'); return [s.dataset.state, s.textContent];"))


def frames(driver):
    """How many frames the page's subscription has had (#view's data-frames)."""
    return int(driver.find_element(By.ID, "view").get_attribute("data-frames") or 0)


def console(driver):
    try:
        return [e["message"] for e in driver.get_log("browser")][-10:]
    except WebDriverException:
        return []


def panel(driver):
    """The side panel: name -> {q, euler, p: [numbers], rate: number}."""
    rows = driver.execute_script("""
        const out = {};
        for (const tr of document.querySelectorAll('#objects tbody tr[data-name]')) {
          const cell = (c) => tr.querySelector('td.' + c).textContent;
          out[tr.dataset.name] = {q: cell('q'), euler: cell('euler'), p: cell('p'),
                                  rate: cell('rate')};
        }
        return out;""")
    out = {}
    for name, cells in rows.items():
        try:
            out[name] = {k: [float(v) for v in cells[k].split()] for k in ("q", "euler", "p")}
            out[name]["rate"] = float(cells["rate"])
        except ValueError:
            continue  # a row being filled
    return out


def close_q(a, b, tol=1e-3):
    """Quaternions equal within tol per component, q and -q alike."""
    return (all(abs(x - y) <= tol for x, y in zip(a, b))
            or all(abs(x + y) <= tol for x, y in zip(a, b)))


def close_v(a, b, tol=1e-3):
    return len(a) == len(b) and all(abs(x - y) <= tol for x, y in zip(a, b))


def euler_q(angles_deg, order):
    """The quaternion of intrinsic Tait-Bryan angles (order upper case, e.g. "ZYX")."""
    q = [1.0, 0.0, 0.0, 0.0]
    for axis, a in zip(order, angles_deg):
        q = qmul(q, axis_angle({"X": X, "Y": Y, "Z": Z}[axis], math.radians(a)))
    return q


def panel_matches(driver, world, names=NAMES, order="ZYX"):
    """The panel when every name's row shows its world pose (Euler angles within 0.1 degree
    of the quaternion), else None."""
    rows = panel(driver)
    for name in names:
        r = rows.get(name)
        q, p = world[name]
        if (r is None or not close_q(r["q"], q) or not close_v(r["p"], p)
                or qangle(euler_q(r["euler"], order), q) > math.radians(0.1)):
            return None
    return rows


# ---- Screenshots: PNG decoding with the standard library ---------------------------------

def png_rows(png):
    """(width, height, bytes per pixel, rows): an 8-bit RGB or RGBA PNG, unfiltered."""
    assert png[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, head = 8, [], None
    while pos < len(png):
        n, kind = struct.unpack(">I4s", png[pos:pos + 8])
        body = png[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            head = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        pos += 12 + n
    width, height, depth, colour, _, _, interlace = head
    assert depth == 8 and colour in (2, 6) and interlace == 0, head
    bpp = 3 if colour == 2 else 4
    raw = zlib.decompress(b"".join(idat))
    size = width * bpp
    rows, prev = [], bytearray(size)
    for y in range(height):
        start = y * (size + 1)
        row = _unfilter(raw[start], bytearray(raw[start + 1:start + 1 + size]), prev, bpp)
        rows.append(row)
        prev = row
    return width, height, bpp, rows


def _unfilter(kind, row, prev, bpp):
    if kind == 1:  # Sub
        for i in range(bpp, len(row)):
            row[i] = (row[i] + row[i - bpp]) & 0xFF
    elif kind == 2:  # Up
        row = _add_bytes(row, prev)
    elif kind == 3:  # Average
        for i in range(len(row)):
            left = row[i - bpp] if i >= bpp else 0
            row[i] = (row[i] + ((left + prev[i]) >> 1)) & 0xFF
    elif kind == 4:  # Paeth
        for i in range(len(row)):
            a = row[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
            row[i] = (row[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 0xFF
    return row


def _add_bytes(a, b):
    """a + b per byte, modulo 256, as big integers (the low 7 bits add without a carry out of
    their byte, the top bits by xor): Up, the most common filter, at C speed."""
    n = len(a)
    low = int.from_bytes(b"\x7f" * n, "big")
    x, y = int.from_bytes(a, "big"), int.from_bytes(b, "big")
    s = ((x & low) + (y & low)) ^ ((x ^ y) & (low << 1 | 1) & ~low)
    return bytearray(s.to_bytes(n, "big"))


def canvas_rect(driver):
    return driver.execute_script("""
        const r = document.querySelector('#view canvas').getBoundingClientRect();
        return [Math.round(r.left), Math.round(r.top), Math.round(r.width),
                Math.round(r.height)];""")


def canvas_pixels(driver):
    """The screenshot's pixels inside the canvas, every second one each way: [(r, g, b)]."""
    left, top, w, h = canvas_rect(driver)
    width, height, bpp, rows = png_rows(driver.get_screenshot_as_png())
    out = []
    for y in range(max(0, top), min(height, top + h), 2):
        row = rows[y]
        for x in range(max(0, left), min(width, left + w), 2):
            i = x * bpp
            out.append((row[i], row[i + 1], row[i + 2]))
    return out


def colour_class(px):
    """0, 1 or 2 for a clearly red, green or blue pixel (an axis's colour), else None."""
    top = max(range(3), key=px.__getitem__)
    if px[top] >= 120 and all(px[top] - px[k] >= 70 for k in range(3) if k != top):
        return top
    return None


def axis_colours(pixels):
    """How many pixels are clearly red, green and blue."""
    counts = [0, 0, 0]
    for px in pixels:
        k = colour_class(px)
        if k is not None:
            counts[k] += 1
    return counts


class Mover:
    """A thread sending pose(k) = (p, q) for name 50 times a second (snap), while in `with`."""

    def __init__(self, daemon, name, pose):
        self.daemon, self.name, self.pose = daemon, name, pose
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.run)

    def run(self):
        with self.daemon.client() as c:
            k = 0
            while not self.stop.wait(0.02):  # the sender's pace, not a wait for the page
                k += 1
                p, q = self.pose(k)
                c.send({"op": "set", "name": self.name, "p": p, "q": q, "mode": "snap"})

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join()
        return False


# ---- The tests ----------------------------------------------------------------------------

DRIVER = None


def setUpModule():
    global DRIVER
    DRIVER = start_browser()


def tearDownModule():
    if DRIVER is not None:
        DRIVER.quit()


class Viewer(unittest.TestCase):
    """One daemon with the arm, one page on it."""

    @classmethod
    def setUpClass(cls):
        cls.d = start_daemon()
        cls.c = cls.d.client()
        cls.local = arm_local()
        cls.world = world_poses(cls.local)
        publish_arm(cls.c, cls.local)
        cls.driver = DRIVER
        cls.driver.get(viewer_url(cls.d))

    @classmethod
    def tearDownClass(cls):
        cls.driver.get("about:blank")  # closes the WebSocket before the daemon stops
        cls.c.close()
        cls.d.stop()

    def wait(self, pred, what, timeout=WAIT):
        return wait_for(self.driver, pred, what, timeout)

    def test_panel_lists_the_arm_with_its_world_poses(self):
        rows = self.wait(lambda d: panel_matches(d, self.world),
                         "the panel showing the 7 links' world poses")
        self.assertEqual(sorted(n for n in rows if n.startswith("arm/")), sorted(NAMES))
        # nothing moves (once the changes of the tests before are 2 s old)
        self.wait(lambda d: all(panel(d)[n]["rate"] == 0.0 for n in NAMES), "rates of 0 Hz")
        state, text = status(self.driver)
        self.assertEqual(state, "open", text)
        self.assertIn("live", text)
        names = self.driver.execute_script(
            "return [...document.querySelectorAll('#labels .label')].map(e => e.textContent)")
        self.assertTrue(set(NAMES) <= set(names), names)

    def test_euler_order_follows_the_select(self):
        self.wait(lambda d: panel_matches(d, self.world), "the arm in the panel")
        Select(self.driver.find_element(By.ID, "euler-order")).select_by_value("XYZ")
        try:
            self.wait(lambda d: panel_matches(d, self.world, order="XYZ"),
                      "Euler angles in XYZ order")
            self.assertEqual(self.driver.find_element(By.ID, "euler-head").text, "XYZ")
        finally:
            Select(self.driver.find_element(By.ID, "euler-order")).select_by_value("ZYX")

    def test_canvas_draws_the_axes(self):
        self.wait(lambda d: panel_matches(d, self.world), "the arm in the panel")

        def drawn(d):
            px = canvas_pixels(d)
            colours = axis_colours(px)
            return (len(set(px)), colours) if len(set(px)) > 40 and min(colours) > 30 else None

        distinct, colours = self.wait(drawn, "red, green and blue axes on the canvas")
        self.assertGreater(distinct, 40)

    def test_axes_point_along_each_world_orientation(self):
        # Each link's x, y and z axes, computed here from the world poses and projected with
        # the page's camera, are red, green and blue in the screenshot (at one point at least
        # of 4 along each, 40 to 85% of its length): the [w,x,y,z] to three.js (x,y,z,w)
        # conversion and the composition are right.
        self.wait(lambda d: panel_matches(d, self.world), "the arm in the panel")
        length = self.driver.execute_script("return orientViewer.axisLength")
        points = []
        for name in NAMES:
            q, p = self.world[name]
            for axis in (X, Y, Z):
                for f in (0.4, 0.55, 0.7, 0.85):
                    tip = qrotate(q, [f * length * c for c in axis])
                    points.append([a + b for a, b in zip(p, tip)])
        screen = self.driver.execute_script("""
            const {camera} = orientViewer.gl;
            const r = document.querySelector('#view canvas').getBoundingClientRect();
            const V = camera.position.constructor;
            return arguments[0].map(([x, y, z]) => {
              const v = new V(x, y, z).project(camera);
              return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
            });""", points)
        width, height, bpp, rows = png_rows(self.driver.get_screenshot_as_png())

        def colour_near(x, y, want):
            for yy in range(int(y) - 2, int(y) + 3):
                for xx in range(int(x) - 2, int(x) + 3):
                    if 0 <= xx < width and 0 <= yy < height:
                        i = xx * bpp
                        if colour_class(tuple(rows[yy][i:i + 3])) == want:
                            return True
            return False

        hits = [any(colour_near(x, y, axis) for x, y in screen[12 * n + 4 * axis:][:4])
                for n in range(len(NAMES)) for axis in range(3)]
        # a label or another link may hide one here and there
        self.assertGreaterEqual(sum(hits), len(hits) - 2, list(zip(points[::4], hits)))

    def test_canvas_changes_when_a_link_turns(self):
        self.wait(lambda d: panel_matches(d, self.world), "the arm in the panel")
        before = self.wait(canvas_pixels, "a screenshot")
        parent, q, p = self.local["arm/link3"]
        turned = dict(self.local)
        turned["arm/link3"] = (parent, qmul(q, axis_angle(Z, math.pi / 2)), p)
        world = world_poses(turned)
        set_pose(self.c, "arm/link3", turned["arm/link3"][1])
        try:
            self.wait(lambda d: panel_matches(d, world, ["arm/link3", "arm/link6"]),
                      "arm/link3 turned by 90 degrees in the panel")

            def changed(d):
                now = canvas_pixels(d)
                n = sum(1 for a, b in zip(before, now) if a != b)
                return n if n > 300 else None

            self.wait(changed, "the canvas redrawn with arm/link3 turned")
        finally:
            set_pose(self.c, "arm/link3", q)
            self.wait(lambda d: panel_matches(d, self.world), "arm/link3 back")

    def test_update_rate_of_a_moving_object_and_its_removal(self):
        with Mover(self.d, "spinner", lambda k: ([0.5, -0.5, 0], axis_angle(Z, 0.05 * k))):
            # 20 Hz frames, each with the spinner changed: about 20 changes a second
            rows = self.wait(lambda d: (panel(d).get("spinner") or {}).get("rate", 0) >= 16
                             and panel(d), "the spinner's rate near 20 Hz")
            self.assertLessEqual(rows["spinner"]["rate"], 20.0)  # 40 frames in 2 s at most
            self.assertEqual(rows["arm/base"]["rate"], 0.0)
        self.delete("spinner")

    def test_motion_is_interpolated_between_frames(self):
        # A glider moving along x at 0.4 m/s, sent 50 times a second, shown from 20 Hz frames:
        # the x it is drawn at (through the page's orientViewer hook) is, in most animation
        # frames, none of the x values the frames carried (it is drawn between two of them),
        # and it never goes back. This holds at any display rate, even one below 20 Hz.
        with Mover(self.d, "glider", lambda k: ([-0.6 + 0.008 * k, -0.4, 0.1], [1, 0, 0, 0])):
            self.wait(lambda d: "glider" in panel(d), "the glider listed")
            seen = frames(self.driver)
            self.wait(lambda d: frames(d) >= seen + 3, "three frames (and the camera fitted)")
            got = self.driver.execute_async_script("""
                const done = arguments[arguments.length - 1];
                const app = orientViewer, sub = app.conn.sub;
                const carried = [sub.world.get("glider").p[0]];
                sub.on("change", (name, pose) => {
                  if (name === "glider" && pose) carried.push(pose.p[0]);
                });
                const drawn = [];
                const step = () => {
                  drawn.push(app.objects.get("glider").visual.position.x);
                  if (drawn.length < 40) requestAnimationFrame(step);
                  else done({carried, drawn});
                };
                requestAnimationFrame(step);""")
        self.delete("glider")
        carried, drawn = got["carried"], got["drawn"]
        self.assertGreaterEqual(len(carried), 3, got)
        between = [x for x in drawn if min(abs(x - c) for c in carried) > 1e-9]
        # Without interpolation none would be between; on a machine busy with other tests a
        # frame that comes late holds the glider at its value for a while (24 of 40 were
        # between in a `make test`, 35 or more when alone), so a third is asked for.
        self.assertGreaterEqual(len(between), len(drawn) / 3,
                                "drawn at the frames' values, not between them: %s" % got)
        self.assertTrue(all(b >= a - 1e-9 for a, b in zip(drawn, drawn[1:])),
                        "the glider went back: %s" % got)

    def delete(self, name):
        r = self.c.request({"op": "delete", "name": name, "id": "del-" + name}, timeout=2.0)
        self.assertEqual(r and r.get("op"), "ack", r)
        self.wait(lambda d: name not in panel(d) and not d.find_elements(
            By.CSS_SELECTOR, '#labels .label[data-name="%s"]' % name), name + " gone")

    def test_filter_resubscribes_and_pause_freezes(self):
        self.wait(lambda d: panel_matches(d, self.world), "the arm in the panel")
        box = self.driver.find_element(By.ID, "filter")
        box.clear()
        box.send_keys("arm/link[4-6]", Keys.ENTER)
        try:
            self.wait(lambda d: sorted(panel(d)) == ["arm/link4", "arm/link5", "arm/link6"],
                      "only links 4 to 6 after filtering")
            box.clear()
            box.send_keys("arm/[", Keys.ENTER)  # not refused: a lone [ is a literal
            box.clear()
            box.send_keys("x" * 129, Keys.ENTER)  # over 128 bytes: the daemon refuses it
            self.wait(lambda d: box.get_attribute("aria-invalid") == "true",
                      "the refused glob marked")
            self.assertIn("bad_value", box.get_attribute("title"))
            self.wait(lambda d: "filter refused: bad_value" in status(d)[1],
                      "the refusal in the status line")
            self.wait(lambda d: sorted(panel(d)) == [], "the valid 'arm/[' kept")
        finally:
            box.clear()
            box.send_keys(Keys.ENTER)
        self.wait(lambda d: panel_matches(d, self.world), "the whole arm after clearing")

        pause = self.driver.find_element(By.ID, "pause")
        pause.click()
        try:
            self.assertEqual(pause.get_attribute("aria-pressed"), "true")
            frozen = panel(self.driver)["arm/link1"]["q"]
            set_pose(self.c, "arm/link1", axis_angle(Z, 1.0))
            # three frames later the page has had the change (acked before the next tick),
            # but the paused panel shows what it showed
            seen = frames(self.driver)
            self.wait(lambda d: frames(d) >= seen + 3, "three more frames while paused")
            self.assertEqual(panel(self.driver)["arm/link1"]["q"], frozen)
        finally:
            pause.click()
            set_pose(self.c, "arm/link1", self.local["arm/link1"][1])
        self.wait(lambda d: panel_matches(d, self.world), "the arm again after resuming")


class Installed(unittest.TestCase):
    def test_every_file_the_page_loads_is_installed(self):
        # web/CMakeLists.txt installs a list of files; the page's own references (href, src,
        # imports of "./...") must all be in it, or the installed viewer breaks.
        with open(os.path.join(WEB, "CMakeLists.txt"), encoding="utf-8") as f:
            m = re.search(r"install\(FILES([^)]*)DESTINATION", f.read())
        installed = set(m.group(1).split())
        wanted, todo = set(), ["index.html"]
        while todo:
            name = todo.pop()
            if name in wanted:
                continue
            wanted.add(name)
            with open(os.path.join(WEB, name), encoding="utf-8") as f:
                text = f.read()
            refs = re.findall(r'(?:href|src)="([^":]+)"|from "\./([^"]+)"', text)
            todo += [a or b for a, b in refs]
        self.assertEqual(wanted - installed, set())


class Reconnect(unittest.TestCase):
    """A closed connection: the status line shows its close code and reason, and the page
    connects again by itself (every 2 s)."""

    def closed_with(self, driver):
        """(data-close-code, data-close-reason) of #status: the last close."""
        return tuple(driver.execute_script(
            "const s = document.getElementById('status');"
            "return [s.dataset.closeCode || null, s.dataset.closeReason || null];"))

    def test_idle_close_is_shown_and_the_page_reconnects(self):
        # --ws-idle 1: the daemon closes the page's connection (4002 "idle") before its next
        # ping (every 5 s); it reconnects, and is closed again, as long as the test lasts
        driver = DRIVER
        with Daemon("--http-port", "auto", "--http-root", WEB, "--ws-idle", "1") as d:
            with d.client() as c:
                set_pose(c, "probe", axis_angle(X, 0.5), [0, 0, 0.2])
            driver.get(viewer_url(d))
            wait_for(driver, lambda dr: "probe" in panel(dr), "the object listed")
            wait_for(driver, lambda dr: "closed: 4002 idle" in status(dr)[1],
                     "the status showing close code 4002 and its reason")
            self.assertEqual(self.closed_with(driver), ("4002", "idle"))
            wait_for(driver, lambda dr: status(dr)[0] == "open" and "live" in status(dr)[1],
                     "the page connected again")
            driver.get("about:blank")

    def test_the_page_reconnects_to_a_restarted_daemon(self):
        driver = DRIVER
        d = start_daemon()
        try:
            with d.client() as c:
                set_pose(c, "first", axis_angle(X, 0.5), [0, 0, 0.2])
            url = viewer_url(d)
            driver.get(url)
            wait_for(driver, lambda dr: "first" in panel(dr), "the first daemon's object")
        finally:
            d.stop()
        # a stopping daemon closes with 1001 "closing" (PROTOCOL.md, WebSocket); the status
        # line keeps saying so while the page retries
        wait_for(driver, lambda dr: status(dr)[0] in ("closed", "connecting")
                 and "closed: 1001 closing" in status(dr)[1],
                 "the status showing close code 1001 and its reason")
        self.assertEqual(self.closed_with(driver), ("1001", "closing"))
        d2 = start_daemon(urllib.parse.urlsplit(url).port)
        try:
            with d2.client() as c:
                set_pose(c, "second", axis_angle(Y, 0.5), [0, 0, 0.3])
            wait_for(driver, lambda dr: sorted(panel(dr)) == ["second"] and
                     status(dr)[0] == "open", "the page reconnected to the second daemon")
            driver.get("about:blank")
        finally:
            d2.stop()


if __name__ == "__main__":
    unittest.main()
