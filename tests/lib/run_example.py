"""Runs one example of examples/ for a second against a real orientd ($ORIENTD) and checks what
it printed: run_example.py NAME COMMAND... (the host, port and seconds are appended; the
monitor gets its glob first, and a mover beside it so that something moves)."""
import os
import re
import subprocess
import sys
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
import harness  # noqa: E402  (after the path is set)

EXPECT = {
    # the subscriber saw all 40 objects, with no part lost
    "game_loop": re.compile(r"^t=1\.00 objects=40 frames=\d+ parts_lost=0$", re.M),
    # about 200 steps in the second, and the tool's pose read back
    "robot_arm": re.compile(r"^steps (19\d|20\d) .*\ntool in base: p .*\nerrors 0$", re.M),
    # the mover's object seen, moving
    "monitor": re.compile(r"^objects 1 frames [1-9]\d* parts_lost 0 .* fastest mover/x=\d", re.M),
}


def move(addr, stop):
    """Sets mover/x on a circle at 50 Hz until stop is set (the monitor's subject)."""
    with harness.Client(addr) as c:
        k = 0
        while not stop.is_set():
            c.send({"op": "set", "name": "mover/x", "p": [k * 0.01, 0, 0], "q": [1, 0, 0, 0]})
            k += 1
            time.sleep(0.02)


def main():
    name, command = sys.argv[1], sys.argv[2:]
    with harness.Daemon("--tick-hz", "60") as d:
        extra = ["mover/*"] if name == "monitor" else []
        stop = threading.Event()
        mover = threading.Thread(target=move, args=(d.addr, stop))
        if name == "monitor":
            mover.start()
        try:
            p = subprocess.run(command + extra + [d.host, str(d.port), "1"], capture_output=True,
                               text=True, timeout=30, stdin=subprocess.DEVNULL)
        finally:
            stop.set()
            if mover.is_alive():
                mover.join()
    sys.stdout.write(p.stdout)
    sys.stderr.write(p.stderr)
    if p.returncode != 0:
        sys.exit("%s exited %d" % (name, p.returncode))
    if not EXPECT[name].search(p.stdout):
        sys.exit("%s printed what it should not: %r" % (name, p.stdout))
    print("1 passed, 0 failed")


if __name__ == "__main__":
    main()
