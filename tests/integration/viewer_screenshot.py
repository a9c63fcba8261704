"""tests/integration/viewer_screenshot.py: docs/viewer.png, the README's picture of the viewer.

Starts this build's orientd serving web/, publishes test_viewer.py's 7-link arm with its
flange (arm/link6) turning, opens the viewer in headless Chromium at 1280x800 and saves a
screenshot once the panel shows the arm and the flange's update rate. Run it with Debian's
interpreter (python3-selenium, chromium, chromium-driver):

    /usr/bin/python3 tests/integration/viewer_screenshot.py [OUT.png]    # default docs/viewer.png

ORIENTD selects the daemon (default build/daemon/orientd), as for the tests.
"""
import os
import sys

import harness
import test_viewer as tv


def main(out):
    local = tv.arm_local()
    _, flange_q, flange_p = local["arm/link6"]

    def flange(k):  # 50 updates a second, 1.5 rad/s about its own z
        return flange_p, tv.qmul(flange_q, tv.axis_angle(tv.Z, 0.03 * k))

    driver = tv.start_browser()
    try:
        with tv.start_daemon() as d, d.client() as c:
            tv.publish_arm(c, local)
            driver.get(tv.viewer_url(d))
            world = tv.world_poses(local)
            tv.wait_for(driver, lambda dr: tv.panel_matches(dr, world, tv.NAMES[:-1]),
                        "the arm in the panel")
            with tv.Mover(d, "arm/link6", flange):
                tv.wait_for(driver, lambda dr: tv.panel(dr)["arm/link6"]["rate"] == 20.0,
                            "the flange changing in every frame (20 Hz)")
                png = driver.get_screenshot_as_png()
            driver.get("about:blank")
    finally:
        driver.quit()
    width, height, _, _ = tv.png_rows(png)
    assert (width, height) == (tv.WIDTH, tv.HEIGHT), (width, height)
    with open(out, "wb") as f:
        f.write(png)
    print("%s: %dx%d, %d bytes" % (out, width, height, len(png)))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(harness.REPO, "docs", "viewer.png"))
