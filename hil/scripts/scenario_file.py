"""What the offline scripts read from a scenario file (config/scenarios/NAME.json): its duration, its faults'
windows, tau and tau_hat. Standard library only, so that metrics_table.py needs no numpy; figures_runs.py
reads the same class. A malformed file is an InputError naming it; a missing one a Scenario without faults."""

import json
import os

PRE_FAULT_S = 5.0
POST_FAULT_S = 30.0  # tank-sim's fault window: first fault start .. last fault end + 30 s


class InputError(Exception):
    pass


def fmt_s(v):
    return f"{v:g}"


class Scenario:
    """What the scripts need from a scenario file: duration, fault windows, tau, tau_hat."""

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
            # start_s defaults to 0, as the scenario reader's (docs/configuration.md "Faults").
            self.faults = [(float(x.get("start_s", 0.0)), float(x["end_s"]) if "end_s" in x else None,
                            x.get("type", "fault"))
                           for x in doc.get("faults", [])]
            over = doc.get("overrides", {})
            self.tau_s = float(over.get("sim", {}).get("input_delay_s", 0.0))
            self.tau_hat_s = float(over.get("control", {}).get("input_delay_s", 0.0))
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
            raise InputError(f"{path}: cannot read the scenario: {e}") from e

    @property
    def first_fault_s(self):
        """The first fault's start (None without faults): where tank-sim's fault metrics begin."""
        return min((a for a, _, _ in self.faults), default=None)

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
