#!/usr/bin/env python3
"""tank-monitor as a process: its command line, what it makes of the lines it
reads (a stand-in telemetry socket sends lines with fields a newer tankd has,
unknown fields, garbage, an over-long line, a refusal), reconnection, and a
scrape of a real tankd that `promtool check metrics` accepts.
Usage: test_process.py BUILD_DIR
"""
import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from tankpy.monitor import Monitor, parse_exposition  # noqa: E402
from tankpy.paths import write_config  # noqa: E402
from tankpy.runner import check, log, main, workdir  # noqa: E402
from tankpy.tankd import Tankd  # noqa: E402
from tankpy.wait import wait_until  # noqa: E402

BUILD = Path(sys.argv[1]).resolve()
MONITOR = BUILD / "daemon" / "tank-monitor"


def run(*args, timeout=10):
    return subprocess.run([str(MONITOR), *map(str, args)], capture_output=True, text=True, timeout=timeout)


def command_line(wd, cfg):
    r = run("--help")
    check(r.returncode == 0 and "--listen" in r.stdout and "--runtime-dir" in r.stdout, f"--help: {r}")
    r = run("--version")
    check(r.returncode == 0 and r.stdout.strip() == "tank-monitor 0.1.0", f"--version: {r}")
    r = run("--bogus")
    check(r.returncode == 2 and "unknown option '--bogus' (options: " in r.stderr and "--listen" in r.stderr and "Try 'tank-monitor --help'" in r.stderr, f"unknown option: {r.returncode} {r.stderr[:200]}")
    r = run("--config", cfg, "--listen", "localhost:80")
    check(r.returncode == 2 and "--listen localhost:80" in r.stderr, f"bad --listen: {r.returncode} {r.stderr}")
    bad = write_config(wd / "bad.json", {"monitor": {"max_clients": 0, "listen": "127.0.0.1:99999"}})
    r = run("--config", bad)
    check(r.returncode == 78 and "monitor.max_clients must be in [1, 256], got 0" in r.stderr
          and "monitor.listen must be HOST:PORT" in r.stderr, f"config error: {r.returncode} {r.stderr}")
    r = run("--config", wd / "missing.json")
    check(r.returncode == 78 and "missing.json" in r.stderr, f"missing config: {r.returncode} {r.stderr}")
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        r = run("--config", cfg, "--runtime-dir", wd, "--listen", f"127.0.0.1:{port}")
        check(r.returncode == 73 and f"cannot listen on 127.0.0.1:{port}" in r.stderr
              and "in use" in r.stderr, f"address in use: {r.returncode} {r.stderr}")
    log("command line: --help, --version, unknown option 2, bad --listen 2, config 78 with key paths, in use 73")


class FakeTelemetry(threading.Thread):
    """A telemetry socket that sends given lines to each client, then keeps it open."""

    def __init__(self, path, lines):
        super().__init__(daemon=True)
        self.path, self.lines = str(path), lines
        self.srv = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        if os.path.exists(self.path):
            os.unlink(self.path)
        self.srv.bind(self.path)
        self.srv.listen(4)
        self.srv.settimeout(0.2)
        self.conns = []
        self.stopping = False

    def run(self):
        while not self.stopping:
            try:
                c, _ = self.srv.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            c.sendall(b"".join(l.encode() + b"\n" for l in self.lines))
            self.conns.append(c)

    def close(self):
        self.stopping = True
        self.join(timeout=3)
        for c in self.conns:
            c.close()
        self.srv.close()
        os.unlink(self.path)


def newer_tankd_lines(wd, cfg):
    run_dir = wd / "fake"
    run_dir.mkdir()
    # A newer tankd's line: a later schema version, fields and an E2E class this monitor does not know.
    newer = {"v": 3, "seq": 7, "cycle": 70, "wall_s": time.time(), "state": "running", "mode": "active_ftc",
             "level_m": 0.401, "setpoint_m": 0.4, "prediction_m": 0.402, "delta_hat_m_s": -0.0015,
             "something_new": {"nested": [1, 2]},
             "fault": {"detected": True, "since_s": 3.5, "lost_flow_m3_s": 2.5e-5, "alpha_apparent": 0.72},
             "driver": {"read": "ok", "samples": 70, "e2e": {"crc": 1, "new_class": 4, "lost_frames": 2},
                        "babble": {"frames": 9}},
             "timing": {"overruns": 1, "latency_us": 80.0, "latency_p99_us": 150.0}}
    lines = ["not json", "x" * 70000, json.dumps(newer)]
    fake = FakeTelemetry(run_dir / "telemetry.sock", lines)
    fake.start()
    mon = Monitor(MONITOR, cfg, run_dir, wd / "monitor-fake.log").start()
    m = wait_until(lambda: (lambda m: m.get("tank_up") == 1 and m)(mon.metrics()), 10, "tank_up 1 from the stand-in")
    expect = {
        "tank_telemetry_schema_version": 3, "tank_fault_detected": 1, "tank_fault_since_seconds": 3.5,
        "tank_delta_hat_meters_per_second": -0.0015, "tank_prediction_meters": 0.402, "tank_level_meters": 0.401,
        "tank_fault_lost_flow_cubic_meters_per_second": 2.5e-5, "tank_fault_alpha_apparent_ratio": 0.72,
        'tank_control_mode{mode="active_ftc"}': 1, 'tank_e2e_errors_total{class="crc"}': 1,
        "tank_e2e_lost_frames_total": 2, "tank_loop_overruns_total": 1,
        "tank_telemetry_invalid_lines_total": 2, "tank_telemetry_lines_total": 1,
    }
    for k, v in expect.items():
        check(m.get(k) == v, f"{k}: expected {v}, got {m.get(k)}")
    unknown = [k for k in m if "new_class" in k or "something_new" in k or "babble_frames" in k]
    check(not unknown, f"fields the monitor does not know were exported: {unknown}")
    log("a newer tankd's fields exported, unknown ones ignored, garbage and a 70 kB line counted as invalid")

    # The socket goes away: tank_up 0 and tankd's values gone; it comes back: reconnected.
    fake.close()
    m = wait_until(lambda: (lambda m: m.get("tank_up") == 0 and m)(mon.metrics()), 10, "tank_up 0")
    check("tank_level_meters" not in m, "tankd's values still exported while down")
    fake = FakeTelemetry(run_dir / "telemetry.sock", [json.dumps(dict(newer, seq=0))])
    fake.start()
    m = wait_until(lambda: (lambda m: m.get("tank_up") == 1 and m)(mon.metrics()), 10, "tank_up 1 again")
    check(m["tank_telemetry_connects_total"] == 2, f"connects {m['tank_telemetry_connects_total']}")
    fake.close()
    # tankd refuses (too many telemetry clients): counted, retried.
    fake = FakeTelemetry(run_dir / "telemetry.sock", ['{"error":"too many telemetry clients (max 1)"}'])
    fake.start()
    wait_until(lambda: mon.metrics().get("tank_telemetry_refusals_total", 0) >= 2, 10, "refusals counted, retried")
    fake.close()
    mon.stop()
    check("tankd refused the telemetry client: too many telemetry clients (max 1)" in mon.log_path.read_text(),
          "the refusal is not in the log")
    log("reconnects after the socket comes back; a refusal is counted, logged and retried")


def real_tankd(wd, cfg):
    tankd = Tankd(BUILD / "daemon" / "tankd", cfg, wd / "run").start()
    mon = Monitor(MONITOR, cfg, wd / "run", wd / "monitor.log").start()
    wait_until(lambda: mon.metrics().get("tank_up") == 1, 10, "tank_up 1")
    time.sleep(1.5)
    status, text = mon.get("/metrics")
    (wd / "scrape.txt").write_text(text)
    r = subprocess.run(["promtool", "check", "metrics"], input=text, capture_output=True, text=True, timeout=30)
    check(r.returncode == 0 and not r.stdout.strip() and not r.stderr.strip(),
          f"promtool check metrics: rc {r.returncode}\n{r.stdout}{r.stderr}")
    m = parse_exposition(text)
    for name in ("tank_level_meters", "tank_setpoint_meters", "tank_flow_cubic_meters_per_second",
                 "tank_u_nom_cubic_meters_per_second", "tank_u_add_cubic_meters_per_second",
                 "tank_v_square_meters", "tank_delta_hat_meters_per_second", "tank_prediction_meters", 'tank_safety_state{state="running"}', 'tank_control_mode{mode="ftc"}',
                 "tank_loop_latency_p99_seconds", "tank_loop_overruns_total", "tank_telemetry_lines_total",
                 "tank_telemetry_age_seconds", "tank_loop_latency_seconds_count", 'tank_e2e_errors_total{class="crc"}',
                 'tank_driver_errors_total{class="io_error"}', 'tank_fault_active{fault="leak"}'):
        check(name in m, f"{name} missing from the scrape")
    check(m['tank_safety_state{state="running"}'] == 1, "not running")
    log(f"real tankd: {len(m)} samples, promtool check metrics clean")
    # tankd restarts: the monitor notices and reconnects by itself.
    tankd.stop()
    wait_until(lambda: mon.metrics().get("tank_up") == 0, 10, "tank_up 0 after tankd stopped")
    tankd.start()
    m = wait_until(lambda: (lambda m: m.get("tank_up") == 1 and m)(mon.metrics()), 15, "tank_up 1 after the restart")
    check(m["tank_telemetry_connects_total"] == 2, f"connects {m['tank_telemetry_connects_total']}")
    t0 = time.monotonic()
    mon.stop()
    check(time.monotonic() - t0 < 5, "SIGTERM took more than 5 s")
    tankd.stop()
    log("tankd restarted: reconnected by itself; SIGTERM stops the monitor with exit 0")


def test():
    wd = workdir("tank-mon-proc.")
    log(f"workdir {wd}")
    cfg = write_config(wd / "tankd.json", {"loop": {"lock_memory": False}})
    command_line(wd, cfg)
    newer_tankd_lines(wd, cfg)
    real_tankd(wd, cfg)


if __name__ == "__main__":
    main(test)
