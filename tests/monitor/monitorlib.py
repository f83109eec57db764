"""Helpers of the tank-monitor tests (tests/monitor/): tankd and tank-monitor as
child processes on loopback, a telemetry recorder, bounded waits.

Standard library only (the dashboard test adds selenium); run with Debian's
/usr/bin/python3. Every wait has a deadline, every child is killed at exit.
"""

import atexit
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

SOURCE_DIR = Path(__file__).resolve().parents[2]
_children = []
_workdirs = []


def _kill_children():
    for p in _children:
        if p.poll() is None:
            p.kill()
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass


atexit.register(_kill_children)


class Failed(Exception):
    pass


def check(cond, msg):
    if not cond:
        raise Failed(msg)


def log(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def wait_until(fn, timeout_s, what, interval_s=0.1):
    """fn() until it returns something true; its value, or Failed after timeout_s."""
    until = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < until:
        try:
            last = fn()
        except (OSError, ValueError, KeyError, urllib.error.URLError) as e:
            last = e
        if last and not isinstance(last, Exception):
            return last
        time.sleep(interval_s)
    raise Failed(f"timeout ({timeout_s} s) waiting for {what}; last: {last!r}")


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def workdir(prefix):
    """A fresh folder for logs, sockets and Prometheus' storage: removed when the test passes, kept when it fails."""
    d = Path(tempfile.mkdtemp(prefix=prefix, dir=os.environ.get("TMPDIR", "/var/tmp")))
    _workdirs.append(d)
    return d


def write_config(path, patch):
    """config/tankd.json with `patch` merged in (one level per section)."""
    cfg = json.loads((SOURCE_DIR / "config" / "tankd.json").read_text())
    for section, values in patch.items():
        if isinstance(values, dict):
            cfg.setdefault(section, {}).update(values)
        else:
            cfg[section] = values
    path.write_text(json.dumps(cfg, indent=2) + "\n")
    return path


def _env():
    env = dict(os.environ)
    for k in ("NOTIFY_SOCKET", "WATCHDOG_USEC", "WATCHDOG_PID", "INVOCATION_ID"):
        env.pop(k, None)
    return env


def spawn(args, log_path):
    f = open(log_path, "ab")
    p = subprocess.Popen([str(a) for a in args], stdout=f, stderr=subprocess.STDOUT, env=_env())
    f.close()
    _children.append(p)
    return p


def stop(p, timeout_s=10):
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
        try:
            return p.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)
            raise Failed(f"{p.args[0]} did not stop within {timeout_s} s of SIGTERM")
    return p.returncode


class Tankd:
    """tankd on the sim driver with its sockets in run_dir."""

    def __init__(self, binary, config, run_dir):
        self.binary, self.config, self.run_dir = binary, config, run_dir
        run_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = run_dir / "tankd.log"
        self.proc = None

    def start(self):
        self.proc = spawn([self.binary, "--config", self.config, "--runtime-dir", self.run_dir], self.log_path)
        wait_until(lambda: self.telemetry_socket.exists() and self.control_socket.exists(), 15,
                   f"tankd's sockets in {self.run_dir} (log {self.log_path})")
        return self

    def stop(self):
        rc = stop(self.proc)
        check(rc == 0, f"tankd exited {rc}; log:\n{self.log_path.read_text()[-3000:]}")

    @property
    def telemetry_socket(self):
        return self.run_dir / "telemetry.sock"

    @property
    def control_socket(self):
        return self.run_dir / "control.sock"

    def command(self, request, timeout_s=5.0):
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
            s.settimeout(timeout_s)
            s.connect(str(self.control_socket))
            s.sendall((json.dumps(request) + "\n").encode())
            buf = b""
            while not buf.endswith(b"\n"):
                chunk = s.recv(65536)
                if not chunk:
                    break
                buf += chunk
        reply = json.loads(buf)
        check(reply.get("ok"), f"tankd refused {request}: {reply}")
        return reply


class Monitor:
    """tank-monitor on 127.0.0.1 with a port the kernel chose (no race for a free one)."""

    def __init__(self, binary, config, run_dir, log_path, extra=()):
        self.binary, self.config, self.run_dir, self.log_path = binary, config, run_dir, log_path
        self.extra = list(extra)
        self.proc = None
        self.port = None

    def start(self, listen="127.0.0.1:0"):
        self.log_path.write_text("")
        self.proc = spawn([self.binary, "--config", self.config, "--runtime-dir", self.run_dir, "--listen", listen,
                           *self.extra], self.log_path)

        def serving():
            m = re.search(r"serving http://127\.0\.0\.1:(\d+)/", self.log_path.read_text())
            check(self.proc.poll() is None, f"tank-monitor exited {self.proc.returncode}:\n{self.log_path.read_text()}")
            return m and int(m.group(1))

        self.port = wait_until(serving, 15, "tank-monitor's 'serving' line")
        return self

    def stop(self):
        rc = stop(self.proc)
        check(rc == 0, f"tank-monitor exited {rc}; log:\n{self.log_path.read_text()[-3000:]}")

    @property
    def url(self):
        return f"http://127.0.0.1:{self.port}"

    def get(self, path, timeout_s=5.0):
        with urllib.request.urlopen(self.url + path, timeout=timeout_s) as r:
            return r.status, r.read().decode()

    def metrics(self):
        return parse_exposition(self.get("/metrics")[1])


def parse_exposition(text):
    """{'name{labels}': value} of a Prometheus text exposition (our own format: no timestamps)."""
    out = {}
    for line in text.splitlines():
        if not line or line.startswith("#"):
            continue
        key, value = line.rsplit(" ", 1)
        out[key] = float(value)
    return out


class TelemetryRecorder(threading.Thread):
    """Reads tankd's telemetry socket like any client; keeps (wall, line) of every line."""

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
                    buf = b""
                    while not self.stopping:
                        try:
                            chunk = s.recv(1 << 16)
                        except socket.timeout:
                            continue
                        if not chunk:
                            break
                        buf += chunk
                        *whole, buf = buf.split(b"\n")
                        with self.lock:
                            for w in whole:
                                if w:
                                    self.lines.append(json.loads(w))
            except OSError:
                time.sleep(0.2)

    def by_wall(self):
        with self.lock:
            return {round(l["wall_s"], 6): l for l in self.lines if l.get("wall_s") is not None}

    def latest(self):
        with self.lock:
            return self.lines[-1] if self.lines else None

    def close(self):
        self.stopping = True
        self.join(timeout=3)


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return None


def main(test):
    """Runs test(); prints PASS or the failure; exit 0/1."""
    name = Path(sys.argv[0]).stem
    try:
        test()
    except Failed as e:
        print(f"{name}: FAIL: {e} (logs kept in {', '.join(map(str, _workdirs))})", file=sys.stderr)
        sys.exit(1)
    _kill_children()
    for d in _workdirs:
        shutil.rmtree(d, ignore_errors=True)
    print(f"{name}: PASS")
