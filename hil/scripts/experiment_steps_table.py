#!/usr/bin/python3
"""Print a markdown table of experiment runs' setpoint steps, one row per step and run.

    /usr/bin/python3 hil/scripts/experiment_steps_table.py RUN_DIR...

Reads each RUN_DIR's manifest.json (the experiment, the law, tau_hat) and
metrics.json (setpoint_steps), as tank-sim --experiment --out-dir writes them
(docs/experiments.md). Overshoot and max |e| in mm, IAE in mm*s, times in s;
"never" is a step that ended outside its 2 % band. Exits 1 when a folder lacks
either file or they do not parse.
"""
import json
import sys
from pathlib import Path


def load(run):
    try:
        with open(Path(run) / "manifest.json") as f:
            manifest = json.load(f)
        with open(Path(run) / "metrics.json") as f:
            metrics = json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"experiment_steps_table: {run}: {e}")
    return manifest, metrics


def main(runs):
    if not runs:
        sys.exit(__doc__)
    print("| experiment | law | tau_hat s | step | from -> to m | overshoot mm | settling 2 % s | max abs e mm | IAE mm*s | saturated s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for run in runs:
        manifest, metrics = load(run)
        for i, w in enumerate(metrics["setpoint_steps"]):
            settling = "never" if w["settling_2pct_s"] is None else f"{w['settling_2pct_s']:.2f}"
            start = "–" if w["start_m"] is None else f"{w['start_m']:.2f}"
            print(f"| {manifest['experiment']} | {manifest['law']} | {manifest['tau_hat_s']:g} | {i} | "
                  f"{start} -> {w['target_m']:.2f} | {w['overshoot_m'] * 1e3:.2f} | {settling} | "
                  f"{w['max_abs_error_m'] * 1e3:.1f} | {w['iae_m_s'] * 1e3:.0f} | {w['saturated_s']:.1f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
