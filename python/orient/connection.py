"""orient.connection: one UDP socket to orientd, requests matched to replies, and the cookie
handshake done for the caller. Internal: Client and Subscription each own one.

The socket is connected to the daemon's address, so only its datagrams arrive and an ICMP
"port unreachable" shows up as ConnectionRefusedError. Every request gets a numeric id, and
its reply is the datagram with that id (or an id-less error: the daemon drops the id only from
replies it cannot otherwise fit, such as rate_limited). For a request, in order:

- challenge: the request was not carried out; keep the cookie and send it again (at most
  MAX_CHALLENGES times: a second one means the cookie window turned over in between);
- bad_cookie while a cookie was sent (it expired, or the daemon restarted and its cookie key
  changed): forget the cookie and send again without it, once;
- no answer within the timeout: send again, up to `retries` times, for requests that are safe
  to repeat (every request but a rotate without seq, PROTOCOL.md "Transport"); then Timeout.

Without a cookie, a request that may be challenged is padded to PAD_MIN bytes so that the
challenge fits the amplification budget. With a key, every request is signed (a fresh ctr each
time it is sent, so a resend is never `replayed`) and needs a cookie; a fire-and-forget update
gets one first (fetch_cookie), since a challenge to it would go unread.

Datagrams that answer no pending request (state frames, late replies, errors to fire-and-forget
updates) go to the `other` callback. Not thread-safe: Client serializes its calls.
"""
import json
import select
import socket
import time

from . import protocol
from .errors import Error, Timeout

# Challenges answered per request before giving up (client/conn.h CONN_MAX_CHALLENGES).
MAX_CHALLENGES = 2
# A cookie is valid for 15 to 30 s after it was issued. A signed fire-and-forget update (it
# needs one) gets a new one first once the one held is this old, so it is not dropped as
# bad_cookie unseen (client/conn.h CONN_COOKIE_RENEW_S).
COOKIE_RENEW_S = 10.0
# After "connection refused" (nothing listens on the port), the attempt ends this soon instead
# of at its timeout: the next attempt may find a daemon that has just started.
REFUSED_WAIT_S = 0.25
# The largest datagram UDP can carry.
DATAGRAM_MAX = 65536
# Receive buffer asked of the kernel, so a burst of frame parts is not dropped (4 MiB, as
# orientctl asks).
RCVBUF_BYTES = 4 << 20


def resolve(host, port):
    """(family, sockaddr) of host:port, the first IPv4 address else the first IPv6 one (a name
    like localhost reaches orientd's default bind address, 127.0.0.1), as orientctl does."""
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    infos = socket.getaddrinfo(host, port, socket.AF_UNSPEC, socket.SOCK_DGRAM)
    for family in (socket.AF_INET, socket.AF_INET6):
        for info in infos:
            if info[0] == family:
                return family, info[4]
    raise OSError("no IPv4 or IPv6 address for %r" % (host,))


class Request:
    """One request in flight (see the module docstring); done once reply or error is set."""

    __slots__ = ("msg", "id", "retry", "attempts", "challenges", "cookie_retried",
                 "sent_cookie", "want_challenge", "deadline", "sent_at", "reply", "error",
                 "done", "refused", "rtt", "retries")

    def __init__(self, msg, rid, retry, retries, want_challenge=False):
        self.msg = msg
        self.id = rid
        self.retry = retry
        self.retries = retries          # resends after a timeout allowed; None: no limit
        self.attempts = 0               # sends counted against retries (challenges are not)
        self.challenges = 0
        self.cookie_retried = False
        self.sent_cookie = False
        self.want_challenge = want_challenge
        self.deadline = self.sent_at = 0.0
        self.reply = self.error = None
        self.done = False
        self.refused = False
        self.rtt = None


class Connection:
    """A connected UDP socket to orientd with the cookie it proved its address with."""

    def __init__(self, host, port, timeout=1.0, retries=2, key=None, other=None):
        self.host, self.port = host, port
        self.timeout = float(timeout)
        self.retries = retries
        self.key = key
        self.other = other or (lambda msg, raw: None)
        self.family, self.addr = resolve(host, port)
        self.sock = socket.socket(self.family, socket.SOCK_DGRAM)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
        except OSError:
            pass            # a hint: a smaller buffer only drops more of a burst
        self.sock.connect(self.addr)
        self.sock.setblocking(False)
        self.cookie = None
        self.cookie_at = 0.0
        self.cookies_taken = 0      # challenges whose cookie was kept (for Subscription)
        self.pending = {}
        self._next_id = 1
        self.closed = False
        self.sent_datagrams = 0
        self.sent_bytes = 0

    def where(self):
        host = "[%s]" % self.host if ":" in self.host else self.host
        return "%s:%d" % (host, self.port)

    def close(self):
        if not self.closed:
            self.closed = True
            self.sock.close()

    # ---- Encoding and sending -------------------------------------------------------------

    def fresh_cookie(self):
        """The cookie if it is young enough for a fire-and-forget update, else None."""
        if self.cookie and time.monotonic() - self.cookie_at < COOKIE_RENEW_S:
            return self.cookie
        return None

    def encode(self, msg, cookie):
        """The bytes of msg with cookie (or none), padded or signed as it needs."""
        m = dict(msg)
        if cookie:
            m["cookie"] = cookie
        if self.key is not None:
            return self.key.sign(m)
        data = protocol.dumps(m)
        if not cookie and msg.get("op") in protocol.CHALLENGED_OPS:
            data = protocol.pad(data)
        return data

    def envelope_size(self, msg):
        """An upper bound of the bytes msg takes when sent: the longest cookie, id and ctr."""
        m = dict(msg, id=999999999999)
        m["cookie"] = "f" * protocol.COOKIE_HEX_MAX
        if self.key is not None:
            return len(self.key.sign(m, ctr=protocol.CTR_MAX))
        return len(protocol.dumps(m))

    def send_bytes(self, data):
        """Sends one datagram. False if the system refused it (nothing listens on the port);
        a pending ICMP error is reported by the next call on the socket, so one refusal is
        retried at once."""
        for _ in range(2):
            try:
                self.sock.send(data)
                self.sent_datagrams += 1
                self.sent_bytes += len(data)
                return True
            except ConnectionRefusedError:
                continue
            except BlockingIOError:
                return False    # the send buffer is full: as good as lost on the way
        return False

    def send_only(self, msg):
        """Sends msg without waiting for a reply (fire-and-forget updates). Without a key it
        carries no cookie: one that expired, or that a restarted daemon no longer knows,
        would make the daemon drop the update with bad_cookie, unseen. With a key it needs a
        cookie, fetched first unless the one held is fresh."""
        cookie = None
        if self.key is not None:
            if self.fresh_cookie() is None:
                self.fetch_cookie()
            cookie = self.cookie
        msg = dict(msg, id=self._take_id())
        return self.send_bytes(self.encode(msg, cookie))

    def _take_id(self):
        rid = self._next_id
        self._next_id += 1
        return rid

    # ---- Requests -------------------------------------------------------------------------

    def start(self, msg, retry=True, retries=-1, want_challenge=False):
        """Sends msg as a new request; returns its Request. retries=-1: the connection's
        setting; None: resend for as long as the request is pending."""
        req = Request(dict(msg), self._take_id(), retry,
                      self.retries if retries == -1 else retries, want_challenge)
        req.msg["id"] = req.id
        self.pending[req.id] = req
        self._send(req)
        return req

    def _send(self, req):
        cookie = None if req.want_challenge else self.cookie
        req.sent_cookie = cookie is not None
        now = time.monotonic()
        req.sent_at = now
        req.deadline = now + self.timeout
        if not self.send_bytes(self.encode(req.msg, cookie)):
            req.refused = True
            req.deadline = min(req.deadline, now + REFUSED_WAIT_S)

    def _finish(self, req, reply=None, error=None):
        req.reply, req.error, req.done = reply, error, True
        req.rtt = time.monotonic() - req.sent_at
        self.pending.pop(req.id, None)

    def cancel(self, req):
        self.pending.pop(req.id, None)

    def take_cookie(self, cookie):
        if isinstance(cookie, str) and 1 <= len(cookie) <= protocol.COOKIE_HEX_MAX:
            self.cookie = cookie
            self.cookie_at = time.monotonic()
            self.cookies_taken += 1

    def forget_cookie(self):
        self.cookie = None

    def dispatch(self, msg, raw):
        """Handles one received datagram: a reply to a pending request is consumed (True);
        anything else goes to the `other` callback (False)."""
        op = msg.get("op")
        if op == "challenge":
            self.take_cookie(msg.get("cookie"))   # a late one too: it is the freshest
        req = None
        if op != "state":
            if "id" in msg:
                rid = msg["id"]
                req = self.pending.get(rid) if isinstance(rid, int) else None
            elif op == "error" and len(self.pending) == 1:
                req = next(iter(self.pending.values()))   # e.g. rate_limited, sent without id
        if req is None:
            if op == "error" and msg.get("code") == "bad_cookie":
                self.forget_cookie()    # a fire-and-forget update bounced: get a new one
            self.other(msg, raw)
            return False
        if op == "challenge":
            if req.want_challenge:
                self._finish(req, msg)
            elif req.challenges < MAX_CHALLENGES and self.cookie:
                req.challenges += 1
                self._send(req)
            else:
                self._finish(req, error=Error("bad_cookie", "challenged again and again",
                                              req.id))
            return True
        if op == "error":
            code = msg.get("code")
            if code == "bad_cookie" and req.sent_cookie and not req.cookie_retried:
                req.cookie_retried = True   # expired, or the daemon restarted: a new one
                self.forget_cookie()
                self._send(req)
                return True
            self._finish(req, error=Error(code if isinstance(code, str) else "internal",
                                          msg.get("detail", ""), req.id))
            return True
        self._finish(req, msg)
        return True

    def expire(self, now):
        """Resends or fails the pending requests whose attempt timed out."""
        for req in list(self.pending.values()):
            if now < req.deadline:
                continue
            if req.retry and (req.retries is None or req.attempts < req.retries):
                req.attempts += 1
                self._send(req)
            else:
                why = " (connection refused: is orientd running?)" if req.refused else ""
                self._finish(req, error=Timeout(
                    "no answer to %s from %s after %d attempt%s of %.3g s%s"
                    % (req.msg.get("op"), self.where(), req.attempts + 1,
                       "" if req.attempts == 0 else "s", self.timeout, why), req.id))

    def next_deadline(self):
        return min((r.deadline for r in self.pending.values()), default=None)

    def receive(self, timeout):
        """Waits at most timeout seconds for one datagram and dispatches it. Returns True if
        one arrived (whatever it was), False otherwise."""
        if self.closed:
            return False
        try:
            r, _, _ = select.select([self.sock], [], [], max(0.0, timeout))
        except ValueError:      # closed meanwhile
            return False
        if not r:
            return False
        try:
            raw = self.sock.recv(DATAGRAM_MAX)
        except BlockingIOError:
            return False
        except ConnectionRefusedError:
            now = time.monotonic()
            for req in self.pending.values():
                req.refused = True
                req.deadline = min(req.deadline, now + REFUSED_WAIT_S)
            return False
        try:
            msg = json.loads(raw)
        except ValueError:
            return True     # not JSON: nothing the daemon sends
        if isinstance(msg, dict):
            self.dispatch(msg, raw)
        return True

    def wait(self, req):
        """Runs the connection until req is done."""
        while not req.done:
            now = time.monotonic()
            self.expire(now)
            if req.done:
                break
            deadline = self.next_deadline()
            self.receive(deadline - now if deadline is not None else self.timeout)

    def call(self, msg, retry=True):
        """Sends msg and waits for its reply (a dict); raises Error or Timeout."""
        req = self.start(msg, retry)
        self.wait(req)
        if req.error is not None:
            raise req.error
        return req

    def fetch_cookie(self):
        """Gets a fresh cookie: a padded subscribe without one is always challenged and
        subscribes nothing. Raises Timeout."""
        req = self.start({"op": "subscribe"}, retry=True, want_challenge=True)
        self.wait(req)
        if req.error is not None:
            raise req.error
        if req.reply.get("op") != "challenge":
            raise Error("internal", "a subscribe without a cookie was not challenged", req.id)
