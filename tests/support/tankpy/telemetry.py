"""tankd's telemetry, NDJSON: one JSON object per line (docs/protocols.md), from a file or a socket."""
import json
import socket
import threading
import time


def parse_ndjson(text, strict=True):
    """The objects of NDJSON text (blank lines skipped); strict=False also skips lines that are not JSON."""
    out = []
    for line in (text or "").splitlines():
        if not line.strip():
            continue
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            if strict:
                raise
    return out


def read_ndjson(path, strict=True):
    with open(path, encoding="utf-8") as f:
        return parse_ndjson(f.read(), strict)


def lines(sock, stopping=lambda: False):
    """The objects a connected stream socket sends, until it closes or stopping() is true (asked whenever a recv
    times out, on a socket with a timeout)."""
    buf = b""
    while not stopping():
        try:
            chunk = sock.recv(1 << 16)
        except socket.timeout:
            continue
        if not chunk:
            return
        buf += chunk
        *whole, buf = buf.split(b"\n")
        for w in whole:
            if w:
                yield json.loads(w)


class Recorder(threading.Thread):
    """Reads tankd's telemetry socket like any client, reconnecting while tankd is away; keeps every line."""

    def __init__(self, path):
        super().__init__(daemon=True)
        self.path = str(path)
        self.lines = []
        self.lock = threading.Lock()
        self.stopping = False

    def run(self):
        while not self.stopping:
            try:
                with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
                    s.connect(self.path)
                    s.settimeout(0.5)
                    for line in lines(s, lambda: self.stopping):
                        with self.lock:
                            self.lines.append(line)
            except OSError:
                time.sleep(0.2)

    def by_wall(self):
        """{wall clock of the sample (rounded to 1 us): line}"""
        with self.lock:
            return {round(l["wall_s"], 6): l for l in self.lines if l.get("wall_s") is not None}

    def latest(self):
        with self.lock:
            return self.lines[-1] if self.lines else None

    def close(self):
        self.stopping = True
        self.join(timeout=3)
