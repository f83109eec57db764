#!/usr/bin/python3
"""Reproduce the paper's figures from tank-sim CSV runs.

    /usr/bin/python3 hil/scripts/figures.py --runs RUNS_DIR --out OUT_DIR

RUNS_DIR holds SCENARIO.MODE.csv files (MODE = nominal | ftc) as written by
hil/scripts/run_scenarios.sh (tank-sim --out): columns
t,x,xd,xref,u_nom,u_add,u,q,alpha,V,Vdot, 1 ms steps, SI units (m, m^3/s).

Writes to OUT_DIR:
  fig3_fault_free.png             level x, x_ref and pump command u, no faults
  fig4_5_loe20-leak.png            nominal vs FTC, alpha = 0.8 + leak
  fig4_5_loe30-leak.png            nominal vs FTC, alpha = 0.7 + leak
  fig4_5_loe40-leak.png            nominal vs FTC, alpha = 0.6 + leak
  fig_summary_alpha.png           the three alpha cases side by side
  fig_additive-periodic.png        (only if both CSVs of that scenario exist)
  fig_loe30-leak-transport1s.png   (only if both CSVs of that scenario exist)

Fault intervals are shaded where the CSV's alpha < 1; faults that do not
show in alpha (the additive one) are taken from the scenario file
(--scenarios, default: config/scenarios of this repository) when it exists.
Exits with status 1 and a message naming the file if a required CSV is
missing or malformed.
"""

import argparse
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLUMNS = ["t", "x", "xd", "xref", "u_nom", "u_add", "u", "q", "alpha", "V", "Vdot"]
LOE_SCENARIOS = [("loe20-leak", 0.8), ("loe30-leak", 0.7), ("loe40-leak", 0.6)]
OPTIONAL_SCENARIOS = [
    ("additive-periodic", "periodic additive actuator fault"),
    ("loe30-leak-transport1s", "loe30-leak with a 1 s pipe dead time (not in the paper's model)"),
]
DEFAULT_ZOOM = (75.0, 120.0)
POST_FAULT_S = 30.0  # tank-sim's max_abs_error_fault_m window: first fault start .. last fault end + 30 s
U_SCALE = 1e4  # plot flows in 1e-4 m^3/s
U_LABEL = r"flow [$10^{-4}$ m$^3$/s]"
COLOR = {"nominal": "tab:blue", "ftc": "tab:red", "ref": "black", "uadd": "tab:green"}
LABEL = {"nominal": "nominal", "ftc": "FTC (Lyapunov redesign)"}


class InputError(Exception):
    pass


class Run:
    """One CSV, full resolution for metrics, downsampled for plotting."""

    def __init__(self, path, every):
        self.path = path
        try:
            with open(path, encoding="ascii") as f:
                header = f.readline().strip().split(",")
                if header != COLUMNS:
                    raise InputError(f"{path}: unexpected header {header}, expected {','.join(COLUMNS)}")
                data = np.loadtxt(f, delimiter=",", ndmin=2)
        except OSError as e:
            raise InputError(f"{path}: cannot read: {e.strerror}") from e
        except ValueError as e:
            raise InputError(f"{path}: malformed CSV: {e}") from e
        if data.shape[0] < 2 or data.shape[1] != len(COLUMNS):
            raise InputError(f"{path}: expected >= 2 rows of {len(COLUMNS)} columns, got shape {data.shape}")
        full = {name: data[:, i] for i, name in enumerate(COLUMNS)}
        if not np.all(np.diff(full["t"]) > 0):
            raise InputError(f"{path}: column t is not strictly increasing "
                             "(a broken or stale tank-sim build?)")
        if not np.all(np.isfinite(data)):
            raise InputError(f"{path}: non-finite values in the CSV")
        self.full = full
        self.d = {name: col[::every] for name, col in full.items()}
        self.intervals = alpha_intervals(full["t"], full["alpha"])

    def max_abs_error(self, t0, t1):
        t = self.full["t"]
        m = (t >= t0) & (t <= t1)
        return float(np.max(np.abs(self.full["xref"][m] - self.full["x"][m]))) if m.any() else float("nan")


def alpha_intervals(t, alpha):
    """[(t_start, t_end)] of the maximal runs where alpha < 1."""
    faulty = alpha < 1.0 - 1e-12
    if not faulty.any():
        return []
    edges = np.diff(faulty.astype(np.int8))
    starts = list(np.flatnonzero(edges == 1) + 1)
    ends = list(np.flatnonzero(edges == -1) + 1)
    if faulty[0]:
        starts.insert(0, 0)
    if faulty[-1]:
        ends.append(len(t) - 1)
    return [(float(t[s]), float(t[e])) for s, e in zip(starts, ends)]


def scenario_file_intervals(scenarios_dir, scenario):
    path = os.path.join(scenarios_dir, scenario + ".json") if scenarios_dir else None
    if not path or not os.path.isfile(path):
        return []
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
        return [(float(f["start_s"]), float(f["end_s"]), f.get("type", "fault")) for f in doc.get("faults", [])]
    except (OSError, ValueError, KeyError, TypeError) as e:
        print(f"figures.py: warning: {path}: cannot read fault windows: {e}", file=sys.stderr)
        return []


class Loader:
    def __init__(self, runs_dir, every, scenarios_dir):
        self.runs_dir = runs_dir
        self.every = every
        self.scenarios_dir = scenarios_dir
        self.cache = {}

    def path(self, scenario, mode):
        return os.path.join(self.runs_dir, f"{scenario}.{mode}.csv")

    def exists(self, scenario, mode):
        return os.path.isfile(self.path(scenario, mode))

    def get(self, scenario, mode):
        key = (scenario, mode)
        if key not in self.cache:
            p = self.path(scenario, mode)
            if not os.path.isfile(p):
                raise InputError(f"required CSV {p} is missing "
                                 "(run hil/scripts/run_scenarios.sh TANK_SIM RUNS_DIR first)")
            self.cache[key] = Run(p, self.every)
        return self.cache[key]

    def faults(self, scenario, runs):
        """Shaded windows: alpha < 1 from the CSVs, plus scenario-file faults not covered by them."""
        alpha = sorted({iv for r in runs for iv in r.intervals})
        from_file = scenario_file_intervals(self.scenarios_dir, scenario)
        shaded = []
        for a, b in alpha:
            kinds = [k.replace("_", " ") for a2, b2, k in from_file if a2 >= a - 0.01 and b2 <= b + 0.01]
            text = " + ".join(dict.fromkeys(kinds)) if kinds else "fault"
            shaded.append((a, b, f"{text} ($\\alpha<1$ in CSV)"))
        for a, b, kind in from_file:
            if not any(a >= a2 - 0.01 and b <= b2 + 0.01 for a2, b2 in alpha):
                shaded.append((a, b, f"{kind.replace('_', ' ')} fault (scenario file)"))
        return shaded


def zoom_window(faults):
    if not faults:
        return DEFAULT_ZOOM
    a = min(f[0] for f in faults)
    b = max(f[1] for f in faults)
    return (min(DEFAULT_ZOOM[0], a - 5.0), max(DEFAULT_ZOOM[1], b + POST_FAULT_S))


def error_window(faults):
    a = min(f[0] for f in faults)
    b = max(f[1] for f in faults)
    return a, b + POST_FAULT_S


def shade(ax, faults, label=True):
    seen = set()
    for a, b, text in faults:
        color = "tab:orange" if "alpha" in text else "tab:purple"
        ax.axvspan(a, b, color=color, alpha=0.15, lw=0,
                   label=text if label and text not in seen else None)
        seen.add(text)


def window_mask(t, window):
    return (t >= window[0]) & (t <= window[1])


def set_ylim_to(ax, series, window, t, pad=0.1):
    m = window_mask(t, window)
    lo = min(float(np.min(s[m])) for s in series)
    hi = max(float(np.max(s[m])) for s in series)
    span = hi - lo if hi > lo else max(abs(hi), 1e-9)
    ax.set_ylim(lo - pad * span, hi + pad * span)


def finish(fig, out_dir, name, written):
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    written.append(path)


def fig3(loader, out_dir, written):
    nom = loader.get("fault-free", "nominal")
    ftc = loader.get("fault-free", "ftc") if loader.exists("fault-free", "ftc") else None
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, constrained_layout=True)
    d = nom.d
    ax1.plot(d["t"], d["xref"], color=COLOR["ref"], ls="--", lw=1.2, label=r"reference $x_{ref}$")
    ax1.plot(d["t"], d["x"], color=COLOR["nominal"], lw=1.6, label="level $x$, nominal")
    ax2.plot(d["t"], d["u"] * U_SCALE, color=COLOR["nominal"], lw=1.6, label="pump command $u$, nominal")
    if ftc is not None:
        f = ftc.d
        ax1.plot(f["t"], f["x"], color=COLOR["ftc"], lw=1.2, ls="-.", label="level $x$, FTC")
        ax2.plot(f["t"], f["u"] * U_SCALE, color=COLOR["ftc"], lw=1.2, ls="-.", label="pump command $u$, FTC")
    ax1.set_ylabel("level [m]")
    ax1.set_title("Fault-free response (paper Fig. 3): level")
    ax1.legend(loc="lower right")
    ax1.grid(alpha=0.3)
    ax2.set_ylabel(U_LABEL)
    ax2.set_xlabel("time [s]")
    ax2.set_title("Pump command (saturates at the pump limit during the rise)")
    ax2.legend(loc="upper right")
    ax2.grid(alpha=0.3)
    ax2.set_xlim(d["t"][0], d["t"][-1])
    finish(fig, out_dir, "fig3_fault_free.png", written)


def comparison_figure(loader, scenario, title, out_name, out_dir, written):
    """2x2: level full / level zoom / u full / u, u_add zoom, nominal vs FTC."""
    nom = loader.get(scenario, "nominal")
    ftc = loader.get(scenario, "ftc")
    faults = loader.faults(scenario, [nom, ftc])
    zoom = zoom_window(faults)
    ew = error_window(faults) if faults else zoom
    e_nom, e_ftc = nom.max_abs_error(*ew), ftc.max_abs_error(*ew)
    n, f = nom.d, ftc.d

    fig, axs = plt.subplots(2, 2, figsize=(13, 8), constrained_layout=True,
                            gridspec_kw={"width_ratios": [1.25, 1]})
    (a_full, a_zoom), (u_full, u_zoom) = axs
    for ax, window in ((a_full, None), (a_zoom, zoom)):
        shade(ax, faults, label=ax is a_full)
        ax.plot(n["t"], n["xref"], color=COLOR["ref"], ls="--", lw=1.0, label=r"$x_{ref}$")
        ax.plot(n["t"], n["x"], color=COLOR["nominal"], lw=1.5,
                label=f"{LABEL['nominal']} (max |e| {e_nom * 1e3:.1f} mm)")
        ax.plot(f["t"], f["x"], color=COLOR["ftc"], lw=1.5,
                label=f"{LABEL['ftc']} (max |e| {e_ftc * 1e3:.1f} mm)")
        ax.set_ylabel("level $x$ [m]")
        ax.grid(alpha=0.3)
    a_full.set_xlim(n["t"][0], n["t"][-1])
    a_full.set_title("Level, whole run")
    a_full.legend(loc="lower right", fontsize=9)
    a_zoom.set_xlim(*zoom)
    set_ylim_to(a_zoom, [n["x"], f["x"], n["xref"]], zoom, n["t"])
    a_zoom.set_title(f"Level, zoom on the fault window {zoom[0]:.0f}-{zoom[1]:.0f} s")
    a_zoom.annotate(f"max |e| in {ew[0]:.0f}-{ew[1]:.0f} s:\nnominal {e_nom * 1e3:.2f} mm\n"
                    f"FTC {e_ftc * 1e3:.2f} mm (x{e_ftc / e_nom:.2f})",
                    xy=(0.98, 0.04), xycoords="axes fraction", ha="right", va="bottom", fontsize=9,
                    bbox=dict(boxstyle="round", fc="white", ec="0.7"))

    for ax in (u_full, u_zoom):
        shade(ax, faults, label=False)
        ax.plot(n["t"], n["u"] * U_SCALE, color=COLOR["nominal"], lw=1.4, label="$u$, nominal")
        ax.plot(f["t"], f["u"] * U_SCALE, color=COLOR["ftc"], lw=1.4, label="$u$, FTC")
        ax.plot(f["t"], f["u_add"] * U_SCALE, color=COLOR["uadd"], lw=1.2, ls="--",
                label=r"$u_{add}$ (FTC redesign term)")
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_ylabel(U_LABEL)
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    u_full.set_xlim(n["t"][0], n["t"][-1])
    # u is saturated to the pump range, u_add is not: at start-up it is orders of
    # magnitude above the pump limit and would flatten everything else.
    u_top = max(float(np.max(n["u"])), float(np.max(f["u"]))) * U_SCALE
    u_bot = min(0.0, float(np.min(n["u"])), float(np.min(f["u"]))) * U_SCALE
    u_full.set_ylim(u_bot - 0.05 * (u_top - u_bot), u_top * 1.3)
    big = f["u_add"] * U_SCALE > u_top * 1.3
    if big.any():
        u_full.annotate(f"$u_{{add}}$ off scale until t = {f['t'][big][-1]:.1f} s\n"
                        f"(peak {np.max(ftc.full['u_add']):.3g} m$^3$/s; $u$ saturates at the pump limit)",
                        xy=(0.22, 0.72), xycoords="axes fraction", ha="left", va="center", fontsize=9,
                        bbox=dict(boxstyle="round", fc="white", ec="0.7"))
    u_full.set_title("Control, whole run")
    u_full.legend(loc="upper right", fontsize=9)
    u_zoom.set_xlim(*zoom)
    set_ylim_to(u_zoom, [n["u"] * U_SCALE, f["u"] * U_SCALE, f["u_add"] * U_SCALE], zoom, n["t"])
    u_zoom.set_title("Control, fault window")
    fig.suptitle(title, fontsize=13)
    finish(fig, out_dir, out_name, written)
    return e_nom, e_ftc


def summary_figure(loader, out_dir, written):
    fig, axs = plt.subplots(2, 3, figsize=(15, 7.5), constrained_layout=True, sharex=True, sharey="row")
    lims = []
    for col, (scenario, alpha) in enumerate(LOE_SCENARIOS):
        nom = loader.get(scenario, "nominal")
        ftc = loader.get(scenario, "ftc")
        faults = loader.faults(scenario, [nom, ftc])
        zoom = zoom_window(faults)
        ew = error_window(faults) if faults else zoom
        e_nom, e_ftc = nom.max_abs_error(*ew), ftc.max_abs_error(*ew)
        n, f = nom.d, ftc.d
        top, bot = axs[0, col], axs[1, col]
        shade(top, faults, label=col == 0)
        shade(bot, faults, label=False)
        top.plot(n["t"], n["xref"], color=COLOR["ref"], ls="--", lw=1.0, label=r"$x_{ref}$")
        top.plot(n["t"], n["x"], color=COLOR["nominal"], lw=1.5, label=LABEL["nominal"])
        top.plot(f["t"], f["x"], color=COLOR["ftc"], lw=1.5, label=LABEL["ftc"])
        top.set_title(f"{scenario}: $\\alpha$ = {alpha:g} + leak\n"
                      f"max |e|: nominal {e_nom * 1e3:.1f} mm, FTC {e_ftc * 1e3:.1f} mm", fontsize=11)
        bot.plot(n["t"], n["u"] * U_SCALE, color=COLOR["nominal"], lw=1.4, label="$u$, nominal")
        bot.plot(f["t"], f["u"] * U_SCALE, color=COLOR["ftc"], lw=1.4, label="$u$, FTC")
        bot.plot(f["t"], f["u_add"] * U_SCALE, color=COLOR["uadd"], lw=1.2, ls="--", label=r"$u_{add}$")
        bot.axhline(0.0, color="0.5", lw=0.6)
        bot.set_xlabel("time [s]")
        top.grid(alpha=0.3)
        bot.grid(alpha=0.3)
        m = window_mask(n["t"], zoom)
        lims.append((zoom,
                     min(n["x"][m].min(), f["x"][m].min()), max(n["x"][m].max(), f["x"][m].max(), 0.4),
                     min((f["u_add"][m] * U_SCALE).min(), (n["u"][m] * U_SCALE).min(), (f["u"][m] * U_SCALE).min()),
                     max((f["u"][m] * U_SCALE).max(), (n["u"][m] * U_SCALE).max(), (f["u_add"][m] * U_SCALE).max())))
    zoom = (min(z[0][0] for z in lims), max(z[0][1] for z in lims))
    xlo, xhi = min(z[1] for z in lims), max(z[2] for z in lims)
    ulo, uhi = min(z[3] for z in lims), max(z[4] for z in lims)
    axs[0, 0].set_xlim(*zoom)
    axs[0, 0].set_ylim(xlo - 0.08 * (xhi - xlo), xhi + 0.08 * (xhi - xlo))
    axs[1, 0].set_ylim(ulo - 0.08 * (uhi - ulo), uhi + 0.08 * (uhi - ulo))
    axs[0, 0].set_ylabel("level $x$ [m]")
    axs[1, 0].set_ylabel(U_LABEL)
    axs[0, 0].legend(loc="lower right", fontsize=9)
    axs[1, 0].legend(loc="upper right", fontsize=9)
    fig.suptitle("Loss of effectiveness + leak for 80-90 s: nominal vs FTC, three fault sizes", fontsize=13)
    finish(fig, out_dir, "fig_summary_alpha.png", written)


def main(argv=None):
    here = os.path.dirname(os.path.abspath(__file__))
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", required=True, help="directory with SCENARIO.MODE.csv files")
    p.add_argument("--out", required=True, help="directory to write the PNGs to (created if missing)")
    p.add_argument("--every", type=int, default=10, help="plot every Nth row (default 10, i.e. 10 ms)")
    p.add_argument("--scenarios", default=os.path.normpath(os.path.join(here, "..", "..", "config", "scenarios")),
                   help="scenario JSON directory, for fault windows not visible in alpha (default: %(default)s)")
    args = p.parse_args(argv)
    if args.every < 1:
        p.error("--every must be >= 1")
    if not os.path.isdir(args.runs):
        print(f"figures.py: error: --runs {args.runs}: no such directory", file=sys.stderr)
        return 1

    loader = Loader(args.runs, args.every, args.scenarios)
    required = [("fault-free", "nominal")] + [(s, m) for s, _ in LOE_SCENARIOS for m in ("nominal", "ftc")]
    missing = [loader.path(s, m) for s, m in required if not loader.exists(s, m)]
    if missing:
        print("figures.py: error: required CSV(s) missing:\n  " + "\n  ".join(missing) +
              "\n(run hil/scripts/run_scenarios.sh TANK_SIM RUNS_DIR first)", file=sys.stderr)
        return 1

    os.makedirs(args.out, exist_ok=True)
    written = []
    try:
        fig3(loader, args.out, written)
        for scenario, alpha in LOE_SCENARIOS:
            e_nom, e_ftc = comparison_figure(
                loader, scenario,
                f"{scenario}: loss of effectiveness $\\alpha$ = {alpha:g} and a leak, 80-90 s (paper Figs. 4-5)",
                f"fig4_5_{scenario}.png", args.out, written)
            print(f"{scenario}: max |e| nominal {e_nom * 1e3:.2f} mm, FTC {e_ftc * 1e3:.2f} mm, "
                  f"ratio {e_ftc / e_nom:.3f}")
        summary_figure(loader, args.out, written)
        for scenario, what in OPTIONAL_SCENARIOS:
            if loader.exists(scenario, "nominal") and loader.exists(scenario, "ftc"):
                e_nom, e_ftc = comparison_figure(loader, scenario, f"{scenario}: {what}",
                                                 f"fig_{scenario}.png", args.out, written)
                print(f"{scenario}: max |e| nominal {e_nom * 1e3:.2f} mm, FTC {e_ftc * 1e3:.2f} mm, "
                      f"ratio {e_ftc / e_nom:.3f}")
            else:
                print(f"figures.py: note: skipping {scenario} (needs {scenario}.nominal.csv and "
                      f"{scenario}.ftc.csv)", file=sys.stderr)
    except InputError as e:
        print(f"figures.py: error: {e}", file=sys.stderr)
        return 1
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
