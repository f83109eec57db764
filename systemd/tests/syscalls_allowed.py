#!/usr/bin/python3
"""Checks that every system call in an strace log is allowed by a unit's
SystemCallFilter= (as systemd 252 defines its groups: `systemd-analyze
syscall-filter`). SystemCallErrorNumber=EPERM makes a denied call fail
quietly, so a gap would show up only as a feature that silently stops working.

    syscalls_allowed.py UNIT TRACE [--also-deny GROUP --expect-denied SYSCALL]

--also-deny adds a deny entry and --expect-denied names a call that must then
be reported: a test that the comparison can fail.
"""
import argparse
import re
import subprocess
import sys


def group_members(name, cache):
    if name in cache:
        return cache[name]
    out = subprocess.run(["systemd-analyze", "syscall-filter", "--no-pager", name], check=True,
                         capture_output=True, text=True).stdout
    members = set()
    cache[name] = members  # guards against cycles
    for line in out.splitlines()[1:]:
        item = line.strip()
        if not item or item.startswith("#"):
            continue
        members |= group_members(item, cache) if item.startswith("@") else {item}
    if not members:
        sys.exit(f"syscalls_allowed: systemd-analyze knows no system calls in {name}")
    return members


def expand(items, cache):
    out = set()
    for item in items:
        out |= group_members(item, cache) if item.startswith("@") else {item}
    return out


def unit_filter(path):
    allow, deny = [], []
    for line in open(path, encoding="utf-8"):
        m = re.match(r"\s*SystemCallFilter=(.*)", line)
        if not m:
            continue
        value = m.group(1).strip()
        if value.startswith("~"):
            deny += value[1:].split()
        else:
            allow += value.split()
    if not allow:
        sys.exit(f"syscalls_allowed: {path} has no SystemCallFilter= allow list")
    return allow, deny


def traced_calls(path):
    calls = {}
    for line in open(path, encoding="utf-8", errors="replace"):
        m = re.match(r"(?:\d+\s+)?([a-z_][a-z0-9_]*)\(", line)
        if m:
            calls[m.group(1)] = calls.get(m.group(1), 0) + 1
    return calls


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("unit")
    ap.add_argument("trace")
    ap.add_argument("--also-deny")
    ap.add_argument("--expect-denied")
    a = ap.parse_args()
    allow, deny = unit_filter(a.unit)
    if a.also_deny:
        deny.append(a.also_deny)
    cache = {}
    allowed = expand(allow, cache) - expand(deny, cache)
    calls = traced_calls(a.trace)
    if len(calls) < 20:
        sys.exit(f"syscalls_allowed: only {len(calls)} distinct calls in {a.trace}: not a trace of a tankd run")
    denied = sorted(c for c in calls if c not in allowed)
    if a.expect_denied:
        if a.expect_denied in denied:
            print(f"syscalls_allowed: with ~{a.also_deny} the check reports {', '.join(denied)} as denied, as expected")
            return 0
        print(f"syscalls_allowed: FAIL: with ~{a.also_deny}, {a.expect_denied} was not reported (denied: {denied})")
        return 1
    print(f"syscalls_allowed: {len(calls)} distinct system calls, {sum(calls.values())} calls; "
          f"filter {' '.join(allow)} ~{' '.join(deny)} allows {len(allowed)}")
    print("syscalls_allowed: used: " + " ".join(f"{c}({n})" for c, n in sorted(calls.items())))
    if denied:
        print(f"syscalls_allowed: FAIL: denied by the unit's filter: {', '.join(denied)}")
        return 1
    print("syscalls_allowed: every call is allowed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
