"""A test script's frame: timestamped log lines, checks that raise Failed, work directories removed when the
test passes and kept when it fails, and PASS or FAIL with exit 0 or 1."""
import shutil
import socket
import sys
import time
from pathlib import Path

from . import process
from .errors import Failed
from .paths import make_workdir

_workdirs = []


def check(cond, msg):
    if not cond:
        raise Failed(msg)


def log(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def workdir(prefix):
    """A fresh folder for logs, sockets and data: removed when the test passes, kept when it fails."""
    d = make_workdir(prefix)
    _workdirs.append(d)
    return d


def free_port():
    """A loopback TCP port free right now (for a program that cannot be told to take port 0)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main(test):
    """Runs test(); prints PASS, or FAIL and why; exit 0 or 1."""
    name = Path(sys.argv[0]).stem
    try:
        test()
    except Failed as e:
        print(f"{name}: FAIL: {e} (logs kept in {', '.join(map(str, _workdirs))})", file=sys.stderr)
        sys.exit(1)
    process.kill_children()
    for d in _workdirs:
        shutil.rmtree(d, ignore_errors=True)
    print(f"{name}: PASS")
