#!/usr/bin/env python3
"""bench/follow_lag.py BUILD_DIR: follow mode's lag behind a moving target, at 20, 60 and 240 Hz
ticks (the table in README's Modes section). A sender turns one object at 90 degrees a second,
30 updates a second (a held input); a subscriber compares each frame's angle with the angle the
motion has at the frame's arrival, after a 2 s warm-up, for 6 s. Prints the median lag per tick
rate (ms), and the model: tau - dt/2 (the discrete smoothing of a ramp) plus half the input's
interval (its hold). Python 3 standard library only; the daemon comes from BUILD_DIR."""
import json
import math
import os
import socket
import statistics
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "integration"))
import harness  # noqa: E402

SPEED = math.radians(90)  # rad/s
INPUT_HZ = 30
TAU_MS = 100


def lag_ms(tick_hz, seconds=6.0, warmup=2.0):
    with harness.Daemon("--mode", "follow", "--smoothing-ms", TAU_MS, "--tick-hz", tick_hz,
                        "--log-level", "warn") as d, d.client() as c:
        c.subscribe(["lag"])
        out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        t0 = time.monotonic()
        stop = t0 + seconds

        def send():
            k = 0
            while t0 + k / INPUT_HZ <= stop:
                left = t0 + k / INPUT_HZ - time.monotonic()
                if left > 0:
                    time.sleep(left)
                q = harness.axis_angle([0, 0, 1], SPEED * k / INPUT_HZ)
                out.sendto(json.dumps({"op": "set", "name": "lag", "q": q}).encode(), d.addr)
                k += 1
        sender = threading.Thread(target=send)
        sender.start()
        lags = []
        while time.monotonic() < stop:
            got = c.recv(0.5)
            if not got or not got[0] or got[0].get("op") != "state":
                continue
            now = time.monotonic()
            for o in got[0].get("objects", []):
                if o["name"] == "lag" and now - t0 > warmup:
                    shown = 2 * math.atan2(o["q"][3], o["q"][0])
                    true = SPEED * (now - t0)
                    while true - shown > math.pi:
                        shown += 2 * math.pi
                    lags.append((true - shown) / SPEED * 1000)
        sender.join()
        out.close()
        return statistics.median(lags)


def main():
    if len(sys.argv) > 1:
        os.environ["ORIENTD"] = os.path.join(sys.argv[1], "daemon", "orientd")
        harness.ORIENTD = os.environ["ORIENTD"]
    print("| tick | lag p50 (measured) | model: tau - dt/2 + input hold |")
    print("|---|---|---|")
    for hz in (20, 60, 240):
        dt = 1000 / hz
        model = dt * math.exp(-dt / TAU_MS) / (1 - math.exp(-dt / TAU_MS)) + 500 / INPUT_HZ
        print("| %d Hz | %.0f ms | %.0f ms |" % (hz, lag_ms(hz), model))


if __name__ == "__main__":
    main()
