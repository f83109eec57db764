#!/usr/bin/python3
"""Print a markdown table of tank-sim metrics, one row per scenario and law (nominal, FTC, active FTC).

    /usr/bin/python3 hil/scripts/metrics_table.py RUNS_DIR

Reads RUNS_DIR/SCENARIO.MODE.json (MODE: each law of tank_names.CONTROL_MODES), the
metrics line tank-sim prints, as written by hil/scripts/run_scenarios.sh.
Errors are shown in mm, IAE in mm*s, times in s. "n/a" means tank-sim reported
null (no fault in the scenario, never detected, or the level never reached
90 %); "-" means that run's file is missing. Exits 1 if RUNS_DIR holds no
metrics at all or a file is malformed.
"""

import glob
import json
import math
import os
import sys

import tank_names  # hil/scripts, generated from the C++ tables

MODES = tank_names.CONTROL_MODES
KNOWN = ["fault-free", "loe20-leak", "loe30-leak", "loe40-leak", "additive-periodic", "loe30-leak-transport1s",
         "loe30-leak-transport2s", "loe30-leak-transport4s", "loe30-leak-transport8s", "loe30-leak-persistent",
         "loe30-leak-outlet+10pct"]
MISSING = "-"
NULL = "n/a"


def load(runs_dir):
    runs = {}
    for path in sorted(glob.glob(os.path.join(runs_dir, "*.json"))):
        base = os.path.basename(path)[: -len(".json")]
        scenario, dot, mode = base.rpartition(".")
        if not dot or mode not in MODES:
            continue
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read().strip()
            metrics = json.loads(text.splitlines()[-1]) if text else None
        except (OSError, ValueError) as e:
            raise SystemExit(f"metrics_table.py: error: {path}: {e}")
        if not isinstance(metrics, dict):
            raise SystemExit(f"metrics_table.py: error: {path}: expected one JSON object (tank-sim's metrics line)")
        runs.setdefault(scenario, {})[mode] = metrics
    return runs


def value(runs, scenario, mode, key):
    m = runs.get(scenario, {}).get(mode)
    if m is None:
        return MISSING
    v = m.get(key)
    if v is None:
        return NULL
    if not isinstance(v, (int, float)) or not math.isfinite(v):
        return NULL
    return float(v)


def fmt(v, scale=1.0, spec=".2f"):
    return v if isinstance(v, str) else format(v * scale, spec)


def fmt_small_mm(v):
    """Steady-state errors are tiny: 3 significant digits, scientific below 0.01 mm."""
    if isinstance(v, str):
        return v
    mm = v * 1e3
    return f"{mm:.3f}" if mm == 0.0 or abs(mm) >= 0.01 else f"{mm:.2e}"


def ratio(a, b):
    if isinstance(a, str) or isinstance(b, str) or b == 0.0:
        return NULL if MISSING not in (a, b) else MISSING
    return f"{a / b:.3f}"


def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip(), file=sys.stderr if len(argv) != 2 else sys.stdout)
        return 2 if len(argv) != 2 else 0
    runs_dir = argv[1]
    if not os.path.isdir(runs_dir):
        print(f"metrics_table.py: error: {runs_dir}: no such directory", file=sys.stderr)
        return 1
    runs = load(runs_dir)
    if not runs:
        print(f"metrics_table.py: error: no SCENARIO.{{{','.join(MODES)}}}.json files in {runs_dir} "
              "(run hil/scripts/run_scenarios.sh TANK_SIM RUNS_DIR first)", file=sys.stderr)
        return 1
    order = [s for s in KNOWN if s in runs] + sorted(s for s in runs if s not in KNOWN)

    header = ["scenario", "law", "max err fault [mm]", "x nominal", "IAE fault [mm s]", "e_ss [mm]",
              "overshoot [mm]", "saturated [s]", "detected [s]", "rise90 [s]"]
    rows = []
    for s in order:
        e_nom = value(runs, s, "nominal", "max_abs_error_fault_m")
        for mode in MODES:
            if mode not in runs[s]:
                continue
            e = value(runs, s, mode, "max_abs_error_fault_m")
            rows.append([s, mode, fmt(e, 1e3), ratio(e, e_nom),
                         fmt(value(runs, s, mode, "iae_fault"), 1e3),
                         fmt_small_mm(value(runs, s, mode, "steady_state_error_m")),
                         fmt(value(runs, s, mode, "overshoot_m"), 1e3),
                         fmt(value(runs, s, mode, "saturated_s"), spec=".1f"),
                         fmt(value(runs, s, mode, "fault_detected_s"), spec=".3f"),
                         fmt(value(runs, s, mode, "rise_time_90_s"), spec=".3f")])

    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]

    def line(cells):
        return "| " + " | ".join(c.ljust(w) if i < 2 else c.rjust(w)
                                 for i, (c, w) in enumerate(zip(cells, widths))) + " |"

    print(line(header))
    print("|" + "|".join(("-" * (w + 1) + ":") if i > 1 else ("-" * (w + 2)) for i, w in enumerate(widths)) + "|")
    for r in rows:
        print(line(r))
    print()
    print("max err fault: max abs(x_ref - x) from the first fault's start to 30 s after the last fault's end; "
          "x nominal: that over the nominal law's; IAE fault: integral of abs(e) dt over the same window;")
    print("e_ss: mean abs(e) over the last 10 s; overshoot: max(x - x_ref) before the first fault; saturated: time "
          "with the pump command clamped; detected: first time the controller's fault detector fired (it runs in "
          "every law);")
    print("rise90: first time x reaches 90 % of the step; n/a: not defined for that run; -: run missing.")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
