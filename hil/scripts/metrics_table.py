#!/usr/bin/python3
"""Print a markdown table of tank-sim metrics, one row per scenario and law (nominal, FTC, active FTC).

    /usr/bin/python3 hil/scripts/metrics_table.py [--scenarios DIR] RUNS_DIR

Reads RUNS_DIR/SCENARIO.MODE.json (MODE: each law of tank_names.CONTROL_MODES), the
metrics line tank-sim prints, as written by hil/scripts/run_scenarios.sh, in the
order of RUNS_DIR/scenarios.txt (the order run_scenarios.sh ran them; scenarios
not in it follow, sorted). The isolation latency is measured from the first
fault's start in the scenario file (--scenarios, default: config/scenarios of
this repository).
Errors are shown in mm, IAE in mm*s, times in s. "n/a" means tank-sim reported
null (no fault in the scenario, never detected, never isolated, or the level never
reached 90 %); "-" means that run's file is missing. Exits 1 if RUNS_DIR holds no
metrics at all or a file is malformed.
"""

import argparse
import glob
import json
import math
import os
import sys

import tank_names  # hil/scripts, generated from the C++ tables
from scenario_file import InputError, Scenario

MODES = tank_names.CONTROL_MODES
ORDER_FILE = "scenarios.txt"  # written by run_scenarios.sh
MISSING = "-"
NULL = "n/a"
TEXT_COLUMNS = (0, 1, 10)  # left-aligned: scenario, law, class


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


def run_order(runs_dir, runs):
    """The scenarios in run_scenarios.sh's order, then any others, sorted."""
    try:
        with open(os.path.join(runs_dir, ORDER_FILE), encoding="utf-8") as f:
            listed = [line.strip() for line in f if line.strip()]
    except FileNotFoundError:
        listed = []
    except OSError as e:
        raise SystemExit(f"metrics_table.py: error: {os.path.join(runs_dir, ORDER_FILE)}: {e}")
    order = [s for s in dict.fromkeys(listed) if s in runs]
    return order + sorted(s for s in runs if s not in order)


def isolation_latency(runs, scenario, mode, first_fault_s):
    """fault_isolated_s minus the first fault's start: how long the diagnosis took to name the fault."""
    t = value(runs, scenario, mode, "fault_isolated_s")
    if isinstance(t, str) or first_fault_s is None:
        return t if isinstance(t, str) else NULL
    return t - first_fault_s


def text(runs, scenario, mode, key):
    m = runs.get(scenario, {}).get(mode)
    if m is None:
        return MISSING
    v = m.get(key)
    return v if isinstance(v, str) and v else NULL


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
    here = os.path.dirname(os.path.abspath(__file__))
    p = argparse.ArgumentParser(prog="metrics_table.py", description=__doc__.split("\n\n")[0])
    p.add_argument("runs_dir", metavar="RUNS_DIR", help="directory with SCENARIO.MODE.json files")
    p.add_argument("--scenarios", default=os.path.normpath(os.path.join(here, "..", "..", "config", "scenarios")),
                   help="scenario JSON directory, for the first fault's start (default: %(default)s)")
    args = p.parse_args(argv[1:])
    runs_dir = args.runs_dir
    if not os.path.isdir(runs_dir):
        print(f"metrics_table.py: error: {runs_dir}: no such directory", file=sys.stderr)
        return 1
    runs = load(runs_dir)
    if not runs:
        print(f"metrics_table.py: error: no SCENARIO.{{{','.join(MODES)}}}.json files in {runs_dir} "
              "(run hil/scripts/run_scenarios.sh TANK_SIM RUNS_DIR first)", file=sys.stderr)
        return 1
    order = run_order(runs_dir, runs)

    header = ["scenario", "law", "max err fault [mm]", "x nominal", "IAE fault [mm s]", "e_ss [mm]",
              "overshoot [mm]", "saturated [s]", "detected [s]", "rise90 [s]", "class", "isolated after [s]"]
    rows = []
    for s in order:
        try:
            first_fault_s = Scenario(args.scenarios, s).first_fault_s
        except InputError as e:
            print(f"metrics_table.py: error: {e}", file=sys.stderr)
            return 1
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
                         fmt(value(runs, s, mode, "rise_time_90_s"), spec=".3f"),
                         text(runs, s, mode, "fault_class"),
                         fmt(isolation_latency(runs, s, mode, first_fault_s), spec=".3f")])

    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]

    def line(cells):
        return "| " + " | ".join(c.ljust(w) if i in TEXT_COLUMNS else c.rjust(w)
                                 for i, (c, w) in enumerate(zip(cells, widths))) + " |"

    print(line(header))
    print("|" + "|".join(("-" * (w + 2)) if i in TEXT_COLUMNS else ("-" * (w + 1) + ":")
                         for i, w in enumerate(widths)) + "|")
    for r in rows:
        print(line(r))
    print()
    print("max err fault: max abs(x_ref - x) from the first fault's start to 30 s after the last fault's end; "
          "x nominal: that over the nominal law's; IAE fault: integral of abs(e) dt over the same window;")
    print("e_ss: mean abs(e) over the last 10 s; overshoot: max(x - x_ref) before the first fault; saturated: time "
          "with the pump command clamped; detected: first time the controller's fault detector fired (it runs in "
          "every law);")
    print("rise90: first time x reaches 90 % of the step; class: the first fault class the diagnosis isolated at or "
          "after the first fault's start (none: none); isolated after: when, from the first fault's start;")
    print("n/a: not defined for that run; -: run missing.")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
