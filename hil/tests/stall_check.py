#!/usr/bin/python3
"""Checks the HIL stall test's recordings (stall.sh).

Each SIGSTOP of tankd (1.5 s, 4 s) while it holds the setpoint with no fault:
- no false alarm: from 0.5 s before the stop to 15 s after the resume, no telemetry line with a fault detected
  or isolated, a sensor check other than ok, babbling, or a fault state other than sensor_timeout (its samples
  are truly old after a stall: that is no fault);
- the true level (tank-plant's log) overshoots the setpoint by at most 2 mm after the resume;
- 15 s after the resume it is within 2 mm of the setpoint.
The SIGABRT: tankd died of it (status 134); it was pumping (the last PumpCommand before the signal has a flow),
and the last one on the bus came after the signal, valid, flow 0, disabled, flagged safe and in mode 0, which
only the last gasp sends here (the loop sends mode ftc).

Times: wall clock. Plant rows are placed at t0 + t, t0 the first LevelSensor frame on the bus after the
plant's start (as in fault_matrix_check.py). Prints one row per check and the figures; exit 0 when all pass.
"""
import csv
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "support"))
from tankpy.can import LEVEL_SENSOR_ID, PUMP_COMMAND_ID, crc_ok, read_candump  # noqa: E402
from tankpy.hil import read_events  # noqa: E402
from tankpy.telemetry import read_ndjson  # noqa: E402
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import tank_names  # noqa: E402  (generated from the C++ tables)

OVERSHOOT_M = 0.002
SETTLED_M = 0.002
AFTER_S = 15.0
STALLS = ("1.5", "4")


def false_alarm(r):
    f = r.get("fault") or {}
    why = []
    if f.get("detected"):
        why.append("fault.detected")
    if f.get("class") not in (None, "none"):
        why.append(f"fault.class {f.get('class')}")
    if f.get("sensor_check") not in (None, "ok"):
        why.append(f"fault.sensor_check {f.get('sensor_check')}")
    if (r.get("driver") or {}).get("babbling"):
        why.append("driver.babbling")
    # A fault state but the one that says the samples are old (true after a stall).
    if r.get("state") in tank_names.SAFETY_FAULT_STATES and r.get("state") != "sensor_timeout":
        why.append(f"state {r.get('state')}")
    return why


def main():
    out = sys.argv[1]
    ev = read_events(f"{out}/events.txt")
    status = int(ev["tankd_status"]) if "tankd_status" in ev else None
    tel = read_ndjson(f"{out}/telemetry.ndjson", strict=False)
    bus = read_candump(f"{out}/bus.log")
    t0 = next((t for t, can_id, _ in bus if can_id == LEVEL_SENSOR_ID and t >= ev["plant_start"] - 1.0), None)
    assert t0 is not None, "no LevelSensor frame on the bus"
    with open(f"{out}/plant.csv") as f:
        plant = [(t0 + float(r["t"]), float(r["x"])) for r in csv.DictReader(f)]
    setpoints = {r["setpoint_m"] for r in tel if r.get("setpoint_m") is not None}
    assert len(setpoints) == 1, f"one setpoint expected, telemetry has {sorted(setpoints)}"
    sp = setpoints.pop()

    rows = []

    def row(name, ok, detail):
        rows.append((name, ok, detail))

    before = [x for t, x in plant if ev["stop_1.5"] - 5.0 <= t < ev["stop_1.5"]]
    print(f"setpoint {sp:.4f} m; before the stalls, |x - setpoint| <= {max(abs(x - sp) for x in before) * 1e3:.2f} mm")
    for s in STALLS:
        stop, cont = ev[f"stop_{s}"], ev[f"cont_{s}"]
        alarms = [(r["wall_s"], why) for r in tel if stop - 0.5 <= r["wall_s"] < cont + AFTER_S
                  for why in [false_alarm(r)] if why]
        detail = "none" if not alarms else (f"{len(alarms)} lines, the first at +{alarms[0][0] - cont:.2f} s after "
                                            f"the resume: {', '.join(alarms[0][1])}")
        row(f"stall {s} s: no false alarm", not alarms, detail)
        states = sorted({r["state"] for r in tel if cont <= r["wall_s"] < cont + AFTER_S})
        after = [(t, x) for t, x in plant if cont <= t < cont + AFTER_S]
        assert after, f"no plant rows after the {s} s stall"
        dip = min(x for t, x in plant if stop <= t < cont + AFTER_S) - sp
        over = max(x for _, x in after) - sp
        row(f"stall {s} s: overshoot <= {OVERSHOOT_M * 1e3:.0f} mm", over <= OVERSHOOT_M,
            f"overshoot {over * 1e3:.2f} mm, dip {dip * 1e3:.1f} mm (states after the resume: {', '.join(states)})")
        end = [x for t, x in plant if cont + AFTER_S - 0.2 <= t < cont + AFTER_S + 0.2]
        assert end, f"no plant rows {AFTER_S} s after the {s} s stall"
        err = max(abs(x - sp) for x in end)
        row(f"stall {s} s: within {SETTLED_M * 1e3:.0f} mm {AFTER_S:.0f} s after", err <= SETTLED_M,
            f"|x - setpoint| {err * 1e3:.2f} mm")

    row("SIGABRT ends tankd (status 134)", status == 134, f"status {status}")
    cmds = [(t, d) for t, can_id, d in bus if can_id == PUMP_COMMAND_ID and d is not None and len(d) == 8]
    last = cmds[-1] if cmds else None
    prior = [d for t, d in cmds if t < ev["abort"]]
    flowing = bool(prior) and int.from_bytes(prior[-1][0:4], "little") > 0
    # The loop sends mode ftc (1) here; the last gasp sends mode 0: the frame is the handler's, not the loop's.
    ok = (last is not None and last[0] >= ev["abort"] and crc_ok("pump_command", last[1]) and flowing
          and int.from_bytes(last[1][0:4], "little") == 0 and last[1][4] == 0x08)
    detail = ("no PumpCommand" if last is None else
              f"before the signal {prior[-1].hex() if prior else 'none'}, last {last[1].hex()} at "
              f"+{(last[0] - ev['abort']) * 1e3:.1f} ms after it (the event is read just before kill)")
    row("SIGABRT while pumping: the last PumpCommand is the last gasp's (flow 0, disabled, safe)", ok, detail)

    width = max(len(r[0]) for r in rows)
    for name, ok, detail in rows:
        print(f"{'PASS' if ok else 'FAIL'}  {name:<{width}}  {detail}")
    return 0 if all(ok for _, ok, _ in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
