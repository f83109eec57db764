#!/usr/bin/python3
"""make bench-rt: tankd's wake-up latency against cyclictest's, the OS floor.

For each condition (idle; 32 telemetry clients reading at full rate; CPU load
from stress-ng on the other core) it runs, alternately A B A B:
  A  tankd, sim driver, loop.period_ms 1, SCHED_FIFO at --priority, pinned
     to --cpu, mlockall, for --duration s, writing its full 1 us latency
     histogram (--stats-out);
  B  cyclictest -m -p PRIO -a CPU -t 1 -i 1000 -D DURATION -h 20000 -q.
Both measure the same thing: clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)
to an absolute deadline, then clock_gettime; latency = wake-up - deadline,
truncated to whole us, one 1 us bin each. The same percentile rule is
applied to both histograms. The A runs and the B runs of a condition are
pooled, and the ratio tankd / cyclictest is printed per percentile.

The conditions hold for both A and B: with telemetry clients, B runs while a
second tankd (its loop on the other CPU, so it does not compete with
cyclictest) serves the same 32 clients; with CPU load, stress-ng runs during
both. /dev/cpu_dma_latency is held at 0 for the whole bench (cyclictest sets
it on its own; holding it keeps A's conditions the same).
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
import benchlib as bl  # noqa: E402
from tankpy import procfs  # noqa: E402
from tankpy.paths import make_workdir, write_config  # noqa: E402

GOAL_P99_RATIO = 1.10
KEYS = ("p50", "p99", "p999", "max")


def tankd_config(workdir, name, priority, cpu):
    return write_config(workdir / f"{name}.json", {
        "loop": {"period_ms": 1, "rt_priority": priority, "cpu": cpu, "lock_memory": True},
        "telemetry": {"rate_hz": 1000, "max_clients": 512},
    })


def start_load(args, tankd, out_path, duration_s):
    return bl.Background([str(args.load_binary), "--socket", str(tankd.telemetry_socket), "--fast",
                          str(args.clients), "--duration", str(duration_s), "--threads", "2"], out_path)


def run_tankd(args, workdir, tag, condition):
    run_dir = workdir / f"run-{tag}"
    stats_path = workdir / f"{tag}-stats.json"
    t = bl.BenchTankd(args.tankd, tankd_config(workdir, "rt", args.priority, args.cpu), run_dir, args.duration,
                 stats_path)
    load = start_load(args, t, workdir / f"{tag}-load.json", args.duration + 30) if condition == "telemetry" else None
    # Page faults of the RT thread once it runs, and again shortly before the end: the loop should take none.
    time.sleep(min(2.0, args.duration / 3))
    faults0 = procfs.rt_thread_faults(t.proc.pid)
    time.sleep(max(0.0, args.duration - 1.0 - min(2.0, args.duration / 3)))
    faults1 = procfs.rt_thread_faults(t.proc.pid)
    rt_faults = [b - a for a, b in zip(faults0, faults1)] if faults0 and faults1 else None
    stats = t.stats(args.duration + 30)
    load_out = json.loads(load.wait(10)) if load else None
    h = bl.tankd_histogram(stats)
    return {"kind": "tankd", "hist": h, "overruns": stats["overruns"], "cycles": stats["cycles"],
            "ring_dropped": stats["telemetry"]["ring_dropped"], "rt_thread_page_faults": rt_faults, "load": load_out}


def run_cyclictest(args, workdir, tag, condition):
    background = None
    load = None
    if condition == "telemetry":
        # The same client load, served by a tankd whose own loop keeps off the measured CPU.
        background = bl.BenchTankd(args.tankd, tankd_config(workdir, "bg", args.priority, args.other_cpu),
                              workdir / f"run-{tag}", args.duration + 4, workdir / f"{tag}-bg-stats.json")
        load = start_load(args, background, workdir / f"{tag}-load.json", args.duration + 30)
        time.sleep(1.0)
    cmd = ["cyclictest", "-m", "-p", str(args.priority), "-a", str(args.cpu), "-t", "1", "-i", "1000",
           "-D", str(args.duration), "-h", "20000", "-q"]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        bl.die(f"{' '.join(cmd)} exited {out.returncode}:\n{out.stderr}")
    (workdir / f"{tag}-cyclictest.txt").write_text(out.stdout)
    load_out = None
    if background:
        background.stats(args.duration + 30)
        load_out = json.loads(load.wait(10))
    return {"kind": "cyclictest", "hist": bl.parse_cyclictest(out.stdout), "cmd": " ".join(cmd), "load": load_out}


def fmt(s):
    return " ".join(f"{s[k]:>6}" for k in KEYS)


def main():
    ap = bl.parser(__doc__)
    ap.add_argument("--duration", type=int, default=30, help="seconds per run (default 30)")
    ap.add_argument("--rounds", type=int, default=2, help="A B pairs per condition (default 2: A B A B)")
    ap.add_argument("--clients", type=int, default=32, help="telemetry clients in that condition (default 32)")
    ap.add_argument("--conditions", default="idle,telemetry,stress", help="comma-separated subset")
    ap.add_argument("--strict", action="store_true", help="exit 1 when a goal is missed")
    args = ap.parse_args()

    bl.need_root("SCHED_FIFO, mlockall and /dev/cpu_dma_latency")
    bl.require_tools("cyclictest", "stress-ng")
    args.tankd, args.load_binary = bl.programs(args.build, "bench-rt", "daemon/tankd", "tests/bench/telemetry_load")
    ncpu = os.cpu_count()
    if args.cpu >= ncpu:
        bl.die(f"--cpu {args.cpu}: this machine has {ncpu} CPUs")
    args.other_cpu = 0 if args.cpu != 0 else 1 % ncpu
    conditions = [c for c in args.conditions.split(",") if c]
    for c in conditions:
        if c not in ("idle", "telemetry", "stress"):
            bl.die(f"unknown condition {c!r} (idle, telemetry, stress)")

    workdir = make_workdir("tankd-bench-rt-")
    dma = os.open("/dev/cpu_dma_latency", os.O_WRONLY)
    os.write(dma, (0).to_bytes(4, "little"))

    results = {"machine": bl.machine(), "commit": bl.git_describe(), "duration_s": args.duration,
               "cpu": args.cpu, "priority": args.priority, "clients": args.clients, "conditions": {}}
    print(f"bench-rt: {results['machine']['date_utc']} UTC, nproc {results['machine']['nproc']}, "
          f"kernel {results['machine']['kernel']}, load {results['machine']['loadavg']}, commit {results['commit']}")
    print(f"  {args.duration} s per run at 1 ms, SCHED_FIFO {args.priority}, CPU {args.cpu}, mlockall; "
          f"work dir {workdir}")
    missed = []
    for cond in conditions:
        stress = None
        if cond == "stress":
            stress = bl.Background(["stress-ng", "--cpu", "1", "--taskset", str(args.other_cpu), "--timeout",
                                    str(args.rounds * 2 * (args.duration + 40)), "--quiet"], workdir / "stress.txt")
            time.sleep(1.0)
        runs = []
        print(f"\n[{cond}] latency in us          p50    p99  p99.9    max")
        for r in range(args.rounds):
            for kind in ("A", "B"):
                tag = f"{cond}-{r}{kind}"
                started = bl.machine()
                res = (run_tankd if kind == "A" else run_cyclictest)(args, workdir, tag, cond)
                res["started"] = started
                res["summary"] = bl.summary(res["hist"])
                extra = ""
                if res["kind"] == "tankd":
                    extra = (f"  overruns {res['overruns']}, ring_dropped {res['ring_dropped']}, "
                             f"RT thread faults {res['rt_thread_page_faults']}")
                if res["load"]:
                    f = res["load"]["fast"]
                    extra += f"  clients {f['clients']}: lost {f['lines_lost']}, {f['bytes_per_s'] / 1e6:.1f} MB/s"
                print(f"  {kind} {res['kind']:<10} {started['date_utc'][11:]}  {fmt(res['summary'])}{extra}")
                runs.append(res)
        if stress:
            stress.stop()
        pooled = {k: bl.summary(bl.merge_histograms([r["hist"] for r in runs if r["kind"] == k]))
                  for k in ("tankd", "cyclictest")}
        ratio = {k: (pooled["tankd"][k] / pooled["cyclictest"][k]) if pooled["cyclictest"][k] else float("inf")
                 for k in KEYS}
        print(f"  pooled tankd               {fmt(pooled['tankd'])}")
        print(f"  pooled cyclictest          {fmt(pooled['cyclictest'])}")
        print("  ratio tankd/cyclictest     " + " ".join(f"{ratio[k]:>6.2f}" for k in KEYS))
        # How far one program's p99 moves between its own runs here: a ratio
        # closer to 1 than this cannot be told apart from the noise.
        spread = {}
        for k in ("tankd", "cyclictest"):
            p99s = [r["summary"]["p99"] for r in runs if r["kind"] == k]
            spread[k] = max(p99s) / min(p99s) if min(p99s) > 0 else float("inf")
        print(f"  run-to-run p99 spread (max/min of its runs): tankd {spread['tankd']:.2f}, "
              f"cyclictest {spread['cyclictest']:.2f}")
        ok = ratio["p99"] <= GOAL_P99_RATIO
        print(f"  goal p99 ratio <= {GOAL_P99_RATIO:.2f}: {'met' if ok else 'MISSED'} ({ratio['p99']:.2f})")
        if not ok:
            missed.append(cond)
        results["conditions"][cond] = {
            "runs": [{k: v for k, v in r.items() if k != "hist"} for r in runs],
            "pooled": pooled, "ratio": ratio, "p99_spread": spread, "goal_met": ok}

    os.close(dma)
    out = Path(args.out) if args.out else workdir / "bench-rt.json"
    out.write_text(json.dumps(results, indent=1) + "\n")
    print(f"\nresults: {out}")
    if missed:
        print(f"goal missed in: {', '.join(missed)}")
        if args.strict:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(bl.run(main))
