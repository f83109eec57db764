"""Helpers of the bench scripts (bench_rt.py, bench_telemetry.py, bench_monitor.py, soak.py): the machine and
commit beside every figure, tankd runs that end with their statistics, latency histograms, background load.
The processes, waits and /proc readings they share with the tests are tankpy's (tests/support/tankpy).

Standard library only; run with Debian's /usr/bin/python3.
"""

import argparse
import datetime
import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from tankpy import Failed, process  # noqa: E402
from tankpy.paths import SOURCE_DIR  # noqa: E402
from tankpy.tankd import Tankd  # noqa: E402


def die(msg):
    print(f"{Path(sys.argv[0]).name}: {msg}", file=sys.stderr)
    sys.exit(1)


def machine():
    """What docs/performance.md gives next to every figure."""
    with open("/proc/loadavg") as f:
        load = " ".join(f.read().split()[:3])
    return {
        "date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S"),
        "nproc": os.cpu_count(),
        "kernel": os.uname().release,
        "loadavg": load,
    }


def git_describe():
    try:
        out = subprocess.run(["git", "-C", str(SOURCE_DIR), "describe", "--always", "--dirty"],
                             capture_output=True, text=True, check=True)
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def parser(doc):
    """The command line the benches share (--build, --cpu, --priority, --out); each adds its own options."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default="build", help="the build directory with the programs "
                    "(default build)")
    ap.add_argument("--cpu", type=int, default=1, help="CPU of the measured thread, tankd's RT loop (default 1)")
    ap.add_argument("--priority", type=int, default=80, help="SCHED_FIFO priority (default 80, tankd's default)")
    ap.add_argument("--out", help="write the results as JSON here")
    return ap


def need_root(what="SCHED_FIFO and mlockall"):
    if os.geteuid() != 0:
        die(f"needs root: {what}")


def programs(build, make_target, *paths):
    """The programs at `paths` inside the build directory; die naming the make target that builds them."""
    found = [Path(build) / p for p in paths]
    for b in found:
        if not b.exists():
            die(f"{b} not found (make {make_target} builds it)")
    return found


def run(main):
    """sys.exit(run(main)): main()'s status, or a helper's failure as die() says it."""
    try:
        return main()
    except Failed as e:
        die(str(e))


class BenchTankd(Tankd):
    """tankd for duration_s that writes its statistics (cycles, overruns, its 1 us latency histogram) to
    stats_out when it ends; started at once."""

    def __init__(self, binary, config, run_dir, duration_s, stats_out, env=None):
        super().__init__(binary, config, run_dir, args=["--duration", duration_s, "--stats-out", stats_out], env=env)
        self.stats_out = Path(stats_out)
        self.start()

    def stats(self, timeout_s):
        """Its statistics once it has ended (within timeout_s, exit 0); it must have run SCHED_FIFO."""
        self.wait(timeout_s)
        stats = json.loads(self.stats_out.read_text())
        if not stats.get("rt"):
            die(f"tankd ran without SCHED_FIFO ({stats.get('rt_detail')}); the RT benches need root")
        return stats


# --- latency distributions: one representation (bins of 1 us: {us: count}),
# one percentile rule, for tankd's and cyclictest's histograms alike.

def tankd_histogram(stats, key="latency"):
    h = stats[key]
    bins = {int(b): int(n) for b, n in h["bins"]}
    return {"bins": bins, "count": int(h["count"]), "max_us": int(h["max_ns"]) // 1000,
            "overflow_from_us": int(h["overflow_from_us"])}


def parse_cyclictest(text):
    """cyclictest -q -h N output (one thread) -> histogram; values truncated to us like tankd's."""
    bins = {}
    max_us = None
    overflows = 0
    for line in text.splitlines():
        m = re.match(r"^(\d+)\s+(\d+)\s*$", line)
        if m:
            n = int(m.group(2))
            if n:
                bins[int(m.group(1))] = n
            continue
        m = re.match(r"^# Max Latencies:\s+(\d+)", line)
        if m:
            max_us = int(m.group(1))
        m = re.match(r"^# Histogram Overflows:\s+(\d+)", line)
        if m:
            overflows = int(m.group(1))
    if max_us is None:
        die(f"cannot parse cyclictest's output:\n{text[-2000:]}")
    if overflows:
        # As in tankd's histogram: everything from 20000 us up in one bin (max stays exact).
        bins[20000] = bins.get(20000, 0) + overflows
    return {"bins": bins, "count": sum(bins.values()), "max_us": max_us}


def merge_histograms(hs):
    bins = {}
    for h in hs:
        for b, n in h["bins"].items():
            bins[b] = bins.get(b, 0) + n
    return {"bins": bins, "count": sum(bins.values()), "max_us": max(h["max_us"] for h in hs)}


def percentile_us(h, q):
    """The smallest whole-us value v with at least q of the samples <= v (in [v, v+1) us)."""
    total = h["count"]
    if total == 0:
        return float("nan")
    need = max(1, math.ceil(round(q * total, 6)))
    seen = 0
    for b in sorted(h["bins"]):
        seen += h["bins"][b]
        if seen >= need:
            return b
    return h["max_us"]


def summary(h):
    return {"count": h["count"], "p50": percentile_us(h, 0.50), "p99": percentile_us(h, 0.99),
            "p999": percentile_us(h, 0.999), "max": h["max_us"]}


class Background:
    """A helper process (stress-ng, telemetry_load) stopped by SIGTERM at the end; its output is its result."""

    def __init__(self, args, out_path):
        self.out_path = Path(out_path)
        self.proc = process.spawn(args, out_path)

    def stop(self, timeout_s=10.0):
        if self.proc.poll() is None:
            self.proc.terminate()
        return self.wait(timeout_s)

    def wait(self, timeout_s):
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        return self.out_path.read_text()


def require_tools(*names):
    missing = [n for n in names if shutil.which(n) is None]
    if missing:
        die(f"missing {', '.join(missing)} (make installs BENCH_APT_PACKAGES: rt-tests, stress-ng)")
