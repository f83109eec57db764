#!/usr/bin/python3
"""Draw the offline figures from tank-sim runs: the paper's figures and the active FTC law's.

    /usr/bin/python3 hil/scripts/figures.py --runs RUNS_DIR --out OUT_DIR

RUNS_DIR holds SCENARIO.MODE.csv and SCENARIO.MODE.json (MODE: each control law of
tank_names.CONTROL_MODES) as written by hil/scripts/run_scenarios.sh: tank-sim's --out CSV
(every 10th 1 ms step, tank-sim --out-every 10; its columns are read by their names in
the header, whose order hil/sim/include/tank/hil/csv.hpp kHeader holds) and its metrics
line, computed by tank-sim on every step.

Writes to OUT_DIR, each law that has a CSV drawn in every figure:
  fig3_fault_free.png              level x, x_ref and pump command u, no faults
  fig4_5_loe{20,30,40}-leak.png    alpha = 0.8, 0.7, 0.6 + leak (paper Figs. 4-5)
  fig_summary_alpha.png            the three alpha cases side by side
  fig_SCENARIO.png                 additive-periodic, loe30-leak-transport{1,2,4,8}s,
                                   loe30-leak-persistent, loe30-leak-outlet+10pct
                                   (each only if its CSVs exist)
  fig_tau_max_error.png            max |e| in the fault window against the pipe's dead
                                   time tau, with the causal floor |delta_on| tau
  fig_delta_hat.png                the observer's delta_hat against the true delta
  fig_residuals.png                every diagnosis scenario (diag-*, active FTC), a row
                                   each: the level and the twin, the pump, mass-balance
                                   and jump residuals, each change of safety state or
                                   isolated class marked (only if their CSVs exist)

Fault windows come from the scenario files (--scenarios, default: config/scenarios
of this repository): the shaded spans, the zoom (5 s before the first fault to 30 s
after the last one ends, tank-sim's fault window) and the panel titles. tau is the
scenario's sim.input_delay_s override, tau_hat its control.input_delay_s.
|delta_on|, the fault's initial level rate, is read from the CSV's true delta at
the fault's first row (the faults start on whole seconds, which are CSV rows).
The max |e| in the legends and the first alarm come from the metrics line. Prints, as markdown, the max |e| against tau table.
Exits 1 with a message naming the file if a required CSV is missing or malformed.

The runs are read by figures_runs.py, the scenarios by scenario_file.py, the figures drawn by figures_plots.py.
"""

import argparse
import os
import sys

from figures_plots import (DELTA_SCENARIOS, LOE_SCENARIOS, SHORT, TAU_SCENARIOS, comparison_figure, delta_figure,
                           fig3, residual_figure, summary_figure, tau_figure)
from figures_runs import MODES, InputError, Loader

OPTIONAL_SCENARIOS = [
    ("additive-periodic", "periodic additive actuator fault"),
    ("loe30-leak-transport1s", "loe30-leak with a 1 s pipe dead time (not in the paper's model)"),
    ("loe30-leak-transport2s", "loe30-leak with a 2 s pipe dead time"),
    ("loe30-leak-transport4s", "loe30-leak with a 4 s pipe dead time"),
    ("loe30-leak-transport8s", "loe30-leak with an 8 s pipe dead time"),
    ("loe30-leak-persistent", "loe30-leak from 80 s to the end of the run"),
    ("loe30-leak-outlet+10pct", "loe30-leak on a plant whose outlet is 10 % larger than the model's"),
]


def report(scenario, errs):
    print(f"{scenario}: max |e| " + ", ".join(f"{SHORT[m]} {e * 1e3:.2f} mm" for m, e in errs.items()) +
          (f", ratio FTC/nominal {errs['ftc'] / errs['nominal']:.3f}" if {"ftc", "nominal"} <= errs.keys() else ""))


def main(argv=None):
    here = os.path.dirname(os.path.abspath(__file__))
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", required=True, help="directory with SCENARIO.MODE.csv and .json files")
    p.add_argument("--out", required=True, help="directory to write the PNGs to (created if missing)")
    p.add_argument("--every", type=int, default=1,
                   help="plot every Nth row of the CSV (default 1: run_scenarios.sh writes every 10 ms)")
    p.add_argument("--scenarios", default=os.path.normpath(os.path.join(here, "..", "..", "config", "scenarios")),
                   help="scenario JSON directory, for the fault windows and tau (default: %(default)s)")
    args = p.parse_args(argv)
    if args.every < 1:
        p.error("--every must be >= 1")
    if not os.path.isdir(args.runs):
        print(f"figures.py: error: --runs {args.runs}: no such directory", file=sys.stderr)
        return 1

    loader = Loader(args.runs, args.every, args.scenarios)
    required = [("fault-free", "nominal")] + [(s, m) for s, _ in LOE_SCENARIOS for m in MODES]
    missing = [loader.path(s, m) for s, m in required if not loader.exists(s, m)]
    if missing:
        print("figures.py: error: required CSV(s) missing:\n  " + "\n  ".join(missing) +
              "\n(run hil/scripts/run_scenarios.sh TANK_SIM RUNS_DIR first)", file=sys.stderr)
        return 1

    os.makedirs(args.out, exist_ok=True)
    written = []
    try:
        fig3(loader, args.out, written)
        loader.drop("fault-free")
        for scenario, alpha in LOE_SCENARIOS:
            sc = loader.scenario(scenario)
            errs = comparison_figure(
                loader, scenario,
                f"{scenario}: loss of effectiveness $\\alpha$ = {alpha:g} and a leak "
                f"({sc.fault_text(loader.get(scenario, 'nominal').t_end)}; paper Figs. 4-5)",
                f"fig4_5_{scenario}.png", args.out, written)
            report(scenario, errs)
        summary_figure(loader, args.out, written)
        for scenario, _ in LOE_SCENARIOS[::2]:
            loader.drop(scenario)  # loe30-leak stays for the tau and delta figures
        for scenario, what in OPTIONAL_SCENARIOS:
            if loader.modes(scenario):
                errs = comparison_figure(loader, scenario, f"{scenario}: {what}", f"fig_{scenario}.png", args.out,
                                         written)
                report(scenario, errs)
                if scenario not in TAU_SCENARIOS and scenario not in dict(DELTA_SCENARIOS):
                    loader.drop(scenario)
            else:
                print(f"figures.py: note: skipping {scenario} (no {scenario}.MODE.csv)", file=sys.stderr)
        tau_figure(loader, args.out, written)
        delta_figure(loader, args.out, written)
        residual_figure(loader, args.out, written)
    except InputError as e:
        print(f"figures.py: error: {e}", file=sys.stderr)
        return 1
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
