"""orient.stream: what a Subscription and a Tap share, a stream of items from the daemon on
its own socket: iteration (each next item, blocking), a bounded read (_items: count or
duration), and the end (close: one unsubscribe, no answer is no error; a context manager).

A subclass provides poll(timeout) -> the next item or None, and sets _conn (its connection),
_client (the Client that made it, whose _subscriptions list holds it), _renewal (a pending
renewal request or None) and closed.
"""
import time

__all__ = ["Stream"]


class Stream:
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
