#!/usr/bin/python3
"""The diagnosis's isolation benchmark (make bench-isolation; docs/performance.md#fault-isolation-make-bench-isolation): randomized
tank-sim runs, one fault each, and what the diagnosis said.

  bench_isolation.py --tank-sim BUILD/hil/tank-sim [--runs 240] [--seed 1] [--jobs 2] [--no-report]
                     [--drift] [--false-alarms HOURS] [--json OUT]

Cases (isolation): loss of effectiveness alpha in [0.3, 0.9], leak area in [0.3, 1.5] 1e-5 m^2, sensor stuck,
sensor bias +-[5, 30] mm, pump dead, pump stuck (at a flow away from the equilibrium); onset uniform in
[40, 80] s; tau in {0, 1, 2} s (the plant's pipe and the law's tau_hat alike); 1 mm level noise, the pump's
flow reported with 1e-6 m^3/s noise (or, with --no-report, not at all). Expected class: the pump faults
`pump` (`pump_or_leak` without the report), the leak `leak` (`pump_or_leak`), the sensor faults `sensor`;
isolated within tau + 5 s of the onset. For the sensor faults also: the true level never above the setpoint
+ 20 mm nor at high-high, and the pump at flow 0 within 2 s of a jump and 5 s of a flatline.

--drift: sensor drift +-[0.5, 3] mm/s instead; reports the class given and the highest true level.
--false-alarms H: fault-free runs of H simulated hours per case (3 seeds x 1 ms and 10 ms x tau 0 and 2 s);
any class other than none is a false alarm.

Prints a summary, the confusion matrix and the latency figures, and exits 1 when a goal is missed.
Standard library only.
"""

import argparse
import concurrent.futures
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from tankpy.paths import SOURCE_DIR  # noqa: E402

sys.path.insert(0, str(SOURCE_DIR / "hil" / "scripts"))
import tank_names  # noqa: E402  (generated from the C++ tables)

SETPOINT_M = 0.4
HIGH_HIGH_M = 0.6
Q_MAX = 2.0e-4
NOISE_M = 1.0e-3
FLOW_NOISE = 1.0e-6
# The shipped model's equilibrium flow at the setpoint (q = -f/g at 0.4 m).
Q_EQ = 3.64e-5


def base_config(tau_s, report, step_s=0.001, seed=1):
    return {
        "model": json.loads((SOURCE_DIR / "config" / "tankd.json").read_text())["model"],
        "control": {"mode": "active_ftc", "setpoint_m": SETPOINT_M, "input_delay_s": tau_s,
                    "active": {"sensor_noise_m": NOISE_M}},
        "sim": {"x0_m": 0.0, "input_delay_s": tau_s, "sensor_noise_m": NOISE_M, "seed": seed, "step_s": step_s,
                "flow_noise_m3_s": FLOW_NOISE},
        "plant": {"pump_reports_flow": report},
    }


CASES = json.loads((Path(__file__).resolve().parent / "isolation_cases.json").read_text())


def random_case(rng, index, drift):
    kinds = CASES["drift"] if drift else CASES["isolation"]
    spec = kinds[index % len(kinds)]
    tau = rng.choice([0.0, 1.0, 2.0])
    onset = rng.uniform(40.0, 80.0)
    fault = {"type": spec["type"], "start_s": round(onset, 3)}
    for key, (lo, hi) in spec.get("uniform", {}).items():
        fault[key] = round(rng.uniform(lo, hi), 9)
    for key, (lo, hi) in spec.get("uniform_signed", {}).items():
        fault[key] = rng.choice([-1, 1]) * round(rng.uniform(lo, hi), 9)
    if spec.get("stuck_away_from_equilibrium"):
        # Away from the equilibrium flow: a pump stuck at the flow it was told is no fault yet.
        fault["flow_m3_s"] = rng.choice([round(rng.uniform(0.0, 0.5) * Q_EQ, 9),
                                         round(rng.uniform(2.0 * Q_EQ, Q_MAX), 9)])
    duration = onset + (150.0 if drift else 30.0)
    return {"tau_s": tau, "onset_s": onset, "spec": spec, "kind": spec["type"], "fault": fault,
            "duration_s": round(duration, 3), "seed": 1000 + index}


def run_sim(tank_sim, config, scenario):
    with tempfile.TemporaryDirectory(prefix="tank-iso.") as d:
        cp = Path(d) / "config.json"
        sp = Path(d) / "scenario.json"
        cp.write_text(json.dumps(config))
        sp.write_text(json.dumps(scenario))
        p = subprocess.run([tank_sim, "--config", str(cp), "--scenario", str(sp)], capture_output=True, text=True)
        if p.returncode != 0:
            raise RuntimeError(f"tank-sim failed ({p.returncode}): {p.stderr.strip()}\nconfig {json.dumps(config)}"
                               f"\nscenario {json.dumps(scenario)}")
        return json.loads(p.stdout)


def run_case(tank_sim, case, report):
    config = base_config(case["tau_s"], report, seed=case["seed"])
    scenario = {"name": f"iso-{case['kind']}", "duration_s": case["duration_s"], "faults": [case["fault"]]}
    result = run_sim(tank_sim, config, scenario)
    return case, result


def percentile(values, q):
    if not values:
        return float("nan")
    s = sorted(values)
    k = min(len(s) - 1, max(0, int(round(q * (len(s) - 1)))))
    return s[k]


def isolation(args, report):
    rng = random.Random(args.seed)
    cases = [random_case(rng, i, args.drift) for i in range(args.runs)]
    results = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as ex:
        for case, r in ex.map(lambda c: run_case(args.tank_sim, c, report), cases):
            results.append((case, r))
    classes = tank_names.FAULT_CLASSES
    confusion = {}
    correct = 0
    latencies = []
    misses = []
    sensor_violations = []
    for case, r in results:
        spec = case["spec"]
        got = r.get("fault_class", classes[0])
        want = spec.get("class") if report else spec.get("class_without_report")
        confusion.setdefault(case["kind"], {c: 0 for c in classes})[got] += 1
        isolated = r.get("fault_isolated_s")
        latency = isolated - case["onset_s"] if isolated is not None else None
        in_time = latency is not None and latency <= case["tau_s"] + 5.0
        if args.drift:
            if got in spec["accepted_classes"]:
                correct += 1
            else:
                misses.append((case, got, latency))
        elif got == want and in_time:
            correct += 1
            latencies.append(latency)
        else:
            misses.append((case, got, latency))
        if spec.get("sensor"):
            top = r.get("max_level_after_fault_m")
            safe = r.get("safe_after_fault_s")
            limit_s = spec.get("flow_zero_within_s", float("inf"))
            bad = top is None or top >= HIGH_HIGH_M
            if not args.drift:
                bad = bad or top > SETPOINT_M + 0.020 or safe is None or safe - case["onset_s"] > limit_s
            if bad:
                sensor_violations.append((case, top, safe))
    n = len(results)
    share = correct / n if n else 0.0
    summary = {
        "with_pump_report": report,
        "runs": n,
        "correct": correct,
        "share_correct": share,
        "latency_median_s": statistics.median(latencies) if latencies else None,
        "latency_p95_s": percentile(latencies, 0.95) if latencies else None,
        "confusion": confusion,
        "sensor_safety_violations": len(sensor_violations),
    }
    print(f"isolation ({'with' if report else 'without'} PumpStatus{', drift' if args.drift else ''}): "
          f"{correct}/{n} correct ({100 * share:.1f} %)")
    if latencies:
        print(f"  latency after onset: median {summary['latency_median_s']:.3f} s, "
              f"p95 {summary['latency_p95_s']:.3f} s")
    print("  confusion (rows: the fault; columns: the class given)")
    print("  " + " " * 22 + "".join(f"{c:>13}" for c in classes))
    for kind, row in sorted(confusion.items()):
        print(f"  {kind:<22}" + "".join(f"{row[c]:>13}" for c in classes))
    for case, got, latency in misses[:15]:
        print(f"  miss: {case['kind']} {case['fault']} tau {case['tau_s']} -> {got} "
              f"after {latency if latency is None else round(latency, 3)} s")
    for case, top, safe in sensor_violations[:15]:
        print(f"  sensor safety: {case['fault']} tau {case['tau_s']}: true level max {top}, flow 0 at {safe}")
    if args.drift:
        tops = [r.get("max_level_after_fault_m") for _, r in results]
        print(f"  drift: highest true level {max(t for t in tops if t is not None):.4f} m")
        summary["max_true_level_m"] = max(t for t in tops if t is not None)
    if not args.drift and not report:
        # Without the report only the sensor faults are held to the 95 % goal; pump/leak must say pump_or_leak.
        sensor = [(c, r) for c, r in results if c["spec"].get("sensor")]
        ok = sum(1 for c, r in sensor if r.get("fault_class") == c["spec"]["class_without_report"])
        summary["sensor_share_correct"] = ok / len(sensor) if sensor else 0.0
        print(f"  sensor faults isolated: {ok}/{len(sensor)}")
        goal = summary["sensor_share_correct"] >= 0.95 and share >= 0.95
    elif args.drift:
        goal = len(sensor_violations) == 0 and share >= 0.95
    else:
        goal = share >= 0.95
    goal = goal and not sensor_violations
    return summary, goal


def false_alarms(args):
    rows = []
    goal = True
    cases = [(seed, step, tau) for seed in (1, 2, 3) for step in (0.001, 0.01) for tau in (0.0, 2.0)]

    def one(c):
        seed, step, tau = c
        config = base_config(tau, True, step_s=step, seed=seed)
        scenario = {"name": "fault-free-long", "duration_s": args.false_alarms * 3600.0, "faults": []}
        return c, run_sim(args.tank_sim, config, scenario)

    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as ex:
        for (seed, step, tau), r in ex.map(one, cases):
            # A fault-free run: no class isolated at any time, no fault state entered.
            cls = r.get("classes_seen", [])
            states = r.get("fault_states", [])
            ok = not cls and not states
            goal = goal and ok
            rows.append({"seed": seed, "step_s": step, "tau_s": tau, "classes_seen": cls, "fault_states": states,
                         "wall_s": r.get("wall_s")})
            print(f"false alarms: seed {seed} step {step} s tau {tau} s, {args.false_alarms} h: classes {cls or 'none'}, "
                  f"fault states {states or 'none'} ({r.get('wall_s', 0):.0f} s wall)")
    return {"hours_per_case": args.false_alarms, "cases": rows}, goal


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tank-sim", required=True)
    ap.add_argument("--runs", type=int, default=240)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--no-report", action="store_true", help="the pump reports no flow")
    ap.add_argument("--drift", action="store_true", help="sensor drift cases instead")
    ap.add_argument("--false-alarms", type=float, metavar="HOURS", help="fault-free runs instead")
    ap.add_argument("--json", help="write the summary here")
    args = ap.parse_args()
    if args.false_alarms:
        summary, goal = false_alarms(args)
    else:
        summary, goal = isolation(args, not args.no_report)
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=2) + "\n")
    print("goal met" if goal else "GOAL MISSED")
    return 0 if goal else 1


if __name__ == "__main__":
    sys.exit(main())
