#!/usr/bin/python3
"""Checks the HIL diagnosis matrix (diagnosis_matrix.sh): per case, the class tankd isolated and when, the
safety state it took, the flow the pump was told and the true level (tank-plant's log). Exit 0 when every
case passes.

Plant time p = wall clock - the first LevelSensor frame on the bus (candump) after the plant started; the
fault starts at p = 15 s. Goals (docs/control.md#diagnosis): for a sensor that sticks or jumps to 0 the true
level never above the setpoint + 20 mm nor at high-high, the pump told flow 0 within 5 s of a flatline and 2 s
of a jump; a low drift reported (class leak: one level sensor cannot tell it from a leak) and the true level
never at high-high; a dead or stuck pump isolated as `pump` within tau + 5 s (tau = 0 here).
"""
import csv
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "support"))
from tankpy.can import LEVEL_SENSOR_ID, read_candump  # noqa: E402
from tankpy.hil import read_events  # noqa: E402
from tankpy.telemetry import read_ndjson  # noqa: E402

ONSET_S = 15.0
SETPOINT_M = 0.4
HIGH_HIGH_M = 0.6
MARGIN_S = 0.5  # the plant clock against the bus's first frame, process starts in the guest


def load(d):
    ev = read_events(f"{d}/events.txt")
    t0 = next((t for t, can_id, _ in read_candump(f"{d}/bus.log")
               if can_id == LEVEL_SENSOR_ID and t >= ev["plant_start"] - 1.0), None)
    assert t0 is not None, f"{d}: no LevelSensor frame on the bus"
    tel = read_ndjson(f"{d}/telemetry.ndjson", strict=False)
    with open(f"{d}/plant.csv") as f:
        plant = [{k: v for k, v in r.items()} for r in csv.DictReader(f)]
    return t0, tel, plant


def first(tel, t0, pred, after=ONSET_S):
    for r in tel:
        p = r["wall_s"] - t0
        if p >= after and pred(r):
            return p
    return None


def fclass(r):
    return (r.get("fault") or {}).get("class")


def plant_after(plant, after=ONSET_S):
    return [r for r in plant if float(r["t"]) >= after]


def flow_zero_from(plant, after=ONSET_S):
    """The plant time from which every later PumpCommand asked for flow 0 (None if never)."""
    rows = plant_after(plant, after)
    since = None
    for r in rows:
        zero = r["pump_cmd_flow"] in ("", "0") or float(r["pump_cmd_flow"]) == 0.0
        if zero and since is None:
            since = float(r["t"])
        elif not zero:
            since = None
    return since


def main():
    out = Path(sys.argv[1])
    fails = []
    report = []

    def check(case, ok, what):
        report.append(f"{'ok  ' if ok else 'FAIL'} {case}: {what}")
        if not ok:
            fails.append(case)

    for case, kind in (("sensor_stuck", "flatline"), ("sensor_zero", "jump")):
        t0, tel, plant = load(out / case)
        top = max(float(r["x"]) for r in plant_after(plant))
        zero = flow_zero_from(plant)
        isolated = first(tel, t0, lambda r: fclass(r) == "sensor")
        check(case, isolated is not None, f"class sensor at p = {isolated}")
        states = {r["state"] for r in tel if r["wall_s"] - t0 >= ONSET_S}
        check(case, f"sensor_{kind}" in states, f"state sensor_{kind} (states after the onset: {sorted(states)})")
        limit = 5.0 if kind == "flatline" else 2.0
        check(case, zero is not None and zero - ONSET_S <= limit + MARGIN_S,
              f"flow 0 from p = {zero} (goal: within {limit} s of {ONSET_S})")
        check(case, top <= SETPOINT_M + 0.020 and top < HIGH_HIGH_M, f"true level max {top:.4f} m after the onset")

    t0, tel, plant = load(out / "sensor_drift_low")
    top = max(float(r["x"]) for r in plant_after(plant))
    classes = {fclass(r) for r in tel if r["wall_s"] - t0 >= ONSET_S}
    check("sensor_drift_low", bool(classes & {"leak", "sensor"}), f"reported as {sorted(c for c in classes if c)}")
    check("sensor_drift_low", top < HIGH_HIGH_M, f"true level max {top:.4f} m (high-high {HIGH_HIGH_M})")
    limit_at = first(tel, t0, lambda r: r["state"] == "accommodation_limit")
    check("sensor_drift_low", limit_at is not None, f"accommodation_limit at p = {limit_at}")

    for case in ("pump_dead", "pump_stuck"):
        t0, tel, plant = load(out / case)
        isolated = first(tel, t0, lambda r: fclass(r) == "pump")
        check(case, isolated is not None and isolated - ONSET_S <= 5.0 + MARGIN_S,
              f"class pump at p = {isolated} (goal: within 5 s of {ONSET_S})")
        alpha = next(((r.get("fault") or {}).get("alpha") for r in tel
                      if r["wall_s"] - t0 >= ONSET_S and fclass(r) == "pump"), None)
        check(case, alpha is not None, f"alpha {alpha}")
        top = max(float(r["x"]) for r in plant_after(plant))
        report.append(f"info {case}: true level max {top:.4f} m (figure only: a stuck pump fills whatever it is told)")

    print("\n".join(report))
    if fails:
        print(f"diagnosis_check: FAIL: {sorted(set(fails))}")
        return 1
    print("diagnosis_check: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
