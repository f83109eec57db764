"""tank-monitor as a child process on loopback, its /metrics and its /events stream."""
import re
import socket
import threading
import time
import urllib.request
from pathlib import Path

from . import process
from .errors import Failed
from .wait import wait_until


class Monitor:
    """tank-monitor --config CONFIG --runtime-dir RUN_DIR --listen 127.0.0.1:0 [EXTRA]: the kernel chooses the
    port (no race for a free one), read from its 'serving' line."""

    def __init__(self, binary, config, run_dir, log_path, extra=()):
        self.binary, self.config, self.run_dir, self.log_path = binary, config, run_dir, Path(log_path)
        self.extra = list(extra)
        self.proc = None
        self.port = None

    def start(self, listen="127.0.0.1:0", timeout_s=15.0):
        self.log_path.write_text("")
        self.proc = process.spawn([self.binary, "--config", self.config, "--runtime-dir", self.run_dir,
                                   "--listen", listen, *self.extra], self.log_path)

        def serving():
            if self.proc.poll() is not None:
                raise Failed(f"tank-monitor exited {self.proc.returncode}:\n{process.log_tail(self.log_path)}")
            m = re.search(r"serving http://127\.0\.0\.1:(\d+)/", self.log_path.read_text())
            return m and int(m.group(1))

        self.port = wait_until(serving, timeout_s, "tank-monitor's 'serving' line")
        return self

    @property
    def pid(self):
        return self.proc.pid

    def stop(self, timeout_s=10.0):
        rc = process.stop(self.proc, timeout_s)
        if rc != 0:
            raise Failed(f"tank-monitor exited {rc}; log:\n{process.log_tail(self.log_path)}")

    @property
    def url(self):
        return f"http://127.0.0.1:{self.port}"

    def get(self, path, timeout_s=5.0):
        with urllib.request.urlopen(self.url + path, timeout=timeout_s) as r:
            return r.status, r.read().decode()

    def metrics(self):
        return parse_exposition(self.get("/metrics")[1])


def parse_exposition(text, strict=True):
    """{'name{labels}': value} of a Prometheus text exposition (tank-monitor's: no timestamps); strict=False
    skips the lines that are not a sample instead of raising ValueError."""
    out = {}
    for line in (text or "").splitlines():
        if not line or line.startswith("#"):
            continue
        try:
            key, value = line.rsplit(" ", 1)
            out[key] = float(value)
        except ValueError:
            if strict:
                raise
    return out


class EventReader(threading.Thread):
    """A well-behaved GET /events client: reads everything until stopping (or `until`, a time.monotonic()
    deadline), counting the sample events; status is the response's status line."""

    EVENT = b"\nevent: sample"

    def __init__(self, port, until=None):
        super().__init__(daemon=True)
        self.port, self.until = port, until
        self.events = self.bytes = 0
        self.status = None
        self.stopping = self.closed = False

    def _go_on(self):
        return not self.stopping and (self.until is None or time.monotonic() < self.until)

    def run(self):
        try:
            with socket.create_connection(("127.0.0.1", self.port), timeout=5) as s:
                s.sendall(b"GET /events HTTP/1.1\r\nHost: tankpy\r\n\r\n")
                s.settimeout(1)
                head = tail = b""
                while self._go_on():
                    try:
                        chunk = s.recv(65536)
                    except socket.timeout:
                        continue
                    if not chunk:
                        self.closed = True
                        return
                    self.bytes += len(chunk)
                    if self.status is None:
                        head += chunk
                        if b"\r\n" in head:
                            self.status = head.split(b"\r\n", 1)[0].decode(errors="replace")
                    # An event split across two reads is counted once, in the read that completes it.
                    data = tail + chunk
                    self.events += data.count(self.EVENT)
                    tail = data[-(len(self.EVENT) - 1):]
        except OSError as e:
            self.status = self.status or f"error: {e}"
