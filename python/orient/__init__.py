"""orient: a Python client for orientd, the pose server (docs/PROTOCOL.md).

Pure standard library, Python 3.9 or newer. Quaternions are scalar first, q = (w, x, y, z);
scipy's Rotation.as_quat() is scalar last (x, y, z, w): convert with orient.from_xyzw() and
Pose.xyzw. Positions are metres, angles radians unless deg=True.

The examples run as doctests against the orientd at $ORIENT_HOST:$ORIENT_PORT (the defaults of
Client(); python/README.md says how the tests start one).

>>> import orient
>>> with orient.Client() as c:
...     c.set("demo/arm", euler=(0, 90, 0), order="ZYX", deg=True, p=(0, 0, 1),
...           teleport=True, ack=True)
...     c.set("demo/tool", p=(0.5, 0, 0), parent="demo/arm", ack=True)
...     tool = c.get("demo/tool")
...     with c.subscribe("demo/*") as sub:
...         sub.wait_until(lambda s: len(s.world) == 2, timeout=2)
...         world_tool = sub.world["demo/tool"]
True
>>> tool.parent, tool.p
('demo/arm', (0.5, 0.0, 0.0))
>>> [round(v, 6) for v in world_tool.p]            # the arm's pitch turns the tool down
[0.0, 0.0, 0.5]
"""
from .client import Batch, BatchResult, Client
from .errors import ERROR_CODES, Error, KeyFileError, Timeout
from .pose import Pose, from_xyzw, to_xyzw
from .protocol import UNCHANGED
from .subscription import Frame, Subscription
from .tap import Tap, TapEntry

__version__ = "0.1.0"

__all__ = ["Client", "Batch", "BatchResult", "Subscription", "Frame", "Tap", "TapEntry", "Pose",
           "Error", "Timeout", "KeyFileError", "ERROR_CODES", "UNCHANGED", "from_xyzw",
           "to_xyzw"]
