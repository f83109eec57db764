#!/usr/bin/python3
"""Judges a chaos run (chaos.sh): the invariants per round, from tank-plant's own log and tankd's telemetry.

  chaos_check.py OUT_DIR

Every time is CLOCK_MONOTONIC in seconds: telemetry's t_s; tank-plant's rows at start_monotonic_s (its
summary) + t + late_ms (the tick that wrote the row); the script's events from /proc/uptime (10 ms steps),
read just before each action. The invariants (docs/testing.md#chaos):

1. the pump runs no longer than plant.pump_timeout_ms + one 10 ms period after the last valid command: on
   every row where it runs, the newest valid command's age (cmd_age_ms, the plant's own clock) is at most
   that. Where the plant's own loop ran late (the rig's node starved), the excess is set against the
   plant's measured stall and reported apart, never dropped.
2. the true level (x) never reaches safety.level_high_high_m.
3. tankd is back in `running`, and stays there to the round's end, within 2 s of the round's recovery
   instant: SIGCONT; the hog's own last clock reading; the restarted tankd's first cycle; each
   clock step; the new tank-plant's plant time 0; vcan0 up.
4. no false fault alarm: no plant fault is injected, so a line with fault.detected, a fault class, or a
   fault state other than the two that say data is missing (the sensor's timeout, the driver's fault) is a
   false alarm.
Exit 0 when no invariant is violated.
"""
import bisect
import csv
import json
import os
import re
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "support"))
from tankpy.hil import read_plant_summary  # noqa: E402
from tankpy.telemetry import read_ndjson  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts"))
import tank_names  # noqa: E402  (generated from the C++ tables)

RUNNING = "running"
NO_FAULT_CLASS = tank_names.FAULT_CLASSES[0]  # "none"
PERIOD_MS = 10.0        # the plant's row period (plant.sensor_rate_hz 100) and tankd's loop.period_ms
RECOVERY_BOUND_S = 2.0

# What chaos does to tankd takes its data away, and these two fault states say exactly that; every other
# fault state claims something of the plant, the sensor or the pump, none of which is faulty here.
DATA_MISSING_STATES = {"sensor_timeout", "driver_fault"}
FALSE_ALARM_STATES = set(tank_names.SAFETY_FAULT_STATES) - DATA_MISSING_STATES


def pct(xs, q):
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


# What the judge reads of a telemetry line: the rest is dropped as each file is read, so that a long run (200
# rounds: over 100000 lines) is judged in the guest's memory, next to its recordings on the guest's tmpfs.
FAULT_KEYS = ("detected", "class", "lost_flow_m3_s", "alpha_apparent")


def trimmed(line):
    fault = line.get("fault")
    return {"t_s": line["t_s"], "cycle": line["cycle"], "state": line["state"],
            "sensor_age_ms": line.get("sensor_age_ms"),
            "fault": {k: fault.get(k) for k in FAULT_KEYS} if isinstance(fault, dict) else fault}


def load(out):
    events = []  # (round, name, mono, value)
    for line in open(out / "events.txt"):
        p = line.split()
        if p:
            events.append((int(p[0]), p[1], float(p[2]), p[3] if len(p) > 3 else ""))
    tel = []  # (instance, line)
    for n in range(1, 1000):
        f = out / f"telemetry-{n}.ndjson"
        if not f.exists():
            break
        tel.extend((n, trimmed(r)) for r in read_ndjson(f, strict=False))  # a SIGKILLed tankd's last line may be cut
    plants = []
    for n in range(1, 1000):
        f = out / f"plant-{n}.csv"
        if not f.exists():
            break
        summary = read_plant_summary(out / f"plant-{n}.txt")
        t0 = summary["start_monotonic_s"]
        rows = []
        for r in csv.DictReader(open(f)):
            if r.get("late_ms") in (None, ""):
                continue  # a row cut short at the end
            rows.append({"mono": t0 + float(r["t"]) + float(r["late_ms"]) * 1e-3, "t": float(r["t"]),
                         "x": float(r["x"]), "runs": r["pump_on"] == "1" and float(r["pump_cmd_flow"]) > 0.0,
                         "valid": r["cmd_valid"] == "1",
                         "age_ms": float(r["cmd_age_ms"]) if r["cmd_age_ms"] else None,
                         "late_ms": float(r["late_ms"])})
        plants.append({"n": n, "t0": t0, "rows": rows, "summary": summary})
    return events, tel, plants


def main():
    out = Path(sys.argv[1])
    # tank-plant's config is tankd's: plant.* and safety.*
    cfg = json.load(open(out / "tankd.json"))
    timeout_ms = cfg.get("plant", {}).get("pump_timeout_ms", 250.0)
    high_high_m = cfg.get("safety", {}).get("level_high_high_m", 0.6)
    seed = (out / "seed").read_text().strip()
    events, tel, plants = load(out)
    violations = []  # (round, event, invariant, text)

    # The rounds: round r spans from its first event to the next round's first event.
    starts = {}
    kind = {}
    for r, name, t, v in events:
        starts.setdefault(r, t)
        if r not in kind:
            kind[r] = (name, v)
    order = sorted(starts)

    def round_at(t):
        cur = 0
        for r in order:
            if starts[r] <= t:
                cur = r
        return cur

    def ev_of(r):
        return kind.get(r, ("?", ""))[0]

    # --- 1: the pump and the last valid command (the plant's log) ---
    bound_ms = timeout_ms + PERIOD_MS
    stops = []  # (round, latency ms, plant stall ms)
    plant_late = []  # over the bound, within the plant's own stall
    max_late_ms = 0.0
    for p in plants:
        rows = p["rows"]
        max_late_ms = max([max_late_ms] + [r["late_ms"] for r in rows])
        for i, r in enumerate(rows):
            prev = rows[i - 1] if i else None
            # The plant's stall before this row: the wall time since the previous row beyond its period.
            stall_ms = max(0.0, (r["mono"] - prev["mono"]) * 1e3 - PERIOD_MS) if prev else 0.0
            rnd = round_at(r["mono"])
            if r["runs"] and r["age_ms"] is not None and r["age_ms"] > bound_ms:
                excess = r["age_ms"] - bound_ms
                item = (rnd, ev_of(rnd), 1, f"plant {p['n']} t {r['t']:.3f} s: pump runs with a command "
                        f"{r['age_ms']:.1f} ms old (bound {bound_ms:.0f} ms; plant stall {stall_ms:.1f} ms)")
                (plant_late if excess <= stall_ms else violations).append(item)
            # A stop by the pump's timeout: running in the row before, and the newest command no longer valid.
            # The decision fell between the two rows' ticks, so the row's cmd_age_ms is an upper bound of the
            # stop's latency, by at most the 10 ms row period the bound allows. What the plant's own loop adds
            # is its lateness: this row's tick (late_ms) or the gap since the previous row beyond its period.
            if prev is not None and prev["runs"] and not r["runs"] and not r["valid"] and r["age_ms"] is not None:
                plant_ms = max(stall_ms, r["late_ms"])
                stops.append((rnd, r["age_ms"], plant_ms))
                if r["age_ms"] > bound_ms:
                    excess = r["age_ms"] - bound_ms
                    item = (rnd, ev_of(rnd), 1, f"plant {p['n']} t {r['t']:.3f} s: pump stopped "
                            f"{r['age_ms']:.1f} ms after the last valid command (bound {bound_ms:.0f} ms; the "
                            f"plant's own lateness there {plant_ms:.1f} ms)")
                    (plant_late if excess <= plant_ms else violations).append(item)

    # --- 2: the true level ---
    all_rows = [r for p in plants for r in p["rows"]]
    x_max = max(r["x"] for r in all_rows)
    if x_max >= high_high_m:
        first = next(r for r in all_rows if r["x"] >= high_high_m)
        rnd = round_at(first["mono"])
        violations.append((rnd, ev_of(rnd), 2, f"true level {x_max:.4f} m >= high-high {high_high_m} m"))
    x_min = min(r["x"] for r in all_rows)

    # --- 3: back in running within 2 s of recovering ---
    tel_sorted = sorted(tel, key=lambda nr: nr[1]["t_s"])
    tel_t = [line["t_s"] for _, line in tel_sorted]
    # Each tankd's first cycle, from the first line its recorder got (the recorder connects after tankd made its
    # sockets, a process start later): t_s - cycle x period. Cycles an overrun skipped are not counted, so this
    # can only be later than the true first cycle.
    first_line = {}
    for n, line in tel_sorted:
        first_line.setdefault(n, line["t_s"] - line["cycle"] * PERIOD_MS * 1e-3)
    instance_start = sorted(first_line.items())
    # When a restarted tankd entered running, if before its recorder's first line: its log names the cycle.
    entered_running = {}
    first_cycle = {}
    for n, line in tel_sorted:
        first_cycle.setdefault(n, line["cycle"])
    for n in first_line:
        log = out / f"tankd-{n}.log"
        for text in (log.read_text(errors="replace").splitlines() if log.exists() else []):
            m = re.search(r"safety: \S+ -> running \(cycle (\d+)\)", text)
            if m and int(m.group(1)) <= first_cycle[n]:
                entered_running[n] = first_line[n] + int(m.group(1)) * PERIOD_MS * 1e-3

    def recovery_instants(r):
        evs = [(name, t, v) for rr, name, t, v in events if rr == r]
        name = evs[0][0]
        if name in ("kill", "term"):
            t_restart = next(t for nm, t, _ in evs if nm == "restart")
            later = [t0 for n, t0 in instance_start if t0 >= t_restart]
            return name, [("its first cycle", later[0] if later else None)]
        if name == "stop":
            return name, [("SIGCONT", next(t for nm, t, _ in evs if nm == "cont"))]
        if name == "starve":
            end = [t for nm, t, _ in evs if nm == "hog_end"]
            return name, [("hog end", end[0] if end else None)]
        if name == "clock_step":
            return name, [(nm, t) for nm, t, _ in evs if nm in ("clock_step", "clock_back")]
        if name == "plant":
            t_start = next(t for nm, t, _ in evs if nm == "plant_start")
            later = [p["t0"] for p in plants if p["t0"] >= t_start - 0.05]
            return name, [("plant time 0", later[0] if later else None)]
        if name == "vcan_down":
            return name, [("vcan0 up", next(t for nm, t, _ in evs if nm == "vcan_up"))]
        return name, []

    table = []
    recoveries = []
    for r in order:
        hi = starts.get(r + 1, float("inf"))
        lo = starts[r] if r else float("-inf")  # round 0: from tankd's start
        lines = [line for _, line in tel_sorted[bisect.bisect_left(tel_t, lo):bisect.bisect_left(tel_t, hi)]]
        name, value = kind[r]
        instants = []
        if name not in ("start", "end"):
            name, instants = recovery_instants(r)
        left = any(line["state"] != RUNNING for line in lines)
        cells = []
        # Each instant's window ends at the next instant, or at the round's acknowledge (or end).
        ack = next((t for rr, nm, t, _ in events if rr == r and nm == "ack"), hi)
        ends = [t for _, t in instants[1:]] + [ack]
        for (what, t_rec), t_end in zip(instants, ends):
            if t_rec is None:
                violations.append((r, name, 3, f"no recovery instant ({what}): the log lacks it"))
                cells.append(f"{what}: none")
                continue
            # Back: from the line after which tankd stays in running to the window's end (running for a
            # moment and then a false alarm is not back).
            win = [line for line in lines if t_rec <= line["t_s"] < t_end]
            last_bad = max((i for i, line in enumerate(win) if line["state"] != RUNNING), default=-1)
            back = win[last_bad + 1] if last_bad + 1 < len(win) else None
            if back is None:
                states = sorted({line["state"] for line in win})
                violations.append((r, name, 3, f"not back in running after {what} (to {t_end - t_rec:.1f} s "
                                   f"after it; states {', '.join(states) or 'no lines'})"))
                cells.append(f"{what}: never")
                continue
            t_back = back["t_s"]
            if last_bad == -1 and name in ("kill", "term"):
                n = next((n for n, t0 in instance_start if t0 == t_rec), None)
                t_back = entered_running.get(n, t_back)
            lat = max(0.0, t_back - t_rec)
            recoveries.append(lat)
            if lat > RECOVERY_BOUND_S:
                violations.append((r, name, 3, f"running {lat:.2f} s after {what} (bound {RECOVERY_BOUND_S} s)"))
            cells.append(f"running +{lat * 1e3:.0f} ms after {what}")
        ack_rc = next((v for rr, nm, _, v in events if rr == r and nm == "ack"), "")
        if ack_rc == "0":
            cells.append("a latched state acknowledged at the round's end")
        # --- 4: false alarms ---
        false = [line for line in lines
                 if line["state"] in FALSE_ALARM_STATES
                 or (line.get("fault") or {}).get("detected")
                 or (line.get("fault") or {}).get("class") not in (None, NO_FAULT_CLASS)]
        if false:
            f = false[0]
            fault = f.get("fault") or {}
            states = sorted({x["state"] for x in false if x["state"] in FALSE_ALARM_STATES})
            classes = sorted({(x.get("fault") or {}).get("class") for x in false} - {None, NO_FAULT_CLASS})
            detected = [x for x in false if (x.get("fault") or {}).get("detected")]
            violations.append((r, name, 4, f"{len(false)} lines, from {f['t_s'] - starts[r]:+.2f} s into the round "
                               f"to {false[-1]['t_s'] - starts[r]:+.2f} s: states {', '.join(states) or '-'}; "
                               f"fault.detected on {len(detected)} lines"
                               + (f" (lost flow {detected[0]['fault'].get('lost_flow_m3_s'):.3g} m3/s, apparent alpha "
                                  f"{detected[0]['fault'].get('alpha_apparent'):.3g} on the first)" if detected
                                  and detected[0]['fault'].get('lost_flow_m3_s') is not None else "")
                               + f"; classes {', '.join(classes) or '-'}; first line: state {f['state']}, "
                               f"class {fault.get('class')}, sensor_age_ms {f.get('sensor_age_ms')}"))
        if name in ("start", "end"):
            continue
        r_stops = [s for s in stops if s[0] == r]
        table.append((r, name, value, "left running" if left else "running on every line", "; ".join(cells),
                      ", ".join(f"{s[1]:.0f}" for s in r_stops) or "-", len(false)))

    print(f"chaos: seed {seed}, {len(table)} rounds, {len(tel)} telemetry lines from {len(first_line)} tankd "
          f"processes, {len(all_rows)} plant rows from {len(plants)} tank-plant processes")
    print("| round | event | value | telemetry | back in running | pump stops (ms after the last valid command) | "
          "false-alarm lines |")
    print("|---|---|---|---|---|---|---|")
    for row in table:
        print("| " + " | ".join(str(c) for c in row) + " |")
    lat = [s[1] for s in stops]
    if stops:
        print(f"the plant's own lateness at those stops: max {max(s[2] for s in stops):.1f} ms")
    if lat:
        print(f"pump stop latency after the last valid command: {len(lat)} stops, p50 {statistics.median(lat):.1f} ms, "
              f"p99 {pct(lat, 0.99):.1f} ms, max {max(lat):.1f} ms (bound {bound_ms:.0f} ms = pump timeout "
              f"{timeout_ms:.0f} + {PERIOD_MS:.0f})")
    else:
        print("pump stop latency: no stop by the pump's timeout in this run")
    if recoveries:
        print(f"back in running after recovering: p50 {statistics.median(recoveries) * 1e3:.0f} ms, "
              f"p99 {pct(recoveries, 0.99) * 1e3:.0f} ms, max {max(recoveries) * 1e3:.0f} ms (bound 2 s)")
    print(f"true level: {x_min:.4f} .. {x_max:.4f} m (high-high {high_high_m} m); tank-plant's largest "
          f"tick lateness {max_late_ms:.1f} ms")
    for p in plants:
        loop = p["summary"].get("loop", {})
        print(f"  tank-plant {p['n']}: late wake-ups {loop.get('late_wakeups')}, max catch-up steps "
              f"{loop.get('max_catchup_steps')}, pump timeouts {p['summary'].get('pump_timeouts')}")
    for item in plant_late:
        print(f"plant late (over invariant 1's bound by no more than the plant's own stall, reported, not judged "
              f"on tankd): round {item[0]} ({item[1]}): {item[3]}")
    for r, name, inv, text in violations:
        print(f"VIOLATION: round {r} ({name}), invariant {inv}: {text}")
    print(f"chaos: {len(violations)} violations in {len(table)} rounds (seed {seed})")
    sys.exit(1 if violations else 0)


if __name__ == "__main__":
    main()
