#!/usr/bin/env python3
"""examples/monitor.py: a viewer-less monitor on the orient Python package: subscribes to a glob
and prints, once a second, how many objects the world holds, the frames and parts lost, and
the objects that moved fastest (from their velocities), until the time is up or Ctrl-C.

    PYTHONPATH=python python3 examples/monitor.py [GLOB [HOST [PORT [SECONDS]]]]   (* ... 5)
"""
import math
import sys
import time

import orient


def speed(pose):
    return math.sqrt(sum(v * v for v in pose.vel)) if pose.vel else 0.0


def main():
    glob = sys.argv[1] if len(sys.argv) > 1 else "*"
    host = sys.argv[2] if len(sys.argv) > 2 else None
    port = int(sys.argv[3]) if len(sys.argv) > 3 else None
    seconds = float(sys.argv[4]) if len(sys.argv) > 4 else 5.0
    with orient.Client(host, port) as c, c.subscribe(glob, hz=20, velocity=True) as sub:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            for _ in sub.frames(duration=min(1.0, max(0.0, end - time.monotonic()))):
                pass
            fastest = sorted(sub.world.items(), key=lambda kv: -speed(kv[1]))[:3]
            print("objects %d frames %d parts_lost %d frames_lost %d restarts %d fastest %s" % (
                len(sub.world), sub.frame_count, sub.parts_lost, sub.frames_lost, sub.restarts,
                " ".join("%s=%.2fm/s" % (n, speed(p)) for n, p in fastest)), flush=True)


if __name__ == "__main__":
    try:
        main()
    except KeyboardInterrupt:
        pass
