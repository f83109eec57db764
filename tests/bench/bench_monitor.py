#!/usr/bin/python3
"""make bench-monitor: does tank-monitor under load change tankd's loop latency?

tankd at 1 ms (loop.period_ms 1, telemetry at 1000 Hz, SCHED_FIFO 80 on --cpu,
mlockall, as in bench-telemetry), side by side, A B A B (--rounds), each phase
a fresh tankd for --duration s:

  alone     tankd only
  monitor   tankd + tank-monitor (reading all 1000 lines/s) + --clients GET /events
            clients reading everything + a scrape of /metrics every --scrape-s

For each phase: tankd's wake-up latency p50/p99/p99.9/max and overruns (its own
histogram, --stats-out); with the monitor also its RSS (first, peak, last) and
CPU, the events the clients got, and the scrapes' durations. Loopback only;
every client stops with its phase.
"""

import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
import benchlib as bl  # noqa: E402
from tankpy import procfs  # noqa: E402
from tankpy.monitor import EventReader, Monitor  # noqa: E402
from tankpy.paths import make_workdir, write_config  # noqa: E402


def run_phase(args, workdir, name, with_monitor):
    cfg = write_config(workdir / f"{name}.json", {
        "loop": {"period_ms": 1, "rt_priority": args.priority, "cpu": args.cpu, "lock_memory": True},
        "telemetry": {"rate_hz": 1000},
        "monitor": {"max_clients": max(args.clients, 1)},
    })
    started = bl.machine()
    t = bl.BenchTankd(args.tankd, cfg, workdir / f"run-{name}", args.duration + 3, workdir / f"{name}-stats.json")
    res = {"started": started, "monitor": with_monitor}
    if with_monitor:
        mon = Monitor(args.monitor, cfg, t.run_dir, workdir / f"{name}-monitor.log").start()
        until = time.monotonic() + args.duration
        clients = [EventReader(mon.port, until) for _ in range(args.clients)]
        for c in clients:
            c.start()
        scrapes, rss = [], []
        cpu0 = procfs.cpu_seconds(mon.pid)
        while time.monotonic() < until:
            t0 = time.monotonic()
            mon.get("/metrics")
            scrapes.append((time.monotonic() - t0) * 1000)
            rss.append(procfs.rss_kib(mon.pid))
            time.sleep(max(0.0, args.scrape_s - (time.monotonic() - t0)))
        cpu1 = procfs.cpu_seconds(mon.pid)
        for c in clients:
            c.join(timeout=5)
        mon.stop()
        scrapes.sort()
        res.update({
            "monitor_rss_kib": {"first": rss[0], "peak": max(rss), "last": rss[-1]},
            "monitor_cpu_fraction": (cpu1 - cpu0) / args.duration,
            "clients": {"n": len(clients), "ok": sum(1 for c in clients if c.status == "HTTP/1.1 200 OK"),
                        "events_min": min(c.events for c in clients) if clients else 0,
                        "events_max": max(c.events for c in clients) if clients else 0,
                        "bytes": sum(c.bytes for c in clients)},
            "scrapes": {"n": len(scrapes), "p50_ms": scrapes[len(scrapes) // 2], "max_ms": scrapes[-1]},
        })
    else:
        time.sleep(args.duration)
    stats = t.stats(args.duration + 20)
    res.update({"latency_us": bl.summary(bl.tankd_histogram(stats)), "overruns": stats["overruns"],
                "cycles": stats["cycles"], "rt": stats["rt"]})
    return res


def main():
    ap = bl.parser(__doc__)
    ap.add_argument("--duration", type=int, default=30, help="seconds per phase (default 30)")
    ap.add_argument("--rounds", type=int, default=2, help="A B rounds (default 2: A B A B)")
    ap.add_argument("--clients", type=int, default=64, help="GET /events clients (default 64)")
    ap.add_argument("--scrape-s", type=float, default=1.0, help="seconds between scrapes (default 1)")
    args = ap.parse_args()
    bl.need_root()
    build = Path(args.build)
    args.tankd, args.monitor = bl.programs(build, "bench-monitor", "daemon/tankd", "daemon/tank-monitor")
    workdir = make_workdir("tankd-bench-monitor-")
    results = {"machine": bl.machine(), "commit": bl.git_describe(), "build": str(build), "args": vars(args) | {
        "tankd": str(args.tankd), "monitor": str(args.monitor)}, "phases": []}
    m = results["machine"]
    print(f"bench-monitor: {m['date_utc']} UTC, nproc {m['nproc']}, kernel {m['kernel']}, load {m['loadavg']}, "
          f"commit {results['commit']}, {build}; 1 kHz loop and telemetry, {args.duration} s per phase, "
          f"{args.clients} event clients, a scrape every {args.scrape_s} s; work dir {workdir}")
    print(f"{'phase':<8} {'time':>8} {'ovr':>4} {'p50':>4} {'p99':>5} {'p99.9':>6} {'max':>6}  "
          f"{'monitor RSS MiB first/peak/last':>31} {'cpu':>5} {'clients ok':>10} {'events/client':>14} "
          f"{'scrape p50/max ms':>17}")
    for _ in range(args.rounds):
        for name, with_monitor in (("alone", False), ("monitor", True)):
            r = run_phase(args, workdir, f"{name}-{len(results['phases'])}", with_monitor)
            r["phase"] = name
            results["phases"].append(r)
            lat = r["latency_us"]
            line = (f"{name:<8} {r['started']['date_utc'][11:]:>8} {r['overruns']:>4} {lat['p50']:>4} {lat['p99']:>5} "
                    f"{lat['p999']:>6} {lat['max']:>6}  ")
            if with_monitor:
                rs = r["monitor_rss_kib"]
                c = r["clients"]
                line += (f"{'/'.join(f'{v / 1024:.1f}' for v in (rs['first'], rs['peak'], rs['last'])):>31} "
                         f"{r['monitor_cpu_fraction']:>5.2f} {c['ok']:>4}/{c['n']:<5} "
                         f"{c['events_min']:>6}-{c['events_max']:<7} "
                         f"{r['scrapes']['p50_ms']:>8.1f}/{r['scrapes']['max_ms']:<8.1f}")
            print(line, flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=2) + "\n")
        print(f"bench-monitor: results in {args.out}")


if __name__ == "__main__":
    sys.exit(bl.run(main))
