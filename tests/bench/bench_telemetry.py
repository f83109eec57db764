#!/usr/bin/python3
"""make bench-telemetry: tankd's telemetry at 1 kHz (loop.period_ms 1,
telemetry.rate_hz 1000) under client load, one tankd run per case:

  none        no client: the baseline for latency p99 and overruns
  fast-32     32 clients reading everything
  fast-256    256 clients reading everything
  slow-32     224 reading everything + 32 reading at --slow-bytes-per-s (half the stream)
  silent-256  256 clients that never read and reconnect whenever tankd drops them

For each: bytes/s tankd sent (its own counter) and the clients received,
lines lost by the fast and by the slow clients (seq gaps), clients tankd
dropped, the RT loop's overruns and wake-up latency p50/p99/max against the
no-client case, tankd's RSS (start, peak, end) and CPU time, and the load
generator's CPU time and line lag (receive time - line's wall_s), which
show whether the generator kept up. tankd runs as in bench-rt: SCHED_FIFO
80 on --cpu, mlockall.
"""

import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
import benchlib as bl  # noqa: E402
from tankpy import procfs  # noqa: E402
from tankpy.paths import make_workdir, write_config  # noqa: E402

CASES = {
    "none": {},
    "fast-32": {"fast": 32},
    "fast-256": {"fast": 256},
    "slow-32": {"fast": 224, "slow": 32},
    "silent-256": {"silent": 256, "reconnect": True},
}


def run_case(args, workdir, name, spec):
    cfg = write_config(workdir / f"{name}.json", {
        "loop": {"period_ms": 1, "rt_priority": args.priority, "cpu": args.cpu, "lock_memory": True},
        "telemetry": {"rate_hz": 1000, "max_clients": 512},
    })
    started = bl.machine()
    t = bl.BenchTankd(args.tankd, cfg, workdir / f"run-{name}", args.duration + 2, workdir / f"{name}-stats.json")
    load = None
    if spec:
        cmd = [str(args.load_binary), "--socket", str(t.telemetry_socket), "--duration", str(args.duration),
               "--threads", str(args.threads)]
        for kind in ("fast", "slow", "silent"):
            if spec.get(kind):
                cmd += [f"--{kind}", str(spec[kind])]
        if spec.get("slow"):
            cmd += ["--slow-bytes-per-s", str(args.slow_bytes_per_s)]
        if spec.get("reconnect"):
            cmd.append("--reconnect")
        if args.poll_ms:
            cmd += ["--poll-ms", str(args.poll_ms)]
        load = bl.Background(cmd, workdir / f"{name}-load.json")
    rss = []
    pid = t.proc.pid
    faults_first = faults_last = None
    t0 = time.monotonic()
    while t.proc.poll() is None:
        r = procfs.rss_kib(pid)
        if r is not None:
            rss.append((round(time.monotonic() - t0, 2), r))
        cpu = procfs.cpu_seconds(pid)
        if cpu is not None:
            last_cpu = cpu
        f = procfs.rt_thread_faults(pid)
        if f is not None:
            if faults_first is None and time.monotonic() - t0 >= 1.0:
                faults_first = f
            faults_last = f
        time.sleep(0.25)
    stats = t.stats(10)
    load_out = json.loads(load.wait(30)) if load else None
    lat = bl.summary(bl.tankd_histogram(stats))
    tel = stats["telemetry"]
    res = {
        "started": started, "clients": spec, "latency_us": lat, "overruns": stats["overruns"],
        "cycles": stats["cycles"], "uptime_s": stats["uptime_s"], "telemetry": tel,
        "tankd_bytes_per_s": tel["bytes_sent"] / stats["uptime_s"],
        "tankd_cpu_s": last_cpu, "tankd_cpu_fraction": last_cpu / stats["uptime_s"],
        "rss_kib": {"first": rss[0][1] if rss else None, "after_1s": next((r for s, r in rss if s >= 1.0), None),
                    "peak": max(r for _, r in rss) if rss else None, "last": rss[-1][1] if rss else None},
        "rt_thread_page_faults_after_1s": ([b - a for a, b in zip(faults_first, faults_last)]
                                           if faults_first and faults_last else None),
        "load": load_out,
    }
    return res


def main():
    ap = bl.parser(__doc__)
    ap.add_argument("--duration", type=int, default=30, help="seconds of client load per case (default 30)")
    ap.add_argument("--threads", type=int, default=2, help="load generator threads (default 2)")
    ap.add_argument("--poll-ms", type=float, default=0.0, help="fast clients read every MS ms (default: at once)")
    ap.add_argument("--slow-bytes-per-s", type=int, default=350_000)
    ap.add_argument("--cases", default=",".join(CASES))
    args = ap.parse_args()
    bl.need_root()
    args.tankd, args.load_binary = bl.programs(args.build, "bench-telemetry", "daemon/tankd",
                                               "tests/bench/telemetry_load")
    cases = [c for c in args.cases.split(",") if c]
    for c in cases:
        if c not in CASES:
            bl.die(f"unknown case {c!r} ({', '.join(CASES)})")
    workdir = make_workdir("tankd-bench-telemetry-")
    results = {"machine": bl.machine(), "commit": bl.git_describe(), "duration_s": args.duration, "cases": {}}
    m = results["machine"]
    print(f"bench-telemetry: {m['date_utc']} UTC, nproc {m['nproc']}, kernel {m['kernel']}, load {m['loadavg']}, "
          f"commit {results['commit']}; 1 kHz loop and telemetry, {args.duration} s per case; work dir {workdir}")
    hdr = (f"{'case':<11} {'time':>8} {'MB/s sent':>9} {'fast lost':>9} {'slow lost':>9} {'dropped':>7} "
           f"{'ovr':>4} {'p50':>4} {'p99':>4} {'max':>5} {'RSS MiB 1s/peak/end':>20} {'tankd cpu':>9} "
           f"{'gen cpu':>7} {'lag p99 ms':>10}")
    print(hdr)
    for name in cases:
        r = run_case(args, workdir, name, CASES[name])
        results["cases"][name] = r
        ld = r["load"] or {}
        fast_lost = ld.get("fast", {}).get("lines_lost", "-") if ld.get("fast", {}).get("clients") else "-"
        slow_lost = ld.get("slow", {}).get("lines_lost", "-") if ld.get("slow", {}).get("clients") else "-"
        rss = r["rss_kib"]
        mib = "/".join(f"{(v or 0) / 1024:.1f}" for v in (rss["after_1s"], rss["peak"], rss["last"]))
        lag = f"{ld['fast_lag_ms']['p99']:.1f}" if ld.get("fast_lag_ms", {}).get("samples") else "-"
        gen = f"{ld['cpu_fraction_of_one_core']:.2f}" if ld else "-"
        print(f"{name:<11} {r['started']['date_utc'][11:]:>8} {r['tankd_bytes_per_s'] / 1e6:>9.2f} {fast_lost!s:>9} "
              f"{slow_lost!s:>9} {r['telemetry']['clients_dropped']:>7} {r['overruns']:>4} "
              f"{r['latency_us']['p50']:>4} {r['latency_us']['p99']:>4} {r['latency_us']['max']:>5} {mib:>20} "
              f"{r['tankd_cpu_fraction']:>9.2f} {gen:>7} {lag:>10}")
    out = Path(args.out) if args.out else workdir / "bench-telemetry.json"
    out.write_text(json.dumps(results, indent=1) + "\n")
    print(f"results: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(bl.run(main))
