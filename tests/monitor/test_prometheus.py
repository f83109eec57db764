#!/usr/bin/env python3
"""A real Prometheus (Debian's 2.42) scrapes tank-monitor next to tankd on the sim plant.

Checks, through Prometheus' HTTP API (all on loopback, every wait bounded):
  - tank_level_meters tracks telemetry within 1 mm: each scraped sample is
    paired with the telemetry line of the same cycle (by tank_sample_timestamp_seconds)
    and that line is at most 3 s older than the scrape (live, not a stale value);
  - after `inject_fault sensor_silence` the state set tank_safety_state flips to
    sensor_timeout (and TankSensorTimeout fires from the shipped rules), then back to running;
  - every tank_*_total counter only rises.
Usage: test_prometheus.py BUILD_DIR
"""
import json
import sys
import time
import urllib.parse
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from tankpy.monitor import Monitor  # noqa: E402
from tankpy.paths import SOURCE_DIR, write_config  # noqa: E402
from tankpy.process import spawn, stop  # noqa: E402
from tankpy.runner import check, free_port, log, main, workdir  # noqa: E402
from tankpy.tankd import Tankd  # noqa: E402
from tankpy.telemetry import Recorder  # noqa: E402
from tankpy.wait import wait_until  # noqa: E402

BUILD = Path(sys.argv[1]).resolve()


def api(port, path, **params):
    url = f"http://127.0.0.1:{port}/api/v1/{path}?" + urllib.parse.urlencode(params)
    with urllib.request.urlopen(url, timeout=5) as r:
        body = json.load(r)
    check(body.get("status") == "success", f"Prometheus {path} {params}: {body}")
    return body["data"]


def instant(port, query):
    return api(port, "query", query=query)["result"]


def test():
    wd = workdir("tank-mon-prom.")
    log(f"workdir {wd}")
    cfg = write_config(wd / "tankd.json", {"sim": {"sensor_noise_m": 0.0002}, "loop": {"lock_memory": False}})
    tankd = Tankd(BUILD / "daemon" / "tankd", cfg, wd / "run").start()
    rec = Recorder(tankd.telemetry_socket)
    rec.start()
    mon = Monitor(BUILD / "daemon" / "tank-monitor", cfg, wd / "run", wd / "monitor.log").start()
    prom_port = free_port()
    (wd / "prometheus.yml").write_text(f"""
global:
  scrape_interval: 1s
  scrape_timeout: 900ms
  evaluation_interval: 1s
rule_files:
  - {SOURCE_DIR}/config/prometheus/tankd-alerts.yml
scrape_configs:
  - job_name: tank-monitor
    static_configs:
      - targets: ["127.0.0.1:{mon.port}"]
        labels: {{rig: rig-a}}
""")
    prom = spawn(["prometheus", f"--config.file={wd / 'prometheus.yml'}", f"--storage.tsdb.path={wd / 'data'}",
                  f"--web.listen-address=127.0.0.1:{prom_port}", "--log.level=warn"], wd / "prometheus.log")
    try:
        wait_until(lambda: urllib.request.urlopen(f"http://127.0.0.1:{prom_port}/-/ready", timeout=2).status == 200,
                   30, "Prometheus ready")
        wait_until(lambda: instant(prom_port, 'tank_up{rig="rig-a"} == 1'), 30, "tank_up 1 in Prometheus")
        targets = api(prom_port, "targets")["activeTargets"]
        check(targets and targets[0]["health"] == "up", f"target not healthy: {targets}")
        log(f"Prometheus on {prom_port} scrapes tank-monitor on {mon.port}")

        # 1. The level tracks telemetry: 12 scrapes while the level rises from 0 to the setpoint.
        time.sleep(12)
        level = instant(prom_port, 'tank_level_meters{rig="rig-a"}[30s]')
        stamp = instant(prom_port, 'tank_sample_timestamp_seconds{rig="rig-a"}[30s]')
        check(len(level) == 1 and len(stamp) == 1, f"one series each, got {level} {stamp}")
        walls = {float(ts): float(v) for ts, v in stamp[0]["values"]}
        lines = rec.by_wall()
        pairs = 0
        worst_mm = 0.0
        for ts, v in level[0]["values"]:
            ts = float(ts)
            wall = walls.get(ts)
            check(wall is not None, f"no tank_sample_timestamp_seconds for the scrape at {ts}")
            line = lines.get(round(wall, 6))
            check(line is not None, f"no telemetry line with wall {wall} (scrape at {ts})")
            check(ts - wall <= 3.0, f"scrape at {ts} shows a line {ts - wall:.3f} s old")
            diff_mm = abs(float(v) - line["level_m"]) * 1000
            worst_mm = max(worst_mm, diff_mm)
            check(diff_mm <= 1.0, f"tank_level_meters {v} vs telemetry level_m {line['level_m']}: {diff_mm:.4f} mm")
            pairs += 1
        xs = [float(v) for _, v in level[0]["values"]]
        check(pairs >= 8, f"only {pairs} scraped samples in 30 s at a 1 s scrape interval")
        check(max(xs) - min(xs) > 0.002, f"the level did not move ({min(xs)}..{max(xs)}): the pairing proves little")
        log(f"level: {pairs} scrapes each within {worst_mm:.6f} mm of the telemetry line of their cycle; "
            f"level {min(xs):.4f}..{max(xs):.4f} m")

        # 2. sensor_silence: the state set flips to sensor_timeout and back.
        t0 = time.time()
        tankd.command({"cmd": "inject_fault", "fault": {"type": "sensor_silence", "start_s": 0, "end_s": 3}})
        wait_until(lambda: instant(prom_port, 'tank_safety_state{rig="rig-a",state="sensor_timeout"} == 1'), 20,
                   "tank_safety_state{state=sensor_timeout} 1")
        check(not instant(prom_port, 'tank_safety_state{rig="rig-a",state="running"} == 1'),
              "running and sensor_timeout both 1")
        log(f"state set: sensor_timeout after {time.time() - t0:.1f} s")
        wait_until(lambda: instant(prom_port, 'ALERTS{alertname="TankSensorTimeout",alertstate="firing",rig="rig-a"}'),
                   20, "the TankSensorTimeout alert firing")
        wait_until(lambda: instant(prom_port, 'tank_safety_state{rig="rig-a",state="running"} == 1'), 30,
                   "tank_safety_state{state=running} 1 again")
        check(not instant(prom_port, 'tank_safety_state{rig="rig-a",state="sensor_timeout"} == 1'),
              "sensor_timeout still 1 after running came back")
        log(f"state set: running again after {time.time() - t0:.1f} s; TankSensorTimeout fired")
        time.sleep(3)

        # 3. Counters only rise.
        series = instant(prom_port, '{__name__=~"tank_.*_total",rig="rig-a"}[5m]')
        check(len(series) >= 10, f"only {len(series)} counter series")
        rose = []
        for s in series:
            vals = [float(v) for _, v in s["values"]]
            name = s["metric"]["__name__"] + json.dumps({k: v for k, v in s["metric"].items()
                                                         if k not in ("__name__", "job", "instance", "rig")})
            for a, b in zip(vals, vals[1:]):
                check(b >= a, f"counter {name} fell from {a} to {b}")
            if vals[-1] > vals[0]:
                rose.append(name)
        for must in ("tank_telemetry_lines_total", "tank_loop_cycles_total", "tank_driver_samples_total",
                     "tank_monitor_http_requests_total"):
            check(any(r.startswith(must) for r in rose), f"{must} did not rise: {rose}")
        log(f"{len(series)} counter series, none fell; {len(rose)} rose")
    finally:
        stop(prom)
        rec.close()
    mon.stop()
    tankd.stop()


if __name__ == "__main__":
    main(test)
