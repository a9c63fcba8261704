"""orient.subscription: a stream of state frames, assembled into a world of poses.

A Subscription has its own socket (orientd keeps one subscription per source address and
port), and does its work while you read it: poll(), iteration, frames() or wait_until(). That
work is:

- Assembly. A frame too big for one datagram comes as parts (PROTOCOL.md "State frames"). Each
  part is applied to .world as it arrives, and the Frame is handed out once all its parts are
  in, or given up when a newer frame is complete or after a short wait: its lost parts leave
  the previous state of their objects and are counted (parts_lost).
- Order. Every object remembers the tick its state came from, so a late datagram changes only
  the objects no newer frame has described (counted in `late`), and a removal is never undone
  by an older frame. A complete keyframe is the whole world: objects it does not list are
  dropped, and anything older than it is ignored (`stale`).
- Renewal. The subscription is repeated at half its `expires`, and at once when nothing has
  arrived for a while (3 frame intervals, at least 0.5 s), with the same filter; a renewal is
  resent until answered. An expired cookie (bad_cookie) or a daemon restart (every cookie
  changes, and the tick starts over) is handled inside: a fresh challenge, a new subscription,
  and the new daemon's first keyframe, whose smaller tick then starts a new epoch (counted in
  `restarts`) instead of being ignored as old.

Not thread-safe: read it from one thread. Close it (or use it as a context manager) to
unsubscribe.
"""
import collections
import math
import time

from . import protocol
from .errors import Error
from .pose import ORIGIN, Pose
from .stream import Stream

__all__ = ["Subscription", "Frame"]

# Renew at once after this long without any datagram (at least; 3 frame intervals otherwise):
# frames come every 1/hz seconds even when nothing changes, so silence means a lost
# subscription (a daemon restart) or a lost path.
SILENCE_MIN_S = 0.5
# An incomplete frame is given up after this long (at least; 2 frame intervals otherwise) if
# no newer frame completes first.
GIVE_UP_MIN_S = 0.2
ZERO3 = (0.0, 0.0, 0.0)


class Frame:
    """One state frame, its parts assembled.

    tick, t: the daemon's tick and clock (s). full: a keyframe. complete: every part arrived
    (parts in all, missing of them lost). objects: name -> Pose as this frame carried it.
    removed: the names this frame removed from the world: the daemon's `removed` list, and
    for a complete keyframe the objects it did not list.
    """

    __slots__ = ("tick", "t", "full", "complete", "parts", "missing", "objects", "removed")

    def __init__(self, tick, t, full, parts):
        self.tick, self.t, self.full, self.parts = tick, t, full, parts
        self.complete = False
        self.missing = 0
        self.objects = {}
        self.removed = []

    def __repr__(self):
        return "Frame(tick=%d, full=%s, complete=%s, %d objects, %d removed)" % (
            self.tick, self.full, self.complete, len(self.objects), len(self.removed))


class _Assembly:
    """The parts of one tick received so far."""

    __slots__ = ("frame", "got", "first_at")

    def __init__(self, frame, now):
        self.frame = frame
        self.got = set()
        self.first_at = now


def _expires(v):
    """The subscription's lifetime as the daemon said, made usable: a missing, negative, zero
    or absurd value must neither flood the daemon with renewals nor never renew."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v) or v <= 0:
        return 1.0
    return min(float(v), 86400.0)


class Subscription(Stream):
    """State frames of the objects that match a filter (made by Client.subscribe()).

    Attributes:
        world: name -> Pose, the objects as the frames last described them (world poses, or
            local ones with space="local"; parent as last sent; omega and vel with
            velocity=True).
        on_change: None, or a callable(name, pose) called for each object whose pose changed
            (pose None: it was removed), after the datagram that changed it is applied, from
            the thread that reads the subscription.
        expires, hz, every: as the daemon's last `subscribed` reply said.
        frame_count, parts_lost, frames_lost, late, stale, renewals, restarts: counters
            (frames handed out; parts of given-up frames; frames whose tick never came; datagrams
            that came after a newer frame, and below a keyframe; renewals sent; epochs begun
            because the daemon restarted).
        errors: error replies that answered nothing (e.g. rate_limited).

    Reading: poll(timeout) returns the next Frame or None; iterating blocks for each next
    frame; frames(count, duration) is a bounded iteration; wait_until(pred, timeout) reads
    until pred(subscription) is true. The subscription renews itself only while it is read:
    one left unread past `expires` lapses on the daemon, and is renewed by the next read.
    An error the daemon answers a renewal with (forbidden after a key change,
    too_many_subscribers after a restart) is raised once from the read that sees it, and the
    renewal is tried again a second later.
    """

    def __init__(self, client, globs, hz=None, velocity=False, space="world",
                 on_change=None):
        if len(globs) == 1 and not isinstance(globs[0], str):
            globs = tuple(globs[0])      # subscribe(["a/*", "b/*"]) as well as ("a/*", "b/*")
        msg = {"op": "subscribe"}
        flt = protocol.filter_field(globs)
        if flt is not None:
            msg["filter"] = flt
        if hz is not None:
            hz = protocol.number(hz, "hz")
            if not protocol.HZ_MIN <= hz <= protocol.HZ_MAX:
                raise protocol._local("bad_value", "hz is 0.1..1000")
            msg["hz"] = hz
        if space not in protocol.SPACES:
            raise protocol._local("bad_value", 'space is "world" or "local"')
        if space != "world":
            msg["space"] = space
        if velocity:
            msg["velocity"] = True
        self._msg = msg
        self.space = space
        self.velocity = bool(velocity)
        self.on_change = on_change
        self.world = {}
        self.errors = collections.deque(maxlen=256)
        self.frame_count = self.parts_lost = self.frames_lost = 0
        self.late = self.stale = self.renewals = self.restarts = 0
        self.expires = self.hz = self.every = None
        self.closed = False
        self._client = client
        self._ticks = {}        # name -> tick of the state in world
        self._gone = {}         # name -> tick of its removal (until a keyframe passes it)
        self._floor = -1        # ticks below it are older than a complete keyframe
        self._newest = -1       # the largest tick seen in this epoch
        self._last_done = None  # the tick of the newest frame handed out or given up
        self._pending = {}      # tick -> _Assembly
        self._ready = collections.deque()
        self._changes = collections.deque()
        self._suspect = False   # the cookie changed: a smaller keyframe tick is a restart
        self._renewal = None
        self._error = None
        self._renew_at = self._last_renew = 0.0
        self._silence = SILENCE_MIN_S
        self._give_up = GIVE_UP_MIN_S
        self._conn = client._connection(self._on_datagram)
        try:
            self._granted(self._conn.call(self._msg))
        except BaseException:
            self._conn.close()
            raise
        self._last_rx = time.monotonic()

    def __repr__(self):
        return "<orient.Subscription %s %d objects%s>" % (
            self._msg.get("filter", "*"), len(self.world), " closed" if self.closed else "")

    # ---- Reading --------------------------------------------------------------------------

    def poll(self, timeout=None):
        """The next Frame, waiting at most timeout seconds (None: until one comes); None when
        the timeout passes or the subscription is closed. Raises orient.Error once for a
        renewal the daemon refused."""
        return Stream.poll(self, timeout)

    def _before_reading(self):
        self._deliver_changes()

    def _wake_times(self, now):
        wake = []
        if self._renewal is None:   # a pending one wakes us through its deadline
            wake.append(min(self._renew_at, max(self._last_rx, self._last_renew) + self._silence))
        if self._pending:
            wake.append(min(a.first_at for a in self._pending.values()) + self._give_up)
        return wake

    def _received(self):
        self._last_rx = time.monotonic()

    def frames(self, count=None, duration=None):
        """Yields frames until count have come, duration seconds have passed, or the
        subscription is closed."""
        return self._items(count, duration)

    def wait_until(self, pred, timeout=5.0):
        """Reads frames (applying them to world, handing none out) until pred(self) is true;
        returns its last value, falsy if timeout seconds passed first."""
        end = time.monotonic() + timeout
        while True:
            v = pred(self)
            left = end - time.monotonic()
            if v or left <= 0 or self.closed:
                return v
            self.poll(left)
            self._ready.clear()

    # ---- Renewal --------------------------------------------------------------------------

    def _granted(self, req):
        r = req.reply
        if r.get("op") != "subscribed":
            raise Error("internal", "subscribe was answered %r" % (r.get("op"),), req.id)
        self.expires = _expires(r.get("expires"))
        hz, every = r.get("hz"), r.get("every")
        self.hz = float(hz) if isinstance(hz, (int, float)) and hz > 0 else None
        self.every = int(every) if isinstance(every, int) and every > 0 else None
        interval = 1.0 / self.hz if self.hz else 0.0
        self._silence = max(SILENCE_MIN_S, 3 * interval)
        self._give_up = max(GIVE_UP_MIN_S, 2 * interval)
        self._renew_at = req.sent_at + self.expires / 2
        if req.challenges or req.cookie_retried:
            self._suspect = True    # a new cookie: perhaps a new daemon

    def _maintain(self, now):
        """Renewal and giving up on incomplete frames."""
        if self._settle_renewal(now):
            silent = now >= max(self._last_rx, self._last_renew) + self._silence
            if now >= self._renew_at or silent:
                if silent:
                    self._suspect = True
                self._renewal = self._conn.start(self._msg, retry=True, retries=None)
                self._last_renew = now
                self.renewals += 1
        if self._pending:
            oldest = min(self._pending.values(), key=lambda a: a.first_at)
            if now - oldest.first_at >= self._give_up:
                self._finish_through(oldest.frame.tick)

    # ---- Frames ---------------------------------------------------------------------------

    def _on_datagram(self, msg, raw):
        op = msg.get("op")
        if op == "state":
            try:
                self._on_part(msg, time.monotonic())
            except (KeyError, TypeError, ValueError):
                pass        # a malformed frame: nothing the daemon sends
        elif op == "error":
            self.errors.append(Error(msg.get("code", "internal"), msg.get("detail", ""),
                                     msg.get("id")))

    def _on_part(self, msg, now):
        tick = msg["tick"]
        i, n = msg["part"]
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in (tick, i, n)) \
                or not 0 <= i < n:
            return
        full = msg.get("full") is True
        if self._suspect and full and tick < self._newest:
            self._new_epoch()
        if tick > self._newest:
            self._newest = tick
            self._suspect = False
        if tick < self._floor:
            self.stale += 1
            return
        objects = msg.get("objects") or ()
        removed = msg.get("removed") or ()
        if self._last_done is not None and tick <= self._last_done:
            self.late += 1
            self._apply(tick, full, objects, removed, None)
            return
        a = self._pending.get(tick)
        if a is None:
            a = self._pending[tick] = _Assembly(Frame(tick, msg.get("t"), full, n), now)
        if i in a.got:
            return          # a duplicated datagram
        a.got.add(i)
        self._apply(tick, full, objects, removed, a.frame)
        if len(a.got) == a.frame.parts:
            self._finish_through(tick)

    def _new_epoch(self):
        """The daemon restarted: its ticks start over, so forget every tick of the old one."""
        self._ticks.clear()
        self._gone.clear()
        self._pending.clear()
        self._floor = self._newest = -1
        self._last_done = None
        self.restarts += 1

    def _pose(self, e, full):
        name = e["name"]
        if "parent" in e:
            parent = e["parent"]
        elif full or self.space == "local":
            parent = None   # such frames give every parent there is
        else:
            old = self.world.get(name)
            parent = old.parent if old is not None else None
        if self.velocity:
            return Pose(q=e["q"], p=e.get("p", ORIGIN), parent=parent,
                        omega=e.get("omega", ZERO3), vel=e.get("vel", ZERO3), name=name)
        return Pose(q=e["q"], p=e.get("p", ORIGIN), parent=parent, name=name)

    def _apply(self, tick, full, objects, removed, frame):
        """Applies a part's entries to world, object by object, unless a newer frame already
        described the object; records them in frame (None for a late part)."""
        for e in objects:
            try:
                pose = self._pose(e, full)
            except (KeyError, TypeError, ValueError):
                continue
            name = pose.name
            if frame is not None:
                frame.objects[name] = pose
            if self._ticks.get(name, -1) >= tick or self._gone.get(name, -1) >= tick:
                continue
            self._ticks[name] = tick
            self._gone.pop(name, None)
            old = self.world.get(name)
            self.world[name] = pose
            if old != pose and self.on_change is not None:
                self._changes.append((name, pose))
        for name in removed:
            if not isinstance(name, str):
                continue
            # an entry of this same frame wins: the object was made again
            if self._ticks.get(name, -1) >= tick:
                continue
            if frame is not None:
                frame.removed.append(name)
            self._remove(name, tick)

    def _remove(self, name, tick):
        self._ticks.pop(name, None)
        self._gone[name] = tick
        if self.world.pop(name, None) is not None and self.on_change is not None:
            self._changes.append((name, None))

    def _finish_through(self, tick):
        """Hands out every pending frame up to tick, in order; those not complete are given
        up."""
        for k in sorted(k for k in self._pending if k <= tick):
            a = self._pending.pop(k)
            f = a.frame
            f.complete = len(a.got) == f.parts
            f.missing = f.parts - len(a.got)
            self.parts_lost += f.missing
            if f.complete and f.full:
                self._keyframe(f)
            if self._last_done is not None and self.every:
                self.frames_lost += max(0, (k - self._last_done) // self.every - 1)
            self._last_done = k
            self.frame_count += 1
            self._ready.append(f)

    def _keyframe(self, f):
        """A complete keyframe is the whole world at its tick."""
        for name in list(self.world):
            if name not in f.objects and self._ticks.get(name, -1) < f.tick:
                f.removed.append(name)
                self._remove(name, f.tick)
        self._floor = f.tick
        for name in [n for n, k in self._gone.items() if k < f.tick]:
            del self._gone[name]

    def _deliver_changes(self):
        cb = self.on_change
        if cb is None:
            self._changes.clear()
            return
        while self._changes:
            name, pose = self._changes.popleft()
            cb(name, pose)
