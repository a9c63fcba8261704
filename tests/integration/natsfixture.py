"""tests/integration/natsfixture.py: nats-server for the federation's tests and bench, started
on loopback ports of its own, with JetStream in a temporary directory, and a tiny NATS client.

Python 3 standard library only. Every wait has a deadline.

NatsServer(name="n1", cluster=None)
    Starts `nats-server -a 127.0.0.1 -p PORT -js -sd DIR` (PORT chosen free) and waits for
    "Server is ready". cluster: (cluster name, own route port, [peer route ports]) to join a
    cluster. Attributes: port, url ('nats://127.0.0.1:PORT'), store (the JetStream directory).
    .stop() SIGTERM and wait; .kill() SIGKILL; .start() again on the same ports and store;
    .close() stops and removes the store. Context manager.
cluster(n=3) -> [NatsServer]: n nodes routed to each other, JetStream clustered.
free_port() -> a TCP port free on 127.0.0.1 now.
NatsClient(url)
    A core NATS client: .pub(subject, bytes), .sub(subject) -> sid, .next(timeout) ->
    (subject, bytes) or None, .flush(timeout) (PING/PONG), .close().
"""
import re
import shutil
import signal
import socket
import subprocess
import tempfile
import time

NATS_SERVER = shutil.which("nats-server") or "/usr/sbin/nats-server"


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class NatsServer:
    def __init__(self, name="n1", cluster=None):
        self.name = name
        self.port = free_port()
        self.url = "nats://127.0.0.1:%d" % self.port
        self.store = tempfile.mkdtemp(prefix="orient-nats-")
        self.cluster = cluster
        self.proc = None
        self._log = None
        self.start()

    def _args(self):
        a = [NATS_SERVER, "-a", "127.0.0.1", "-p", str(self.port), "-js", "-sd", self.store,
             "--server_name", self.name]
        if self.cluster is not None:
            cname, own, peers = self.cluster
            a += ["--cluster_name", cname, "--cluster", "nats://127.0.0.1:%d" % own,
                  "--routes", ",".join("nats://127.0.0.1:%d" % p for p in peers)]
        return a

    def start(self, timeout=10.0):
        self._log = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(self._args(), stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL)
        deadline = time.monotonic() + timeout
        while "Server is ready" not in self.log_text():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise AssertionError("nats-server did not start: %s" % self.log_text()[-2000:])
            time.sleep(0.01)

    def log_text(self):
        self._log.seek(0)
        return self._log.read().decode(errors="replace")

    def wait_log(self, pattern, timeout=15.0):
        """Waits until the log matches pattern (a regular expression)."""
        deadline = time.monotonic() + timeout
        while not re.search(pattern, self.log_text()):
            if time.monotonic() > deadline:
                raise AssertionError("nats-server log never matched %r: %s"
                                     % (pattern, self.log_text()[-2000:]))
            time.sleep(0.02)

    def _end(self, sig):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(sig)
            self.proc.wait(15)
        self.proc = None

    def stop(self):
        self._end(signal.SIGTERM)

    def kill(self):
        self._end(signal.SIGKILL)

    def close(self):
        self.kill()
        shutil.rmtree(self.store, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def cluster(n=3):
    routes = [free_port() for _ in range(n)]
    nodes = [NatsServer("n%d" % (i + 1),
                        ("orient-test", routes[i], [p for j, p in enumerate(routes) if j != i]))
             for i in range(n)]
    for node in nodes:  # JetStream's metadata group has a leader: buckets can be made
        node.wait_log(r"JetStream cluster new metadata leader|Self is new JetStream cluster "
                      r"metadata leader|JetStream cluster new metadata leader", 30)
    return nodes


class NatsClient:
    """Just enough of the NATS protocol (https://docs.nats.io/reference/reference-protocols)."""

    def __init__(self, url, timeout=5.0):
        host, port = url.split("//", 1)[1].rsplit(":", 1)
        self.sock = socket.create_connection((host, int(port)), timeout)
        self.buf = b""
        info = self._line(timeout)
        assert info.startswith(b"INFO "), info
        self.sock.sendall(b'CONNECT {"verbose":false,"pedantic":false,"echo":true}\r\n')
        self.sid = 0

    def _fill(self, timeout):
        self.sock.settimeout(timeout)
        try:
            chunk = self.sock.recv(1 << 16)
        except socket.timeout:
            return False
        if not chunk:
            raise ConnectionError("NATS closed the connection")
        self.buf += chunk
        return True

    def _line(self, timeout):
        deadline = time.monotonic() + timeout
        while b"\r\n" not in self.buf:
            if not self._fill(max(0.001, deadline - time.monotonic())) and \
                    time.monotonic() > deadline:
                return None
        line, self.buf = self.buf.split(b"\r\n", 1)
        return line

    def pub(self, subject, data):
        self.sock.sendall(b"PUB %s %d\r\n%s\r\n" % (subject.encode(), len(data), data))

    def sub(self, subject):
        self.sid += 1
        self.sock.sendall(b"SUB %s %d\r\n" % (subject.encode(), self.sid))
        return self.sid

    def next(self, timeout=1.0):
        """The next message (subject, data), answering PINGs; None at the deadline."""
        deadline = time.monotonic() + timeout
        while True:
            line = self._line(max(0.0, deadline - time.monotonic()))
            if line is None:
                return None
            if line == b"PING":
                self.sock.sendall(b"PONG\r\n")
            elif line.startswith(b"MSG "):
                parts = line.split()
                size = int(parts[-1])
                while len(self.buf) < size + 2:
                    if not self._fill(max(0.001, deadline - time.monotonic())) and \
                            time.monotonic() > deadline:
                        return None
                data, self.buf = self.buf[:size], self.buf[size + 2:]
                return parts[1].decode(), data
            elif line.startswith(b"-ERR"):
                raise ConnectionError(line.decode())

    def flush(self, timeout=5.0):
        self.sock.sendall(b"PING\r\n")
        deadline = time.monotonic() + timeout
        while True:
            line = self._line(max(0.0, deadline - time.monotonic()))
            if line is None:
                raise AssertionError("no PONG from NATS")
            if line == b"PONG":
                return

    def close(self):
        self.sock.close()
