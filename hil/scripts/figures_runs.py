"""figures.py's input: tank-sim's runs (SCENARIO.MODE.csv and its metrics line)
and the scenario files' fault windows, tau and tau_hat; a missing or malformed
file is an InputError naming it."""

import json
import os

import numpy as np

import tank_names  # (hil/scripts, generated from the C++ tables)

COLUMNS = ["t_s", "level_m", "level_delayed_m", "setpoint_m", "u_nom_m3_s", "u_add_m3_s", "u_m3_s", "q_m3_s",
           "alpha", "v_m2", "vdot_m2_s", "prediction_m", "delta_hat_m_s", "fault_detected", "xdot_m_s", "delta_m_s",
           "pump_reported_m3_s", "flow_m3_s", "state", "fault_class", "residual_pump_m3_s", "residual_mass_m_s",
           "residual_jump_m", "twin_level_m"]
KEEP = ["t_s", "level_m", "setpoint_m", "u_add_m3_s", "u_m3_s", "prediction_m", "delta_hat_m_s", "delta_m_s"]
MODES = tank_names.CONTROL_MODES
PRE_FAULT_S = 5.0
POST_FAULT_S = 30.0  # tank-sim's fault window: first fault start .. last fault end + 30 s


class InputError(Exception):
    pass


def fmt_s(v):
    return f"{v:g}"


class Scenario:
    """What figures.py needs from a scenario file: duration, fault windows, tau, tau_hat."""

    def __init__(self, scenarios_dir, name):
        self.name = name
        self.duration_s = None
        self.faults = []  # [(start, end or None, type)]
        self.tau_s = 0.0
        self.tau_hat_s = 0.0
        path = os.path.join(scenarios_dir, name + ".json") if scenarios_dir else None
        if not path or not os.path.isfile(path):
            return
        try:
            with open(path, encoding="utf-8") as f:
                doc = json.load(f)
            self.duration_s = float(doc["duration_s"]) if "duration_s" in doc else None
            self.faults = [(float(x["start_s"]), float(x["end_s"]) if "end_s" in x else None, x.get("type", "fault"))
                           for x in doc.get("faults", [])]
            over = doc.get("overrides", {})
            self.tau_s = float(over.get("sim", {}).get("input_delay_s", 0.0))
            self.tau_hat_s = float(over.get("control", {}).get("input_delay_s", 0.0))
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
            raise InputError(f"{path}: cannot read the scenario: {e}") from e

    def windows(self, t_end):
        """[(start, end, label)], one per distinct span, the fault types joined."""
        spans = {}
        for a, b, kind in self.faults:
            spans.setdefault((a, t_end if b is None else b), []).append(kind.replace("_", " "))
        return [(a, b, " + ".join(dict.fromkeys(k))) for (a, b), k in sorted(spans.items())]

    def fault_span(self, t_end):
        w = self.windows(t_end)
        return (min(a for a, _, _ in w), max(b for _, b, _ in w)) if w else None

    def error_window(self, t_end):
        """tank-sim's window for max_abs_error_fault_m and iae_fault."""
        span = self.fault_span(t_end)
        return None if span is None else (span[0], min(span[1] + POST_FAULT_S, t_end))

    def zoom(self, t_end):
        span = self.fault_span(t_end)
        if span is None:
            return None
        return (max(0.0, span[0] - PRE_FAULT_S), min(span[1] + POST_FAULT_S, t_end))

    def fault_text(self, t_end):
        span = self.fault_span(t_end)
        if span is None:
            return "no fault"
        if any(b is None for _, b, _ in self.faults):
            return f"fault from {fmt_s(span[0])} s to the end"
        return f"fault {fmt_s(span[0])}-{fmt_s(span[1])} s"


class Run:
    """One CSV: downsampled columns for plotting, plus figures taken at the CSV's resolution."""

    def __init__(self, path, every, scenario, metrics):
        self.path = path
        try:
            with open(path, encoding="ascii") as f:
                header = f.readline().strip().split(",")
                if header != COLUMNS:
                    raise InputError(f"{path}: unexpected header {','.join(header)}, expected {','.join(COLUMNS)} "
                                     "(a stale tank-sim build?)")
                data = np.loadtxt(f, delimiter=",", ndmin=2, usecols=[COLUMNS.index(c) for c in KEEP])
        except OSError as e:
            raise InputError(f"{path}: cannot read: {e.strerror}") from e
        except ValueError as e:
            raise InputError(f"{path}: malformed CSV: {e}") from e
        if data.shape[0] < 2:
            raise InputError(f"{path}: expected >= 2 rows, got {data.shape[0]}")
        full = {name: data[:, i] for i, name in enumerate(KEEP)}
        if not np.all(np.diff(full["t_s"]) > 0):
            raise InputError(f"{path}: column t_s is not strictly increasing (a broken or stale tank-sim build?)")
        if not np.all(np.isfinite(data)):
            raise InputError(f"{path}: non-finite values in the CSV")
        t = full["t_s"]
        self.t_end = float(t[-1]) + float(t[1] - t[0])
        self.window = scenario.error_window(self.t_end)
        # tank-sim's own figures, from every step (the CSV holds every 10th).
        err = metrics.get("max_abs_error_fault_m")
        self.max_abs_error = float("nan") if err is None else float(err)
        self.detected_s = metrics.get("fault_detected_s")
        if self.window:
            onset = int(np.searchsorted(t, self.window[0]))
            self.delta_on = abs(float(full["delta_m_s"][onset]))  # the fault's initial level rate
        else:
            self.delta_on = float("nan")
        self.d = {name: col[::every] for name, col in full.items()}


class Loader:
    def __init__(self, runs_dir, every, scenarios_dir):
        self.runs_dir = runs_dir
        self.every = every
        self.scenarios_dir = scenarios_dir
        self.cache = {}
        self.scenarios = {}

    def path(self, scenario, mode, ext="csv"):
        return os.path.join(self.runs_dir, f"{scenario}.{mode}.{ext}")

    def exists(self, scenario, mode):
        return os.path.isfile(self.path(scenario, mode))

    def modes(self, scenario):
        return [m for m in MODES if self.exists(scenario, m)]

    def scenario(self, name):
        if name not in self.scenarios:
            self.scenarios[name] = Scenario(self.scenarios_dir, name)
        return self.scenarios[name]

    def get(self, scenario, mode):
        key = (scenario, mode)
        if key not in self.cache:
            p = self.path(scenario, mode)
            if not os.path.isfile(p):
                raise InputError(f"required CSV {p} is missing "
                                 "(run hil/scripts/run_scenarios.sh TANK_SIM RUNS_DIR first)")
            self.cache[key] = Run(p, self.every, self.scenario(scenario), self.metrics(scenario, mode))
        return self.cache[key]

    def runs(self, scenario):
        return {m: self.get(scenario, m) for m in self.modes(scenario)}

    def drop(self, scenario):
        for m in MODES:
            self.cache.pop((scenario, m), None)

    def metrics(self, scenario, mode):
        p = self.path(scenario, mode, "json")
        try:
            with open(p, encoding="utf-8") as f:
                return json.loads(f.read().strip().splitlines()[-1])
        except (OSError, ValueError, IndexError) as e:
            raise InputError(f"{p}: cannot read tank-sim's metrics line: {e}") from e
