"""orient.stream: what a Subscription and a Tap share, a stream of items from the daemon on
its own socket: iteration (each next item, blocking), a bounded read (_items: count or
duration), and the end (close: one unsubscribe, no answer is no error; a context manager).

It also reads: poll(timeout) runs the connection (timeouts, renewal through the subclass's
_maintain(now), receiving) until an item is ready in _ready. A subclass sets _conn (its
connection), _client (the Client that made it, whose _subscriptions list holds it), _renewal
(a pending renewal request or None), _renew_at, _ready (a deque of items), _error (an Error to
raise once, or None) and closed, and provides _maintain(now) (which settles a finished renewal
with _settle_renewal) and _granted(request) (a subscription answered); it may override _before_reading() (before
items are handed out), _wake_times(now) (more times to wake at) and _received() (a datagram
came).
"""
import time

__all__ = ["Stream"]

# poll() past its timeout still reads what is queued (poll(0) drains), up to this many.
LATE_READS_MAX = 256
# After a renewal was refused with an error, try again this much later.
RENEW_AFTER_ERROR_S = 1.0


class Stream:
    def poll(self, timeout=None):
        """The next item, waiting at most timeout seconds (None: until one comes); None when the
        timeout passes or the stream is closed. Raises orient.Error once for a renewal the
        daemon refused."""
        end = None if timeout is None else time.monotonic() + timeout
        late_reads = 0
        while True:
            if self.closed:     # items that came while it was closing are not handed out
                return None
            self._before_reading()
            if self._ready:
                return self._ready.popleft()
            if self._error is not None:
                e, self._error = self._error, None
                raise e
            now = time.monotonic()
            self._conn.expire(now)
            self._maintain(now)
            if self._ready or self._error is not None:
                continue
            wake = [now + 1.0] + self._wake_times(now)
            if end is not None:
                wake.append(end)
            d = self._conn.next_deadline()
            if d is not None:
                wake.append(d)
            if self._conn.receive(max(0.0, min(wake) - now)):
                self._received()
            elif end is not None and time.monotonic() >= end:
                return None     # nothing more queued, and the time is up
            if end is not None and time.monotonic() >= end:
                late_reads += 1     # past the time: read what is queued, but not for ever
                if late_reads > LATE_READS_MAX:
                    return None

    def _settle_renewal(self, now):
        """Takes a renewal that has finished: its answer to _granted, or its error for poll to
        raise once, the next try RENEW_AFTER_ERROR_S later. True when none is in flight and none
        just finished, so the caller may start the next."""
        r = self._renewal
        if r is None:
            return True
        if r.done:
            self._renewal = None
            if r.error is not None:
                self._error = r.error
                self._renew_at = now + RENEW_AFTER_ERROR_S
            else:
                self._granted(r)
        return False

    def _before_reading(self):
        pass

    def _wake_times(self, now):
        return []

    def _received(self):
        pass

    def __iter__(self):
        return self

    def __next__(self):
        while not self.closed:
            item = self.poll(None)
            if item is not None:
                return item
        raise StopIteration

    def _items(self, count, duration):
        """Yields items until count have come, duration seconds have passed, or the stream is
        closed."""
        end = None if duration is None else time.monotonic() + duration
        n = 0
        while not self.closed and (count is None or n < count):
            left = None if end is None else end - time.monotonic()
            if left is not None and left <= 0:
                return
            item = self.poll(left)
            if item is not None:
                n += 1
                yield item

    def close(self):
        """Unsubscribes (one attempt; no answer is no error) and closes the socket. Safe to
        call twice."""
        if self.closed:
            return
        self.closed = True
        try:
            if self._renewal is not None:
                self._conn.cancel(self._renewal)
            self._conn.wait(self._conn.start({"op": "unsubscribe"}, retry=False))
        except OSError:
            pass
        finally:
            self._conn.close()
            try:
                self._client._subscriptions.remove(self)
            except ValueError:
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
