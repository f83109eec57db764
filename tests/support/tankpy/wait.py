"""Bounded waits."""
import time

from .errors import Failed

# What a condition may raise while what it waits for is not there yet (a socket not listening, a half-written
# file, a key not yet in a reply; urllib's URLError is an OSError).
NOT_YET = (OSError, ValueError, KeyError)


def wait_until(fn, timeout_s, what, interval_s=0.1):
    """fn() until it returns something true: that value; Failed after timeout_s, with the last value or error."""
    until = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < until:
        try:
            last = fn()
        except NOT_YET as e:
            last = e
        if last and not isinstance(last, Exception):
            return last
        time.sleep(interval_s)
    raise Failed(f"timeout ({timeout_s} s) waiting for {what}; last: {last!r}")
