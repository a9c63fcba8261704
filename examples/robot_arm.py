#!/usr/bin/env python3
"""examples/robot_arm.py: a robot controller on the orient Python package: a 7-link arm, each
link a child of the one before (base, shoulder, upper, elbow, fore, wrist, tool), its joint
angles driven at 200 Hz, all 7 links sent as one batch datagram per step; at the end the tool's
pose in the base's frame (lookup, tf2's lookupTransform).

    PYTHONPATH=python python3 examples/robot_arm.py [HOST [PORT [SECONDS]]]   (127.0.0.1 47800 5)
"""
import math
import sys
import time

import orient

LINKS = ["base", "shoulder", "upper", "elbow", "fore", "wrist", "tool"]
LENGTH = 0.25   # metres from one joint to the next
RATE_HZ = 200


def joint(i, t):
    """Link i's local pose at time t: alternate joints about z and y, 0.25 m along x."""
    a = 0.6 * math.sin(t * (0.5 + 0.2 * i))
    axis = (0, 0, 1) if i % 2 == 0 else (0, 1, 0)
    return dict(axis=axis, angle=a, p=(0.0, 0.0, 0.0) if i == 0 else (LENGTH, 0.0, 0.0))


def main():
    host = sys.argv[1] if len(sys.argv) > 1 else None
    port = int(sys.argv[2]) if len(sys.argv) > 2 else None
    seconds = float(sys.argv[3]) if len(sys.argv) > 3 else 5.0
    with orient.Client(host, port) as c:
        start, step = time.monotonic(), 0
        while True:
            t = step / RATE_HZ
            if t > seconds:
                break
            delay = start + t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            with c.batch() as b:
                for i, name in enumerate(LINKS):
                    parent = "arm/" + LINKS[i - 1] if i else None
                    b.set("arm/" + name, parent=parent, seq=step, t=t, **joint(i, t))
            step += 1
        tf = c.lookup("arm/base", "arm/tool")
        print("steps %d in %.2f s (%.0f Hz)" % (step, time.monotonic() - start,
                                                 step / max(1e-9, time.monotonic() - start)))
        print("tool in base: p %.4f %.4f %.4f q %.4f %.4f %.4f %.4f" % (tf.p + tf.q))
        print("errors %d" % len(c.collect_errors()))


if __name__ == "__main__":
    main()
