"""orient.tap: the daemon's raw tap, every update as it is applied (PROTOCOL.md "tap").

A Tap (made by Client.tap()) is a subscription with "tap":true: instead of frames, orientd
sends one entry for each set, rotate and delete it applies to a matching name, the moment it
applies it, with the pose the update made, the sender's seq and t, the sample time, the
arrival time, the source and the key. It needs the admin permission when the daemon has keys,
and carries only the names the key may read. At most 8 taps per daemon; each gets at most
--tap-rate entries a second, and an entry after a loss says how many were lost (`dropped`).

Like a Subscription it has its own socket and works while it is read: poll(), iteration,
entries(). It renews itself at half its `expires`. Not thread-safe; close it to unsubscribe.
"""
import collections

from . import protocol
from .errors import Error
from .stream import Stream

__all__ = ["Tap", "TapEntry"]


def _vec(v, n):
    return tuple(float(c) for c in v) if isinstance(v, list) and len(v) == n else None


def _setting(v, auto_ok):
    """An own smoothing setting of an entry: None (absent: none of its own), a float (ms) or,
    where auto_ok, "auto"; anything else is a malformed entry (ValueError)."""
    if v is None or (auto_ok and v == "auto"):
        return v
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v < float("inf"):
        raise ValueError("tau_ms and delay_ms are numbers >= 0 or \"auto\"")
    return float(v)


class TapEntry:
    """One applied update. kind: "set", "rotate" or "delete"; name; for set and rotate, q
    (w, x, y, z), p (x, y, z) or None for an object without a position, parent (None: a root)
    and mode: the local target the update made (a set of them reproduces it); tau_ms and
    delay_ms, the object's own smoothing settings after it (ms, delay_ms also "auto"; None
    where it has none of its own, so that set(..., tau_ms=e.tau_ms, delay_ms=e.delay_ms)
    reproduces them too); teleport; seq and t as the sender sent them (None when absent); at,
    the sample time on the daemon's clock; arrival, the daemon's clock when it arrived; source
    "host:port"; key (None: unsigned); dropped, entries lost to the rate just before this one.
    raw: the datagram."""

    __slots__ = ("kind", "name", "q", "p", "parent", "mode", "tau_ms", "delay_ms", "teleport",
                 "seq", "t", "at", "arrival", "source", "key", "dropped", "raw")

    def __init__(self, msg, raw):
        self.kind, self.name, self.raw = msg["kind"], msg["name"], raw
        self.q, self.p = _vec(msg.get("q"), 4), _vec(msg.get("p"), 3)
        self.parent, self.mode = msg.get("parent"), msg.get("mode")
        self.tau_ms = _setting(msg.get("tau_ms"), False)
        self.delay_ms = _setting(msg.get("delay_ms"), True)
        self.teleport = msg.get("teleport") is True
        self.seq, self.t = msg.get("seq"), msg.get("t")
        self.at, self.arrival = float(msg["at"]), float(msg["arrival"])
        self.source, self.key = msg["source"], msg.get("key")
        self.dropped = int(msg.get("dropped", 0))

    def __repr__(self):
        return "<orient.TapEntry %s %s at %r>" % (self.kind, self.name, self.arrival)


class Tap(Stream):
    """The entries of a raw tap (see the module). Attributes: expires and rate as the daemon
    granted them; entry_count (entries read); dropped (entries the daemon's rate lost, as the
    entries told); renewals; errors (error replies that answered nothing)."""

    def __init__(self, client, globs):
        if len(globs) == 1 and not isinstance(globs[0], str):
            globs = tuple(globs[0])
        msg = {"op": "subscribe", "tap": True}
        flt = protocol.filter_field(globs)
        if flt is not None:
            msg["filter"] = flt
        self._msg = msg
        self._client = client
        self._ready = collections.deque()
        self.errors = collections.deque(maxlen=256)
        self.entry_count = self.dropped = self.renewals = 0
        self.expires = self.rate = None
        self.closed = False
        self._renewal = None
        self._error = None
        self._renew_at = 0.0
        self._conn = client._connection(self._on_datagram)
        try:
            self._granted(self._conn.call(self._msg))
        except BaseException:
            self._conn.close()
            raise

    def __repr__(self):
        return "<orient.Tap %s%s>" % (self._msg.get("filter", "*"),
                                      " closed" if self.closed else "")

    def poll(self, timeout=None):
        """The next TapEntry, waiting at most timeout seconds (None: until one comes); None when
        the timeout passes or the tap is closed. Raises orient.Error once for a renewal the
        daemon refused."""
        return Stream.poll(self, timeout)

    def _wake_times(self, now):
        return [self._renew_at] if self._renewal is None else []

    def entries(self, count=None, duration=None):
        """Yields entries until count have come, duration seconds have passed, or the tap is
        closed."""
        return self._items(count, duration)

    def _granted(self, req):
        r = req.reply
        if r.get("op") != "subscribed" or r.get("tap") is not True:
            raise Error("internal", "a tap was answered %r" % (r,), req.id)
        exp, rate = r.get("expires"), r.get("rate")
        self.expires = float(exp) if isinstance(exp, (int, float)) and exp > 0 else 1.0
        self.rate = float(rate) if isinstance(rate, (int, float)) else None
        self._renew_at = req.sent_at + self.expires / 2

    def _maintain(self, now):
        if self._settle_renewal(now) and now >= self._renew_at:
            self._renewal = self._conn.start(self._msg, retry=True, retries=None)
            self.renewals += 1

    def _on_datagram(self, msg, raw):
        op = msg.get("op")
        if op == "tap":
            try:
                e = TapEntry(msg, raw)
            except (KeyError, TypeError, ValueError, OverflowError):
                return      # a malformed entry ("dropped":1e400 too): nothing orientd sends
            self.entry_count += 1
            self.dropped += e.dropped
            self._ready.append(e)
        elif op == "error":
            self.errors.append(Error(msg.get("code", "internal"), msg.get("detail", ""),
                                     msg.get("id")))
