"""orient.client: Client, the request side of orientd, and Batch.

Examples run against the daemon at $ORIENT_HOST:$ORIENT_PORT (python/README.md, "Doctests").

>>> import orient
>>> with orient.Client() as c:
...     c.set("doc/lamp", euler=(90, 0, 0), order="ZYX", deg=True, p=(0, 0, 2.5),
...           teleport=True, ack=True)
...     lamp = c.get("doc/lamp")
>>> lamp.q, lamp.p
((0.7071067812, 0.0, 0.0, 0.7071067812), (0.0, 0.0, 2.5))
"""
import collections
import os
import threading
import time

from . import protocol
from .connection import Connection
from .errors import Error
from .pose import Pose
from .protocol import UNCHANGED

__all__ = ["Client", "Batch", "BatchResult"]

# Error replies to fire-and-forget requests kept for collect_errors(): the newest ones.
ERRORS_KEPT = 256


def _key_from(key, key_file, secret):
    """The protocol.Key the arguments name, or None without any."""
    if key_file is not None:
        if secret is not None:
            raise ValueError("give key_file or secret, not both")
        return protocol.load_key_file(os.fspath(key_file), key)
    if secret is not None:
        if key is None:
            raise ValueError("a secret needs the key's name (key=)")
        return protocol.Key(key, secret)
    if key is not None:
        raise ValueError("key=%r needs key_file= (or secret=)" % (key,))
    return None


def _pose(reply, **extra):
    """A Pose from an object or transform reply."""
    return Pose(q=reply["q"], p=reply.get("p", (0, 0, 0)), **extra)


class Client:
    """A connection to orientd for requests.

    Client(host=None, port=None, timeout=1.0, key=None, key_file=None, *, secret=None,
    retries=2, max_request=65507)

    - host, port: the daemon; None takes $ORIENT_HOST and $ORIENT_PORT (as orientctl does),
      else 127.0.0.1 and 47800. IPv6 addresses and host names work; a name with both families
      is reached over IPv4.
    - timeout: seconds to wait for each attempt of a request; retries: how many times a
      request that is safe to repeat is sent again after a timeout (every request but a
      rotate without seq). So a call gives up after about timeout * (retries + 1) seconds and
      raises orient.Timeout; sooner if the system says nothing listens on the port.
    - key, key_file: sign every request with the key of that name from the key file
      (orientd's --keys format; a file with one key needs no name). The file must not be
      readable or writable by group or others. secret= (32 bytes, or 64 hex digits) with
      key= gives the secret directly instead.
    - max_request: the daemon's --max-request; batches are split to fit it.

    The cookie handshake, the padding of requests that may be challenged, signing and retries
    are done inside. A Client is safe to share between threads (one request at a time); use it
    as a context manager, or call close(). Subscriptions get their own sockets
    (subscribe()).

    Updates without ack=True are fire-and-forget: no reply, unless the daemon refuses them.
    Such error replies are read whenever the client next waits for a reply, and are kept for
    collect_errors().
    """

    def __init__(self, host=None, port=None, timeout=1.0, key=None, key_file=None, *,
                 secret=None, retries=2, max_request=protocol.REQUEST_MAX):
        if host is None:
            host = os.environ.get("ORIENT_HOST") or protocol.DEFAULT_HOST
        if port is None:
            port = int(os.environ.get("ORIENT_PORT") or protocol.DEFAULT_PORT)
        if not 0 < int(port) < 65536:
            raise ValueError("port must be 1..65535")
        self.host, self.port = host, int(port)
        self.timeout = float(timeout)
        self.retries = int(retries)
        self.max_request = int(max_request)
        self._key = _key_from(key, key_file, secret)
        self._lock = threading.RLock()
        self.errors = collections.deque(maxlen=ERRORS_KEPT)
        self._conn = self._connection(self._other)
        self._subscriptions = []

    def _connection(self, other):
        return Connection(self.host, self.port, self.timeout, self.retries, self._key, other)

    @property
    def key_name(self):
        """The name of the key requests are signed with, or None."""
        return self._key.name if self._key else None

    def _other(self, msg, raw):
        """A datagram that answers nothing pending: keep the errors (fire-and-forget updates
        refused, a batch's failures); the rest (late replies) is of no use."""
        if msg.get("op") == "error":
            self.errors.append(Error(msg.get("code", "internal"), msg.get("detail", ""),
                                     msg.get("id")))
        elif msg.get("op") == "ack" and msg.get("failures"):
            # a batch sent without ack whose items failed: one Error per listed item
            for i, code in msg.get("failed", ()):
                self.errors.append(Error(code, "item %d of a batch" % i, msg.get("id")))

    def close(self):
        """Ends the subscriptions made by this client (unsubscribing, one attempt each) and
        closes the socket. Safe to call twice."""
        for sub in list(self._subscriptions):
            sub.close()
        with self._lock:
            self._conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __repr__(self):
        key = ", key=%r" % self.key_name if self._key else ""
        return "orient.Client(%r, %d%s)" % (self.host, self.port, key)

    # ---- Plumbing -------------------------------------------------------------------------

    def _call(self, msg, retry=True):
        with self._lock:
            if self._conn.closed:
                raise Error("closed", "the client is closed", local=True)
            return self._conn.call(msg, retry)

    def _send(self, msg):
        with self._lock:
            if self._conn.closed:
                raise Error("closed", "the client is closed", local=True)
            self._conn.send_only(msg)

    def collect_errors(self, timeout=0.0):
        """The errors the daemon sent for fire-and-forget requests since the last call (oldest
        first), after reading what has arrived; when none is held yet, it waits at most
        timeout seconds for one. Each is an orient.Error whose id is that of the request it
        answers (a batch sent without ack gives one per failed item).

        >>> with orient.Client() as c:
        ...     c.set("doc/orphan", q=(1, 0, 0, 0), parent="doc/no-such-parent")
        ...     [e.code for e in c.collect_errors(timeout=1)]
        ['unknown_name']
        """
        end = time.monotonic() + timeout
        with self._lock:
            while not self.errors and self._conn.receive(end - time.monotonic()):
                pass
            while self._conn.receive(0.0):
                pass
            out = list(self.errors)
            self.errors.clear()
            return out

    # ---- Updates --------------------------------------------------------------------------

    def set(self, name, q=None, p=None, parent=UNCHANGED, seq=None, t=None, mode=None,
            teleport=False, ack=False, *, tau_ms=UNCHANGED, delay_ms=UNCHANGED, axis=None,
            angle=None, rotvec=None, euler=None, order=None, deg=False):
        """Sets the object's target pose, creating the object if it is new.

        q is (w, x, y, z), scalar first (from scipy: orient.from_xyzw(r.as_quat())); or give
        axis and angle, rotvec, or euler and order (scipy's conventions), in radians unless
        deg=True. p is (x, y, z) in metres. Both are in the parent's frame. parent attaches
        the object under another (keeping its world pose), None detaches it, and leaving it
        out keeps the parent. seq is the per-source sequence number (late or repeated updates
        are dropped as stale), t the sender's clock in seconds, mode "snap", "follow" or
        "interp", teleport=True jumps at once.

        tau_ms and delay_ms give the object its own smoothing, kept like its mode until
        changed: tau_ms is follow's time constant (0..3600000 ms), delay_ms interp's delay
        (0..60000 ms, or "auto": the adaptive delay). As with parent, leaving one out keeps
        what the object has, and None goes back to the daemon's (--smoothing-ms,
        --interp-delay-ms). They go with an orientation, p or parent, as mode does.

        Without ack, nothing comes back (errors reach collect_errors()); with ack=True it
        waits for the daemon's ack and raises orient.Error (stale, unknown_name for a missing
        parent, cycle, ...). A retried set with seq whose first ack was lost is answered
        stale: the daemon already holds that seq.

        >>> with orient.Client() as c:
        ...     c.set("doc/arm", q=(1, 0, 0, 0), p=(0, 0, 1), ack=True)
        ...     c.set("doc/hand", p=(0.5, 0, 0), parent="doc/arm", ack=True)
        ...     c.get("doc/hand").world_p
        (0.5, 0.0, 1.0)
        >>> with orient.Client() as c:
        ...     c.set("doc/camera", q=(1, 0, 0, 0), tau_ms=300, delay_ms="auto", ack=True)
        ...     cam = c.get("doc/camera")
        ...     c.set("doc/camera", p=(0, 0, 2), tau_ms=None, ack=True)   # the delay stays
        ...     again = c.get("doc/camera")
        >>> cam.tau_ms, cam.delay_auto, again.tau_ms, again.delay_auto
        (300, True, 100, True)
        """
        m = protocol.update_fields("set", name, parent, seq, t, mode, teleport, tau_ms,
                                   delay_ms)
        has_q = protocol.orientation(m, q, axis, angle, rotvec, euler, order, deg)
        if p is not None:
            m["p"] = protocol.vector(p, 3, "p")
        if not has_q and p is None and parent is UNCHANGED:
            raise protocol._local("missing_field", "set needs an orientation, p or parent")
        self._update(m, ack, retry=True)

    def rotate(self, name, dq=None, dp=None, frame="world", parent=UNCHANGED, seq=None,
               t=None, mode=None, teleport=False, ack=False, *, tau_ms=UNCHANGED,
               delay_ms=UNCHANGED, axis=None, angle=None, rotvec=None, euler=None, order=None,
               deg=False):
        """Composes a delta rotation dq (w, x, y, z), or axis/angle, rotvec or euler/order,
        and a translation dp onto the object's target. frame="world": target = dq * target,
        p += dp (fixed axes of the parent's frame); frame="local": p += rotate(target, dp),
        then target = target * dq (the object's own axes). Other arguments as for set().

        A rotate without seq composes again when repeated, so it is never retried after a
        timeout: with ack=True a lost datagram raises Timeout, and whether it applied is
        unknown. Give seq to make it safe to retry.

        >>> with orient.Client() as c:
        ...     c.set("doc/turret", q=(1, 0, 0, 0), mode="snap", ack=True)
        ...     c.rotate("doc/turret", axis=(0, 0, 1), angle=90, deg=True, teleport=True,
        ...              ack=True)
        ...     c.get("doc/turret").target
        (0.7071067812, 0.0, 0.0, 0.7071067812)
        """
        m = self._rotate_msg(name, dq, dp, frame, parent, seq, t, mode, teleport, axis,
                             angle, rotvec, euler, order, deg, tau_ms, delay_ms)
        self._update(m, ack, retry=seq is not None)

    @staticmethod
    def _rotate_msg(name, dq, dp, frame, parent, seq, t, mode, teleport, axis, angle, rotvec,
                    euler, order, deg, tau_ms=UNCHANGED, delay_ms=UNCHANGED):
        m = protocol.update_fields("rotate", name, parent, seq, t, mode, teleport, tau_ms,
                                   delay_ms)
        has_q = protocol.orientation(m, dq, axis, angle, rotvec, euler, order, deg, "dq")
        if dp is not None:
            m["dp"] = protocol.vector(dp, 3, "dp")
        if frame not in protocol.FRAMES:
            raise protocol._local("bad_value", 'frame is "world" or "local"')
        if frame != "world":
            m["frame"] = frame
        if not has_q and dp is None and parent is UNCHANGED:
            raise protocol._local("missing_field", "rotate needs an orientation, dp or parent")
        return m

    def _update(self, m, ack, retry):
        if ack:
            m["ack"] = True
            self._call(m, retry)
        else:
            self._send(m)

    def delete(self, name):
        """Deletes the object; its children become roots that keep their world poses. Waits
        for the ack; raises orient.Error unknown_name if there is no such object (but not
        when a retry finds the object gone: the first attempt deleted it).

        >>> with orient.Client() as c:
        ...     c.set("doc/tmp", q=(1, 0, 0, 0), ack=True)
        ...     c.delete("doc/tmp")
        ...     c.delete("doc/tmp")
        Traceback (most recent call last):
            ...
        orient.errors.Error: unknown_name: no object of that name
        """
        m = {"op": "delete", "name": protocol.check_name(name)}
        with self._lock:
            if self._conn.closed:
                raise Error("closed", "the client is closed", local=True)
            req = self._conn.start(m)
            self._conn.wait(req)
        if req.error is not None:
            if req.error.code == "unknown_name" and req.attempts > 0:
                return      # an earlier attempt deleted it and its ack was lost
            raise req.error

    def delete_if_exists(self, name):
        """delete(name), True; or False if there was no such object."""
        try:
            self.delete(name)
            return True
        except Error as e:
            if e.code != "unknown_name":
                raise
            return False

    def batch(self, ack=False, max_bytes=None):
        """A Batch: set, rotate and delete calls collected and sent as one datagram when the
        with block ends (or at send()). See Batch.

        >>> with orient.Client() as c:
        ...     with c.batch(ack=True) as b:
        ...         for i in range(3):
        ...             b.set("doc/crowd/%d" % i, p=(i, 0, 0))
        ...         b.delete("doc/nobody")
        ...     b.result
        BatchResult(applied=3, failures=1, failed=[(3, 'unknown_name')], datagrams=1)
        """
        return Batch(self, ack, max_bytes)

    # ---- Queries --------------------------------------------------------------------------

    def get(self, name):
        """The object's Pose: q and p its broadcast local pose (in its parent's frame), parent,
        world_q and world_p, target and target_p, omega and vel (world, rad/s and m/s),
        children, age (s), updates and mode; and the smoothing in effect: tau_ms (follow's
        time constant: its own, else --smoothing-ms), delay_ms (interp's delay now: its own,
        else --interp-delay-ms), delay_auto (whether that delay adapts), and with
        delay_auto, once the daemon has measured them, interval_ms and spread_ms (the
        interval of its samples and the spread of their arrival; None otherwise). Raises
        orient.Error unknown_name.

        >>> with orient.Client() as c:
        ...     c.set("doc/box", q=(0, 0, 0, 1), ack=True)
        ...     box = c.get("doc/box")
        >>> box.name, box.q, box.parent, box.mode
        ('doc/box', (0.0, 0.0, 0.0, 1.0), None, 'follow')
        >>> box.tau_ms, box.delay_ms, box.delay_auto, box.interval_ms
        (100, 100, False, None)
        """
        r = self._call({"op": "get", "name": protocol.check_name(name)}).reply
        delay = r.get("delay")
        return _pose(r, name=r.get("name"), parent=r.get("parent"), omega=r.get("omega"),
                     vel=r.get("vel"), target=r.get("target"), target_p=r.get("target_p"),
                     world_q=r.get("world_q"), world_p=r.get("world_p"),
                     children=r.get("children"), age=r.get("age"),
                     updates=r.get("updates"), mode=r.get("mode"), tau_ms=r.get("tau_ms"),
                     delay_ms=r.get("delay_ms"),
                     delay_auto=None if delay is None else delay == "auto",
                     interval_ms=r.get("interval_ms"), spread_ms=r.get("spread_ms"))

    def lookup(self, frm, to):
        """The pose of `to` in the frame of `frm` (tf2's lookupTransform), from the daemon's
        latest tick: a Pose with name=to, parent=frm and t, the daemon's clock.

        >>> with orient.Client() as c:
        ...     c.set("doc/cam", p=(1, 0, 0), teleport=True, ack=True)
        ...     c.set("doc/ball", p=(3, 0, 0), teleport=True, ack=True)
        ...     c.lookup("doc/cam", "doc/ball").p
        (2.0, 0.0, 0.0)
        """
        m = {"op": "lookup", "from": protocol.check_name(frm, "from"),
             "to": protocol.check_name(to, "to")}
        r = self._call(m).reply
        return _pose(r, name=r.get("to"), parent=r.get("from"), t=r.get("t"))

    def list(self, glob="*"):
        """The names that match glob (a glob, or a list of up to 16), in the daemon's order.
        Follows the pages (after/next) until the daemon says there are no more; if the
        cursor is deleted meanwhile, it starts over once and returns each name once.

        >>> with orient.Client() as c:
        ...     for n in ("doc/list/b", "doc/list/a"):
        ...         c.set(n, q=(1, 0, 0, 0), ack=True)
        ...     sorted(c.list("doc/list/*"))
        ['doc/list/a', 'doc/list/b']
        """
        flt = protocol.filter_field(glob)
        names, seen, after, restarted = [], set(), None, False
        while True:
            m = {"op": "list"}
            if flt is not None:
                m["filter"] = flt
            if after is not None:
                m["after"] = after
            try:
                r = self._call(m).reply
            except Error as e:
                if e.code != "unknown_name" or after is None or restarted:
                    raise
                restarted, after = True, None   # the cursor was deleted: once from the start
                continue
            for n in r.get("names", ()):
                if n not in seen:
                    seen.add(n)
                    names.append(n)
            if not r.get("more"):
                return names
            nxt = r.get("next")
            if nxt is None:     # a daemon older than "next": the page's last name
                nxt = r["names"][-1] if r.get("names") else None
            if nxt is None or nxt == after:
                raise Error("internal", "list: the daemon said more but gave no cursor")
            after = nxt

    def stats(self):
        """The daemon's counters as a dict (PROTOCOL.md "stats"), without op and id. With
        --keys it needs the admin permission.

        >>> with orient.Client() as c:
        ...     s = c.stats()
        >>> s["requests"]["stats"] >= 1, "uptime" in s
        (True, True)
        """
        r = dict(self._call({"op": "stats"}).reply)
        r.pop("op", None)
        r.pop("id", None)
        return r

    def ping(self):
        """The round trip to the daemon in seconds (of the attempt that was answered).

        >>> with orient.Client() as c:
        ...     0 < c.ping() < 1
        True
        """
        return self._call({"op": "ping"}).rtt

    def subscribe(self, *globs, hz=None, velocity=False, space="world", on_change=None):
        """A Subscription to the objects matching globs (all without any), at hz frames per
        second (the tick rate without). velocity=True adds omega and vel; space="local" gives
        local poses with their parents instead of world poses. on_change(name, pose or None)
        is called for every object that changes or goes. See Subscription.

        >>> with orient.Client() as c:
        ...     c.set("doc/sub/a", q=(1, 0, 0, 0), ack=True)
        ...     with c.subscribe("doc/sub/*") as sub:
        ...         sub.wait_until(lambda s: "doc/sub/a" in s.world, timeout=2)
        ...         sub.world["doc/sub/a"].q
        True
        (1.0, 0.0, 0.0, 0.0)
        """
        from .subscription import Subscription
        sub = Subscription(self, globs, hz, velocity, space, on_change)
        self._subscriptions.append(sub)
        return sub

    def tap(self, *globs):
        """A Tap: every update the daemon applies to a name matching globs (all without any),
        as it applies it, like redis-cli MONITOR (admin permission with --keys). See Tap.

        >>> with orient.Client() as c:
        ...     with c.tap("doc/tap/*") as tap:
        ...         c.set("doc/tap/a", q=(0, 1, 0, 0), seq=7, tau_ms=300, ack=True)
        ...         e = tap.poll(timeout=2)
        >>> e.kind, e.name, e.q, e.seq
        ('set', 'doc/tap/a', (0.0, 1.0, 0.0, 0.0), 7)
        >>> e.tau_ms, e.delay_ms          # its own settings; None: the daemon's
        (300.0, None)
        """
        from .tap import Tap
        t = Tap(self, globs)
        self._subscriptions.append(t)
        return t


class BatchResult:
    """What a batch did: applied and failures (items, counted by the daemon; None without
    ack), failed (index in the batch, code) pairs (the daemon may cut the list to fit one
    reply; failures counts them all), datagrams (how many were sent)."""

    __slots__ = ("applied", "failures", "failed", "datagrams")

    def __init__(self, applied=None, failures=None, failed=None, datagrams=0):
        self.applied, self.failures = applied, failures
        self.failed = failed if failed is not None else []
        self.datagrams = datagrams

    def __repr__(self):
        return "BatchResult(applied=%r, failures=%r, failed=%r, datagrams=%r)" % (
            self.applied, self.failures, self.failed, self.datagrams)

    def __eq__(self, other):
        return isinstance(other, BatchResult) and all(
            getattr(self, f) == getattr(other, f) for f in self.__slots__)


class Batch:
    """set, rotate and delete collected and sent together (Client.batch()).

    The items go out in order, as one batch datagram, when the with block ends without an
    exception (an exception sends nothing) or when send() is called. Each item is applied as
    if it came alone: its own seq, t, mode, parent and result. Only when the items would make
    a datagram larger than max_bytes (the client's max_request, 65507 by default: the
    daemon's default --max-request), or more than 4096 items, are they split into several
    batch datagrams, each as large as fits, in order; an item that alone exceeds max_bytes
    raises orient.Error too_large. Across the internet, use max_bytes=1200 so that no
    datagram is fragmented.

    With ack=True, send() waits for each datagram's ack and returns (and keeps in .result) a
    BatchResult whose failed indexes count from the first item of the whole batch. Without
    ack, nothing is waited for (the daemon still reports failures other than stale; see
    Client.collect_errors()). A batch is retried after a timeout only if all its items are
    safe to repeat (no rotate without seq).
    """

    def __init__(self, client, ack=False, max_bytes=None):
        self.client = client
        self.ack = bool(ack)
        self.max_bytes = int(max_bytes if max_bytes is not None else client.max_request)
        self.items = []
        self._retry = True
        self.result = None

    def __len__(self):
        return len(self.items)

    def set(self, name, q=None, p=None, parent=UNCHANGED, seq=None, t=None, mode=None,
            teleport=False, *, tau_ms=UNCHANGED, delay_ms=UNCHANGED, axis=None, angle=None,
            rotvec=None, euler=None, order=None, deg=False):
        """Adds a set (the arguments of Client.set, but ack belongs to the batch)."""
        m = protocol.update_fields("set", name, parent, seq, t, mode, teleport, tau_ms,
                                   delay_ms)
        has_q = protocol.orientation(m, q, axis, angle, rotvec, euler, order, deg)
        if p is not None:
            m["p"] = protocol.vector(p, 3, "p")
        if not has_q and p is None and parent is UNCHANGED:
            raise protocol._local("missing_field", "set needs an orientation, p or parent")
        self.items.append(m)

    def rotate(self, name, dq=None, dp=None, frame="world", parent=UNCHANGED, seq=None,
               t=None, mode=None, teleport=False, *, tau_ms=UNCHANGED, delay_ms=UNCHANGED,
               axis=None, angle=None, rotvec=None, euler=None, order=None, deg=False):
        """Adds a rotate (the arguments of Client.rotate, but ack belongs to the batch)."""
        self.items.append(Client._rotate_msg(name, dq, dp, frame, parent, seq, t, mode,
                                             teleport, axis, angle, rotvec, euler, order,
                                             deg, tau_ms, delay_ms))
        if seq is None:
            self._retry = False

    def delete(self, name):
        """Adds a delete."""
        self.items.append({"op": "delete", "name": protocol.check_name(name)})

    def _chunks(self, conn, items):
        """items split into runs that each fit one datagram, in order."""
        env = {"op": "batch", "items": []}
        if self.ack:
            env["ack"] = True
        room = self.max_bytes - conn.envelope_size(env)
        chunk, used = [], 0
        for m in items:
            size = len(protocol.dumps(m))
            if size > room:
                raise protocol._local("too_large", "a batch item of %d bytes does not fit a "
                                      "%d-byte request" % (size, self.max_bytes))
            extra = size + (1 if chunk else 0)      # the comma before it
            if chunk and (used + extra > room or len(chunk) == protocol.BATCH_MAX):
                yield chunk
                chunk, used, extra = [], 0, size
            chunk.append(m)
            used += extra
        if chunk:
            yield chunk

    def send(self):
        """Sends the items collected so far (nothing if there are none) and empties the batch.
        Returns the BatchResult (also kept in .result)."""
        c = self.client
        with c._lock:
            if c._conn.closed:
                raise Error("closed", "the client is closed", local=True)
            # too_large raises here, before anything is sent; the items are kept then.
            chunks = list(self._chunks(c._conn, self.items))
            retry = self._retry
            self.items, self._retry = [], True
            res = BatchResult(0 if self.ack else None, 0 if self.ack else None, [], 0)
            self.result = res
            base = 0
            for chunk in chunks:
                m = {"op": "batch", "items": chunk}
                res.datagrams += 1
                if self.ack:
                    m["ack"] = True
                    r = c._conn.call(m, retry).reply
                    res.applied += r.get("applied", 0)
                    res.failures += r.get("failures", 0)
                    res.failed.extend((base + i, code) for i, code in r.get("failed", ()))
                else:
                    c._conn.send_only(m)
                base += len(chunk)
        return res

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.send()
        else:
            self.items = []
        return False
