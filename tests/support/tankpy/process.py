"""Child processes: started with a clean environment and a log file, stopped with SIGTERM and a deadline, and
killed when the script exits, whatever way it exits."""
import atexit
import os
import signal
import subprocess
from pathlib import Path

from .errors import Failed

# What systemd hands a service: a child that inherited them would talk to the caller's service manager.
SERVICE_ENV = ("NOTIFY_SOCKET", "WATCHDOG_USEC", "WATCHDOG_PID", "INVOCATION_ID")
_children = []


def clean_env(extra=None):
    env = {k: v for k, v in os.environ.items() if k not in SERVICE_ENV}
    env.update(extra or {})
    return env


def spawn(args, log_path, env=None):
    """Starts args with stdout and stderr appended to log_path; killed at exit if still running."""
    with open(log_path, "ab") as log:
        p = subprocess.Popen([str(a) for a in args], stdout=log, stderr=subprocess.STDOUT, env=clean_env(env))
    _children.append(p)
    return p


def log_tail(path, chars=3000):
    try:
        return Path(path).read_text(errors="replace")[-chars:]
    except OSError as e:
        return f"(no log: {e})"


def _wait(p, timeout_s, late):
    try:
        return p.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait(timeout=5)
        raise Failed(f"{p.args[0]} {late}") from None


def wait_exit(p, timeout_s):
    """Its exit status once it ends by itself; killed and Failed after timeout_s."""
    return _wait(p, timeout_s, f"did not end within {timeout_s} s")


def stop(p, timeout_s=10.0):
    """SIGTERM, then its exit status; killed and Failed if it takes longer than timeout_s."""
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
        return _wait(p, timeout_s, f"did not stop within {timeout_s} s of SIGTERM")
    return p.returncode


def kill_children():
    for p in _children:
        if p.poll() is None:
            p.kill()
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass


atexit.register(kill_children)
