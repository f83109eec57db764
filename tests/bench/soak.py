#!/usr/bin/python3
"""make soak: tankd on the simulated plant for --minutes (SOAK_MINUTES,
default 10; an hour for a release) with faults switching on and off.

The scenario is generated for the run: 8 rounds, each with a loss of
effectiveness (alpha 0.7) plus a leak, then a periodic additive fault, then
2 s of sensor silence (32 faults, the most a scenario holds). The tank starts
at the setpoint. tankd runs it at loop.period_ms 1 (SCHED_FIFO 80, CPU 1,
mlockall) with NOTIFY_SOCKET pointing at a datagram socket this script
reads and WATCHDOG_USEC set; its telemetry is recorded at 100 Hz, and
`status` is asked every 30 s over the control socket. The offline
simulator tank-sim then runs the same config and scenario.

Reported, with pass/fail where docs/performance.md#soak-make-soak sets a goal:
  RSS at start (after 10 s) and at the end   growth < 1 %
  WATCHDOG=1 gaps                            none > WATCHDOG_USEC (missed pings: 0)
  overruns, ring drops, lost telemetry lines  reported
  tracking: |x_ref - x| for tankd and for tank-sim (max, RMS), and the
  difference between tankd's level and tank-sim's at the same plant time
  (max, RMS), over the samples that are fresh (not held during sensor
  silence).
"""

import bisect
import csv
import json
import math
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
import benchlib as bl  # noqa: E402
from tankpy import Failed, procfs, telemetry  # noqa: E402
from tankpy.paths import make_workdir, write_config  # noqa: E402

ROUNDS = 8
PERIOD_MS = 1.0


def make_scenario(total_s):
    c = total_s / ROUNDS
    faults = []
    for r in range(ROUNDS):
        t0 = r * c
        faults += [
            {"type": "loss_of_effectiveness", "alpha": 0.7, "start_s": t0 + 0.10 * c, "end_s": t0 + 0.35 * c,
             "name": f"loe30-{r}"},
            {"type": "leak", "area_m2": 1e-5, "start_s": t0 + 0.10 * c, "end_s": t0 + 0.35 * c, "name": f"leak-{r}"},
            {"type": "additive", "amplitude_m3_s": 2e-5, "period_s": 10.0, "start_s": t0 + 0.45 * c,
             "end_s": t0 + 0.70 * c, "name": f"additive-{r}"},
            {"type": "sensor_silence", "start_s": t0 + 0.80 * c, "end_s": t0 + 0.80 * c + min(2.0, 0.05 * c),
             "name": f"silence-{r}"},
        ]
    return {"name": "soak", "description": f"soak: {ROUNDS} rounds of faults over {total_s:.0f} s",
            "duration_s": total_s, "faults": faults}


class NotifyListener(threading.Thread):
    def __init__(self, path):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(str(path))
        self.sock.settimeout(0.5)
        self.messages = []  # (monotonic s, text)
        self.stop = False

    def run(self):
        while not self.stop:
            try:
                data = self.sock.recv(4096)
            except socket.timeout:
                continue
            self.messages.append((time.monotonic(), data.decode(errors="replace")))

    def times(self, what):
        return [t for t, m in self.messages if what in m.split("\n")]


class Recorder(threading.Thread):
    def __init__(self, path):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.connect(str(path))
        self.rows = []  # (t s monotonic, cycle, x, xref, sensor_age_ms, state)
        self.lost = 0
        self.lines = 0
        self.next_seq = None

    def run(self):
        for j in telemetry.lines(self.sock):
            self.lines += 1
            if self.next_seq is not None and j["seq"] > self.next_seq:
                self.lost += j["seq"] - self.next_seq
            self.next_seq = j["seq"] + 1
            self.rows.append((j["t_s"], j["cycle"], j["level_m"], j["setpoint_m"], j["sensor_age_ms"], j["state"]))


def load_sim(csv_path):
    """tank-sim's trajectory: t and x lists (every 10th step is enough at 100 Hz)."""
    ts, xs = [], []
    with open(csv_path) as f:
        r = csv.reader(f)
        header = next(r)
        it, ix = header.index("t_s"), header.index("level_m")
        for i, row in enumerate(r):
            if i % 10 == 0:
                ts.append(float(row[it]))
                xs.append(float(row[ix]))
    return ts, xs


def interp(ts, xs, t):
    i = bisect.bisect_left(ts, t)
    if i <= 0:
        return xs[0]
    if i >= len(ts):
        return xs[-1]
    a = (t - ts[i - 1]) / (ts[i] - ts[i - 1])
    return xs[i - 1] + a * (xs[i] - xs[i - 1])


def stats_of(values):
    if not values:
        return {"max": float("nan"), "rms": float("nan")}
    return {"max": max(abs(v) for v in values), "rms": math.sqrt(sum(v * v for v in values) / len(values))}


def main():
    ap = bl.parser(__doc__)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--watchdog-usec", type=int, default=1_000_000)
    args = ap.parse_args()
    bl.need_root()
    tankd_bin, sim_bin = bl.programs(args.build, "soak", "daemon/tankd", "hil/tank-sim")
    total_s = args.minutes * 60.0
    if total_s < 60:
        bl.die("--minutes must be >= 1")
    workdir = make_workdir("tankd-soak-")
    scenario = workdir / "soak-scenario.json"
    scenario.write_text(json.dumps(make_scenario(total_s), indent=1) + "\n")
    cfg = write_config(workdir / "soak.json", {
        "loop": {"period_ms": PERIOD_MS, "rt_priority": args.priority, "cpu": args.cpu, "lock_memory": True},
        "telemetry": {"rate_hz": 100},
        "sim": {"x0_m": 0.4, "scenario": scenario.name},
    })
    m = bl.machine()
    commit = bl.git_describe()
    print(f"soak: {m['date_utc']} UTC, nproc {m['nproc']}, kernel {m['kernel']}, load {m['loadavg']}, commit {commit}")
    print(f"  {args.minutes:g} min at {PERIOD_MS:g} ms, {ROUNDS} rounds of faults (LoE 30 % + leak, additive, "
          f"sensor silence), WATCHDOG_USEC {args.watchdog_usec}; work dir {workdir}")

    notify = NotifyListener(workdir / "notify.sock")
    notify.start()
    t = bl.BenchTankd(tankd_bin, cfg, workdir / "run", total_s, workdir / "soak-stats.json",
                 env={"NOTIFY_SOCKET": str(workdir / "notify.sock"), "WATCHDOG_USEC": str(args.watchdog_usec)})
    rec = Recorder(t.telemetry_socket)
    rec.start()
    t_start = time.monotonic()
    rss = []
    statuses = []
    next_status = t_start + 30.0
    while t.proc.poll() is None:
        now = time.monotonic()
        r = procfs.rss_kib(t.proc.pid)
        if r is not None:
            rss.append((now - t_start, r))
        if now >= next_status:
            try:
                st = t.command({"cmd": "status"})["status"]
                statuses.append({"t_s": round(now - t_start, 1), "overruns": st["overruns"],
                                 "latency_us": st["latency_us"], "state": st["state"]})
            except (OSError, ValueError, KeyError, Failed):
                pass  # tankd may be stopping
            next_status += 30.0
        time.sleep(1.0)
    stats = t.stats(30)
    rec.join(timeout=10)
    notify.stop = True
    notify.join(timeout=2)

    # --- RSS
    after_warmup = [r for s, r in rss if s >= 10.0]
    rss_start = after_warmup[0] if after_warmup else None
    rss_end = rss[-1][1] if rss else None
    growth = (rss_end - rss_start) / rss_start * 100.0 if rss_start else float("nan")
    # When RSS last changed, and the series every 10 s: a one-off warm-up step
    # looks different from a steady creep.
    rss_changes = [(round(s, 1), r) for (s, r), (_, prev) in zip(rss[1:], rss[:-1]) if r != prev]
    rss_every_10s = [(round(s), r) for s, r in rss if int(s) % 10 == 0]

    # --- watchdog
    pings = notify.times("WATCHDOG=1")
    ready = notify.times("READY=1")
    marks = (ready[:1] + pings) if ready else pings
    gaps = [b - a for a, b in zip(marks, marks[1:])]
    wd_s = args.watchdog_usec / 1e6
    missed = sum(1 for g in gaps if g > wd_s)
    late = sum(1 for g in gaps if g > 0.6 * wd_s)

    # --- tracking against tank-sim
    sim_csv = workdir / "tank-sim.csv"
    sim = subprocess.run([str(sim_bin), "--config", str(cfg), "--scenario", str(scenario), "--out", str(sim_csv)],
                         capture_output=True, text=True)
    if sim.returncode != 0:
        bl.die(f"tank-sim exited {sim.returncode}: {sim.stderr}")
    sim_ts, sim_xs = load_sim(sim_csv)
    sim_csv.unlink()  # large; the recording and the summary stay
    rows = rec.rows
    t0 = rows[0][0] - (rows[0][1] + 1) * PERIOD_MS * 1e-3 if rows else 0.0  # plant time 0 ~ activation
    d_tankd_sim, e_tankd, e_sim = [], [], []
    held = 0
    for (tt, _cycle, x, xref, age_ms, _state) in rows:
        tp = tt - t0
        if tp > sim_ts[-1]:
            break
        if x is None or age_ms is None or age_ms > 2 * PERIOD_MS:
            held += 1
            continue
        xs = interp(sim_ts, sim_xs, tp)
        d_tankd_sim.append(x - xs)
        e_tankd.append(xref - x)
        e_sim.append(xref - xs)
    with open(workdir / "soak-recording.csv", "w") as f:
        f.write("t_s,cycle,level_m,setpoint_m,sensor_age_ms,state\n")
        for (tt, cycle, x, xref, age, state) in rows:
            f.write(f"{tt - t0:.4f},{cycle},{x},{xref},{age},{state}\n")

    res = {
        "machine": m, "commit": commit, "minutes": args.minutes, "period_ms": PERIOD_MS,
        "cycles": stats["cycles"], "overruns": stats["overruns"],
        "ring_dropped": stats["telemetry"]["ring_dropped"],
        "latency_us": bl.summary(bl.tankd_histogram(stats)),
        "rss_kib": {"start_after_10s": rss_start, "end": rss_end, "max": max((r for _, r in rss), default=None),
                    "growth_percent": growth, "changes": rss_changes, "every_10s": rss_every_10s},
        "watchdog": {"usec": args.watchdog_usec, "pings": len(pings), "max_gap_s": max(gaps, default=float("nan")),
                     "gaps_over_0.6_watchdog": late, "missed": missed},
        "telemetry": {"lines": rec.lines, "lost": rec.lost},
        "tracking_m": {"tankd": stats_of(e_tankd), "tank_sim": stats_of(e_sim),
                       "tankd_minus_tank_sim": stats_of(d_tankd_sim), "samples": len(d_tankd_sim),
                       "held_samples_skipped": held},
        "statuses": statuses,
        "workdir": str(workdir),
    }
    ok_rss = growth < 1.0
    ok_wd = missed == 0 and len(pings) > 0
    res["goals"] = {"rss_growth_below_1_percent": ok_rss, "no_missed_watchdog": ok_wd}
    tr = res["tracking_m"]
    print(f"  cycles {stats['cycles']}, overruns {stats['overruns']}, ring drops {res['ring_dropped']}, "
          f"telemetry lines {rec.lines} (lost {rec.lost})")
    lat = res["latency_us"]
    print(f"  wake-up latency us: p50 {lat['p50']} p99 {lat['p99']} p99.9 {lat['p999']} max {lat['max']}")
    print(f"  RSS: {rss_start} KiB after 10 s, {rss_end} KiB at the end: growth {growth:+.3f} % "
          f"({'ok' if ok_rss else 'FAILED'}: goal < 1 %)")
    print("  RSS changes (s: KiB): " + (", ".join(f"{s:g}: {r}" for s, r in rss_changes[-12:]) or "none"))
    print(f"  watchdog: {len(pings)} pings, max gap {res['watchdog']['max_gap_s']:.3f} s, "
          f"{late} gaps > 0.6 x WATCHDOG_USEC, {missed} missed ({'ok' if ok_wd else 'FAILED'}: goal 0)")
    print(f"  tracking |x_ref - x| mm: tankd max {tr['tankd']['max'] * 1e3:.2f} rms {tr['tankd']['rms'] * 1e3:.3f}; "
          f"tank-sim max {tr['tank_sim']['max'] * 1e3:.2f} rms {tr['tank_sim']['rms'] * 1e3:.3f}")
    print(f"  tankd - tank-sim level mm: max {tr['tankd_minus_tank_sim']['max'] * 1e3:.3f} "
          f"rms {tr['tankd_minus_tank_sim']['rms'] * 1e3:.4f} over {tr['samples']} samples "
          f"({held} held samples skipped)")
    out = Path(args.out) if args.out else workdir / "soak.json"
    out.write_text(json.dumps(res, indent=1) + "\n")
    print(f"results: {out}; recording: {workdir / 'soak-recording.csv'}")
    return 0 if ok_rss and ok_wd else 1


if __name__ == "__main__":
    sys.exit(bl.run(main))
