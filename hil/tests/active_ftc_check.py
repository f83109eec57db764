#!/usr/bin/python3
"""Judges hil.active_ftc_transport2s on the host (stdlib only).

Reads, per law, what hil/tests/active_ftc_transport_run.sh left in --out (the
plant's ground-truth CSV and summary, tankd's telemetry) and runs tank-sim on
the same config and scenario. The figures, computed by the same code from the
HIL plant log and from tank-sim's CSV, for a scenario with its fault from FS to
FE and duration D:

  max|e|     largest |x_ref - x| from FS to FE + 30 s (tank-sim's fault window)
  overshoot  largest x - x_ref before FS (the rise from sim.x0_m)
  tail       mean |e| over the last 10 s
  sat tail   time the law was saturated (telemetry `law`; tank-sim: u at 0 or
             q_max) from FE + 10 s to the end

Asserts:
  1. the run is the experiment: tankd ran its law (state running, its mode) all
     through the plant's run, the plant never stopped the pump on its timeout
     (no safety reaction to a stall of the loaded guest), and each figure's
     extra dead time delta (below) is within 20 % of tau;
  2. active_ftc's max|e| < ftc's and < nominal's;
  3. active_ftc has no limit cycle: tail <= 0.1 mm and no saturation in the sat
     tail window (the active law's no-limit-cycle goal for a 300 s run,
     docs/control.md#measured: mean |e| over the last 10 s <= 0.1 mm and no
     saturation in the last 100 s; on a 70 s run the window
     starts where the fault's recovery may no longer saturate the pump);
  4. active_ftc's HIL figures agree with tank-sim's within a tolerance derived
     from what the real-time loop adds (tolerance()).
"""
import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "support"))
from tankpy.hil import read_plant_summary  # noqa: E402
from tankpy.telemetry import read_ndjson  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts"))
import tank_names  # noqa: E402  (generated from the C++ tables)

TAIL_MEAN_S = 10.0  # mean |e| over the last 10 s
TAIL_MEAN_MAX_M = 1.0e-4  # the no-limit-cycle goal's 0.1 mm (docs/control.md#measured)
SAT_AFTER_FAULT_END_S = 10.0  # no saturation from FE + 10 s to the end
WINDOW_AFTER_END_S = 30.0  # tank-sim's fault window: to 30 s after the fault's end
LEVEL_LSB_M = 1.0e-6  # LevelSensor carries whole um (docs/protocols.md)
PLANT_STEP_S = 0.001  # sim.step_s of the test's config (the default)
STEADY_EXTRA_S = 0.010 + 0.010 + PLANT_STEP_S  # sensor phase + loop hold + plant step, without stalls
# The law is tuned for a dead time up to 20 % longer than tau_hat (the margin
# 1.25 of docs/control.md#tuning-from-tau_hat); beyond it,
# tank-sim(tau + delta) measures a mistuned law, not the loop's latency, and the
# bound means nothing: such a run is void (a host too loaded for the test).
DELAY_MARGIN = 0.2
LAWS = tank_names.CONTROL_MODES
FIGURES = (("max_e_m", "max|e|"), ("overshoot_m", "overshoot"), ("tail_mean_e_m", "tail mean|e|"))
MM = 1e3


class Scenario:
    def __init__(self, path):
        with open(path) as f:
            self.doc = json.load(f)
        self.duration_s = float(self.doc["duration_s"])
        self.fault_start_s = min(float(x["start_s"]) for x in self.doc["faults"])
        self.fault_end_s = max(float(x["end_s"]) for x in self.doc["faults"])
        self.tau_s = float(self.doc["overrides"]["sim"]["input_delay_s"])

    def window(self):
        return self.fault_start_s, self.fault_end_s + WINDOW_AFTER_END_S

    def timing_windows(self):
        """Per figure, the plant-time span whose loop latency can change it: the
        figure's own span and the tau before it (commands still in the pipe)."""
        w0, w1 = self.window()
        return {"max_e_m": (w0 - self.tau_s, w1), "overshoot_m": (0.0, self.fault_start_s),
                "tail_mean_e_m": (self.duration_s - TAIL_MEAN_S - self.tau_s, self.duration_s)}


def figures(t, x, xref, sat, sat_dt_s, sc):
    """The figures from samples (t [s], x [m], x_ref [m], saturated [bool] of sat_dt_s each)."""
    w0, w1 = sc.window()
    e = [r - xi for xi, r in zip(x, xref)]
    in_window = [abs(ei) for ti, ei in zip(t, e) if w0 <= ti <= w1]
    before = [xi - r for ti, xi, r in zip(t, x, xref) if ti < sc.fault_start_s]
    tail = [abs(ei) for ti, ei in zip(t, e) if ti >= sc.duration_s - TAIL_MEAN_S]
    if not in_window or not before or not tail:
        raise ValueError(f"log too short: {len(t)} samples, last t {t[-1] if t else None}")
    sat_from = sc.fault_end_s + SAT_AFTER_FAULT_END_S
    return {
        "max_e_m": max(in_window),
        "overshoot_m": max(0.0, max(before)),
        "tail_mean_e_m": sum(tail) / len(tail),
        "sat_tail_s": sum(sat_dt_s for ti, s in sat if s and ti >= sat_from),
    }


def read_columns(path, names):
    """The named columns of a CSV file as floats (plain split: the files have no quoting)."""
    with open(path) as f:
        header = f.readline().strip().split(",")
        idx = [header.index(n) for n in names]
        cols = [[] for _ in names]
        for line in f:
            parts = line.split(",")
            for c, i in zip(cols, idx):
                c.append(float(parts[i]))
    return cols


def hil_run(out, law, sc):
    """Figures of one HIL run, the run's timing, and what makes it no valid run."""
    t, x = read_columns(f"{out}/plant-{law}.csv", ("t", "x"))
    summary = read_plant_summary(f"{out}/plant-{law}.json")
    with open(f"{out}/{law}.json") as f:
        cfg = json.load(f)
    period_s = cfg["loop"]["period_ms"] / 1000.0
    tele = read_ndjson(f"{out}/telemetry-{law}.ndjson")
    # Telemetry on plant time: both stamps are the guest's CLOCK_REALTIME.
    t0_wall = summary["start_realtime_s"]
    in_run = []
    for s in tele:
        if s.get("wall_s") is None:
            continue
        s["_tp"] = s["wall_s"] - t0_wall
        if 0.05 <= s["_tp"] <= sc.duration_s - 0.05:
            in_run.append(s)
    problems = []
    if not in_run:
        return None, [f"no telemetry during the plant's run in {out}/telemetry-{law}.ndjson"]
    not_running = [s for s in in_run if s["state"] != "running"]
    if not_running:
        s = not_running[0]
        problems.append(f"tankd left 'running' during the run: {len(not_running)} cycles, first at plant t "
                        f"{s['_tp']:.3f} s ({s['state']})")
    wrong_mode = [s for s in in_run if s["mode"] != law]
    if wrong_mode:
        problems.append(f"tankd ran mode {wrong_mode[0]['mode']}, not {law}")
    if summary["pump_timeouts"] != 0:
        problems.append(f"tank-plant stopped the pump on its timeout {summary['pump_timeouts']} times")
    xrefs = {s["setpoint_m"] for s in in_run}
    if len(xrefs) != 1:
        problems.append(f"the setpoint changed during the run: {sorted(xrefs)}")

    sat = [(s["_tp"], s["law"] in tank_names.SATURATED_LAW_STATUSES) for s in in_run]
    fig = figures(t, x, [in_run[0]["setpoint_m"]] * len(t), sat, period_s, sc)
    det = [s["_tp"] for s in in_run if s.get("fault", {}).get("detected")]
    fig["detected_s"] = det[0] if det else None
    fig["period_s"] = period_s

    # What the real-time loop adds to tank-sim's dead time, per figure's span:
    # tankd's longest hold of a command beyond one period (the gap between two
    # cycles' wake-ups, from a late wake-up or skipped cycles) plus its longest
    # cycle, and the plant's longest gap between two published samples (one
    # sensor period, plus the steps it integrated at once after a stall). A stall
    # of the whole guest shows in both and is counted twice: an upper bound.
    timing = {}
    for k, (a, b) in sc.timing_windows().items():
        lines = [s for s in in_run if a <= s["_tp"] <= b]
        wake_gap = max((q["t_s"] - p["t_s"] for p, q in zip(lines, lines[1:])), default=period_s)
        compute = max((s["timing"]["compute_us"] or 0.0 for s in lines), default=0.0) * 1e-6
        tankd_s = max(0.0, wake_gap - period_s) + compute
        gaps = [t1 - t0 for t0, t1 in zip(t, t[1:]) if a <= t1 <= b]
        gap = max(gaps, default=1.0 / cfg.get("plant", {}).get("sensor_rate_hz", 100))
        timing[k] = {"tankd_s": tankd_s, "plant_gap_s": gap, "delta_s": period_s + PLANT_STEP_S + tankd_s + gap}
    fig["timing"] = timing
    fig["overruns"] = in_run[-1]["timing"]["overruns"] - in_run[0]["timing"]["overruns"]
    fig["plant_late_wakeups"] = summary["loop"]["late_wakeups"]
    fig["plant_max_catchup_s"] = summary["loop"]["max_catchup_steps"] * PLANT_STEP_S
    return fig, problems


def run_tank_sim(tank_sim, cfg_path, scenario_doc, work, tag, sc, plant_tau_s=None, step_s=None):
    """tank-sim on the config and (a copy of) the scenario; figures from its CSV."""
    doc = json.loads(json.dumps(scenario_doc))
    if plant_tau_s is not None:
        doc["overrides"]["sim"]["input_delay_s"] = plant_tau_s
    if step_s is not None:
        doc["overrides"]["sim"]["step_s"] = step_s
    spath = f"{work}/scenario-{tag}.json"
    with open(spath, "w") as f:
        json.dump(doc, f)
    csv_path = f"{work}/tank-sim-{tag}.csv"
    res = subprocess.run([tank_sim, "--config", cfg_path, "--scenario", spath, "--out", csv_path],
                         capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"tank-sim ({tag}) exited {res.returncode}: {res.stderr.strip()}")
    js = json.loads(res.stdout)
    with open(cfg_path) as f:
        q_max = json.load(f).get("control", {}).get("pump_max_m3_s", 2.0e-4)
    t, x, xref, u = read_columns(csv_path, ("t_s", "level_m", "setpoint_m", "u_m3_s"))
    dt = step_s if step_s is not None else PLANT_STEP_S
    fig = figures(t, x, xref, [(ti, ui <= 0.0 or ui >= q_max) for ti, ui in zip(t, u)], dt, sc)
    # The checker's windows against tank-sim's own metrics (the same definitions).
    for mine, theirs in (("max_e_m", "max_abs_error_fault_m"), ("overshoot_m", "overshoot_m")):
        if abs(fig[mine] - js[theirs]) > 1e-8:
            raise RuntimeError(f"checker's {mine} {fig[mine]} differs from tank-sim's {theirs} {js[theirs]} ({tag})")
    fig["detected_s"] = js["fault_detected_s"]
    if tag != "active_ftc":
        os.remove(csv_path)  # 10 MB each: only active_ftc's reference run is kept
    return fig


def tolerance(ref, late, coarse, k):
    """Agreement tolerance of figure k, from the physics of the real-time loop.

    tankd's law uses the level the plant published up to one sensor period
    before (the phase between the two 100 Hz clocks), holds its command for one
    loop period, and the plant applies it at its next step; a stall of either
    adds its length (delta_s in hil_run). So the HIL loop's dead time is
    tau + [0, delta]. `late[k]` is tank-sim with the plant's dead time tau +
    delta (the controller still believes tau): |late - ref| bounds what that
    latency does to the figure. `coarse` is tank-sim with its law at tankd's
    10 ms instead of 1 ms: |coarse - ref| is the law's sampling. Quantisation:
    the level goes on the wire in whole um (the law regulates the measured
    level, so the true one may sit 0.5 um off) and the flow in whole uL/s
    (1e-9 m3/s / S = 6.5e-8 m/s, < 0.5 um over the loop's 3 s time constant):
    1 um for both.
    """
    return abs(late[k][k] - ref[k]) + abs(coarse[k] - ref[k]) + LEVEL_LSB_M


EXIT_VOID = 75  # EX_TEMPFAIL: a void run, see fail(is_void=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--tank-sim", required=True)
    ap.add_argument("--scenario", required=True)
    args = ap.parse_args()
    sc = Scenario(args.scenario)
    ok = True
    void = False  # a run the host was too loaded to make (the caller may run it again)

    def fail(msg, is_void=False):
        nonlocal ok, void
        print(f"FAIL: {msg}")
        if is_void:
            void = True
        else:
            ok = False

    hil, sim = {}, {}
    for law in LAWS:
        try:
            hil[law], problems = hil_run(args.out, law, sc)
        except (OSError, ValueError, KeyError) as e:
            print(f"FAIL: {law}: cannot read the HIL run's results in {args.out}: {e!r}")
            return 1
        for p in problems:
            fail(f"{law}: {p}")
        if hil[law] is None:
            return 1
        sim[law] = run_tank_sim(args.tank_sim, f"{args.out}/{law}.json", sc.doc, args.out, law, sc)

    a = hil["active_ftc"]
    cfg = f"{args.out}/active_ftc.json"
    late = {}
    for k, _ in FIGURES:
        late[k] = run_tank_sim(args.tank_sim, cfg, sc.doc, args.out, f"active_ftc-late-{k}", sc,
                               plant_tau_s=sc.tau_s + a["timing"][k]["delta_s"])
    coarse = run_tank_sim(args.tank_sim, cfg, sc.doc, args.out, "active_ftc-10ms", sc, step_s=a["period_s"])
    steady = run_tank_sim(args.tank_sim, cfg, sc.doc, args.out, "active_ftc-steady", sc,
                          plant_tau_s=sc.tau_s + STEADY_EXTRA_S)

    w0, w1 = sc.window()
    print(f"hil.active_ftc_transport2s: scenario {sc.doc['name']}, {sc.duration_s:.0f} s, plant tau {sc.tau_s} s, "
          f"fault {sc.fault_start_s:.0f}-{sc.fault_end_s:.0f} s; max|e| over {w0:.0f}-{w1:.0f} s, tail mean|e| over "
          f"the last {TAIL_MEAN_S:.0f} s, saturation from {sc.fault_end_s + SAT_AFTER_FAULT_END_S:.0f} s")
    print(f"{'law':<11} {'':>4} {'max|e| mm':>10} {'overshoot mm':>13} {'tail mean|e| mm':>16} {'sat tail s':>11} "
          f"{'detected s':>11}")
    for law in LAWS:
        for src, f in (("HIL", hil[law]), ("sim", sim[law])):
            det = f"{f['detected_s']:.2f}" if f["detected_s"] is not None else "-"
            print(f"{law:<11} {src:>4} {f['max_e_m'] * MM:10.3f} {f['overshoot_m'] * MM:13.3f} "
                  f"{f['tail_mean_e_m'] * MM:16.4f} {f['sat_tail_s']:11.2f} {det:>11}")
    for law in LAWS:
        h = hil[law]
        tm = h["timing"]["max_e_m"]
        print(f"timing {law}: tankd overruns {h['overruns']}; plant late wake-ups {h['plant_late_wakeups']}, longest "
              f"catch-up {h['plant_max_catchup_s'] * MM:.0f} ms; in the max|e| span: tankd extra hold "
              f"{tm['tankd_s'] * MM:.1f} ms, plant sample gap {tm['plant_gap_s'] * MM:.0f} ms")
    print(f"  (not asserted) fault detected: active_ftc HIL {a['detected_s'] or float('nan'):.2f} s, tank-sim "
          f"{sim['active_ftc']['detected_s'] or float('nan'):.2f} s"
          f" with its law at 1 ms, {coarse['detected_s'] or float('nan'):.2f} s with it at tankd's {a['period_s'] * MM:.0f} ms")
    print("agreement of active_ftc with tank-sim; tolerance = latency + 10 ms law + 1 um quantisation, with the extra "
          "dead time delta = 10 ms loop + 1 ms plant step + tankd's extra hold + plant sample gap in the figure's span:")
    tol = {}
    for k, name in FIGURES:
        tol[k] = tolerance(sim["active_ftc"], late, coarse, k)
        d = a[k] - sim["active_ftc"][k]
        delta_s = a["timing"][k]["delta_s"]
        print(f"  {name:<13} HIL {a[k] * MM:.4f} mm, tank-sim {sim['active_ftc'][k] * MM:.4f} mm, difference "
              f"{d * MM:+.4f} mm, tolerance {tol[k] * MM:.4f} mm (delta {delta_s * MM:.0f} ms: latency "
              f"{abs(late[k][k] - sim['active_ftc'][k]) * MM:.4f} + 10 ms law {abs(coarse[k] - sim['active_ftc'][k]) * MM:.4f}"
              f" + {LEVEL_LSB_M * MM:.4f})")
        info = abs(steady[k] - sim["active_ftc"][k]) + abs(coarse[k] - sim["active_ftc"][k]) + LEVEL_LSB_M
        print(f"  {'':<13} (not asserted: the same tolerance without the stalls, delta {STEADY_EXTRA_S * MM:.0f} ms: "
              f"{info * MM:.4f} mm)")
        if delta_s > DELAY_MARGIN * sc.tau_s:
            fail(f"void run: the guest did not hold real time for active_ftc's {name}: extra dead time "
                 f"{delta_s * MM:.0f} ms > {DELAY_MARGIN * 100:.0f} % of tau, the law's design margin (host too loaded)", is_void=True)
        elif abs(d) > tol[k]:
            fail(f"active_ftc's HIL {name} differs from tank-sim's by {abs(d) * MM:.4f} mm > {tol[k] * MM:.4f} mm")

    if not a["max_e_m"] < hil["ftc"]["max_e_m"]:
        fail(f"active_ftc max|e| {a['max_e_m'] * MM:.3f} mm not below ftc's {hil['ftc']['max_e_m'] * MM:.3f} mm")
    if not a["max_e_m"] < hil["nominal"]["max_e_m"]:
        fail(f"active_ftc max|e| {a['max_e_m'] * MM:.3f} mm not below nominal's {hil['nominal']['max_e_m'] * MM:.3f} mm")
    if a["tail_mean_e_m"] > TAIL_MEAN_MAX_M:
        fail(f"active_ftc limit cycle: mean |e| over the last {TAIL_MEAN_S:.0f} s {a['tail_mean_e_m'] * MM:.4f} mm > "
             f"{TAIL_MEAN_MAX_M * MM} mm")
    if a["sat_tail_s"] > 0.0:
        fail(f"active_ftc limit cycle: saturated {a['sat_tail_s']:.2f} s after t = "
             f"{sc.fault_end_s + SAT_AFTER_FAULT_END_S:.0f} s")

    with open(f"{args.out}/results.json", "w") as f:
        json.dump({"hil": hil, "tank_sim": sim, "tank_sim_late": late, "tank_sim_10ms": coarse,
                   "tank_sim_steady_latency": steady, "tolerance_m": tol},
                  f, indent=1)
    if ok and void:
        # Every figure but the void ones met its bound: the run did not measure
        # the law, so it is neither a pass nor a failure of the law.
        print("hil.active_ftc_transport2s: VOID (the host was too loaded for a real-time run)")
        return EXIT_VOID
    print("hil.active_ftc_transport2s: " + ("PASS" if ok and not void else "FAILED"))
    return 0 if ok and not void else 1


if __name__ == "__main__":
    sys.exit(main())
