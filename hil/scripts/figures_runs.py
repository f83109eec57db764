"""figures.py's input: tank-sim's runs (SCENARIO.MODE.csv and its metrics line)
and the scenario files' fault windows, tau and tau_hat (scenario_file.py); a
missing or malformed file is an InputError naming it."""

import csv
import json
import os

import numpy as np

import tank_names  # (hil/scripts, generated from the C++ tables)
from scenario_file import InputError, Scenario

# The columns figures.py reads, found by their names in the CSV's header (hil/sim/include/tank/hil/csv.hpp
# kHeader holds the order), so that a column tank-sim adds breaks no figure.
KEEP = ["t_s", "level_m", "setpoint_m", "u_add_m3_s", "u_m3_s", "prediction_m", "delta_hat_m_s", "delta_m_s"]
# The diagnosis's, for fig_residuals.png only: NaN where not defined (no pump report, the twin before
# isolation), and the safety state's and the class's names.
DIAG = ["residual_pump_m3_s", "residual_mass_m_s", "residual_jump_m", "twin_level_m", "pump_reported_m3_s"]
DIAG_TEXT = ["state", "fault_class"]
MODES = tank_names.CONTROL_MODES


def column_indices(path, header, names):
    missing = [c for c in names if c not in header]
    if missing:
        raise InputError(f"{path}: no column {', '.join(missing)} in the header {','.join(header)} "
                         "(a stale tank-sim build?)")
    return [header.index(c) for c in names]


class Run:
    """One CSV: downsampled columns for plotting, plus figures taken at the CSV's resolution. With `diag`,
    also the diagnosis's columns and every change of (state, fault_class)."""

    def __init__(self, path, every, scenario, metrics, diag=False):
        self.path = path
        self.has_diag = diag
        numeric = KEEP + (DIAG if diag else [])
        try:
            with open(path, encoding="ascii") as f:
                header = f.readline().strip().split(",")
                cols = column_indices(path, header, numeric)
                text_cols = column_indices(path, header, DIAG_TEXT) if diag else []
                body = f.read().splitlines()
            data = np.loadtxt(body, delimiter=",", ndmin=2, usecols=cols)
            text = [[row[i] for i in text_cols] for row in csv.reader(body)] if diag else []
        except OSError as e:
            raise InputError(f"{path}: cannot read: {e.strerror}") from e
        except (ValueError, IndexError) as e:
            raise InputError(f"{path}: malformed CSV: {e}") from e
        if data.shape[0] < 2:
            raise InputError(f"{path}: expected >= 2 rows, got {data.shape[0]}")
        full = {name: data[:, i] for i, name in enumerate(numeric)}
        if not np.all(np.diff(full["t_s"]) > 0):
            raise InputError(f"{path}: column t_s is not strictly increasing (a broken or stale tank-sim build?)")
        if not np.all(np.isfinite(data[:, :len(KEEP)])):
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
        # [(t, state, fault_class)] at the first row and wherever either changes, at the CSV's resolution
        # (a state held for less than --every rows still shows).
        self.changes = []
        for t_row, (state, fault_class) in zip(t, text):
            if not self.changes or self.changes[-1][1:] != (state, fault_class):
                self.changes.append((float(t_row), state, fault_class))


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

    def get(self, scenario, mode, diag=False):
        key = (scenario, mode)
        if key not in self.cache or (diag and not self.cache[key].has_diag):
            p = self.path(scenario, mode)
            if not os.path.isfile(p):
                raise InputError(f"required CSV {p} is missing "
                                 "(run hil/scripts/run_scenarios.sh TANK_SIM RUNS_DIR first)")
            self.cache[key] = Run(p, self.every, self.scenario(scenario), self.metrics(scenario, mode), diag)
        return self.cache[key]

    def scenarios_in_runs(self, mode):
        """Every scenario with a CSV of `mode` in the runs directory, sorted."""
        suffix = f".{mode}.csv"
        return sorted(f[: -len(suffix)] for f in os.listdir(self.runs_dir) if f.endswith(suffix))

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
