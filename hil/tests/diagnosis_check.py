#!/usr/bin/python3
"""Checks the HIL diagnosis matrix (diagnosis_matrix.sh): per case of hil/tests/diagnosis_cases.json, the class
tankd isolated and when, the safety state it took, the flow the pump was told and the true level (tank-plant's
log). Exit 0 when every case passes.

    diagnosis_check.py OUT_DIR CASES_JSON

Plant time p = wall clock - the first LevelSensor frame on the bus (candump) after the plant started; the fault
starts at p = onset_s (docs/control.md#diagnosis gives the goals the cases encode).
"""
import csv
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "support"))
from tankpy.can import LEVEL_SENSOR_ID, read_candump  # noqa: E402
from tankpy.hil import read_events  # noqa: E402
from tankpy.telemetry import read_ndjson  # noqa: E402

HIGH_HIGH_M = 0.6   # safety.level_high_high_m (the shipped default)
MARGIN_S = 0.5      # the plant clock against the bus's first frame, process starts in the guest


def load(d):
    ev = read_events(f"{d}/events.txt")
    t0 = next((t for t, can_id, _ in read_candump(f"{d}/bus.log")
               if can_id == LEVEL_SENSOR_ID and t >= ev["plant_start"] - 1.0), None)
    assert t0 is not None, f"{d}: no LevelSensor frame on the bus"
    tel = read_ndjson(f"{d}/telemetry.ndjson", strict=False)
    with open(f"{d}/plant.csv") as f:
        plant = list(csv.DictReader(f))
    return t0, tel, plant


def fclass(r):
    return (r.get("fault") or {}).get("class")


def flow_zero_from(plant, after):
    """The plant time from which every later PumpCommand asked for flow 0 (None if never)."""
    since = None
    for r in plant:
        if float(r["t"]) < after:
            continue
        zero = r["pump_cmd_flow"] in ("", "0") or float(r["pump_cmd_flow"]) == 0.0
        if zero and since is None:
            since = float(r["t"])
        elif not zero:
            since = None
    return since


def main():
    out = Path(sys.argv[1])
    doc = json.loads(Path(sys.argv[2]).read_text())
    onset = float(doc["onset_s"])
    fails = []
    report = []

    def check(case, ok, what):
        report.append(f"{'ok  ' if ok else 'FAIL'} {case}: {what}")
        if not ok:
            fails.append(case)

    for c in doc["cases"]:
        name, want = c["name"], c["expect"]
        t0, tel, plant = load(out / name)
        after = [r for r in tel if r["wall_s"] - t0 >= onset]
        top = max(float(r["x"]) for r in plant if float(r["t"]) >= onset)
        classes = [fclass(r) for r in after]
        accepted = want.get("class_any_of") or [want["class"]]
        first = next((r["wall_s"] - t0 for r in after if fclass(r) in accepted), None)
        within = want.get("isolate_within_s")
        check(name, first is not None and (within is None or first - onset <= within + MARGIN_S),
              f"class {accepted} at p = {first} (seen: {sorted({k for k in classes if k})})"
              + (f", goal within {within} s of {onset}" if within is not None else ""))
        if "state" in want:
            states = {r["state"] for r in after}
            check(name, want["state"] in states, f"state {want['state']} (states after the onset: {sorted(states)})")
        if "flow_zero_within_s" in want:
            zero = flow_zero_from(plant, onset)
            check(name, zero is not None and zero - onset <= want["flow_zero_within_s"] + MARGIN_S,
                  f"flow 0 from p = {zero} (goal: within {want['flow_zero_within_s']} s of {onset})")
        if "max_level_m" in want:
            check(name, top <= want["max_level_m"], f"true level max {top:.4f} m (bound {want['max_level_m']})")
        if want.get("below_high_high"):
            check(name, top < HIGH_HIGH_M, f"true level max {top:.4f} m (high-high {HIGH_HIGH_M})")
        if want.get("alpha"):
            alpha = next(((r.get("fault") or {}).get("alpha") for r in after if fclass(r) == "pump"), None)
            check(name, alpha is not None, f"alpha {alpha}")
        report.append(f"info {name}: true level max {top:.4f} m after the onset")

    print("\n".join(report))
    if fails:
        print(f"diagnosis_check: FAIL: {sorted(set(fails))}")
        return 1
    print("diagnosis_check: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
