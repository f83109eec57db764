"""figures.py's figures: one function per figure over a Loader of tank-sim's runs
(figures_runs.py), each law in its row's colour and labels."""

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tank_names  # noqa: E402  (hil/scripts, generated from the C++ tables)
from figures_runs import MODES, InputError  # noqa: E402
from scenario_file import fmt_s  # noqa: E402

LOE_SCENARIOS = [("loe20-leak", 0.8), ("loe30-leak", 0.7), ("loe40-leak", 0.6)]
TAU_SCENARIOS = ["loe30-leak", "loe30-leak-transport1s", "loe30-leak-transport2s", "loe30-leak-transport4s",
                 "loe30-leak-transport8s"]
DELTA_SCENARIOS = [("loe30-leak", (70.0, 125.0)), ("loe30-leak-transport4s", (70.0, 140.0)),
                   ("loe30-leak-outlet+10pct", None)]
U_SCALE = 1e4  # plot flows in 1e-4 m^3/s
U_LABEL = r"flow [$10^{-4}$ m$^3$/s]"
# Each law's colour and labels are its row's (control_mode.hpp); the reference and the FTC term have their own.
COLOR = {m: i["plot_colour"] for m, i in tank_names.CONTROL_MODES_INFO.items()} | {"ref": "black", "uadd": "tab:orange"}
LABEL = {m: i["label"] for m, i in tank_names.CONTROL_MODES_INFO.items()}
SHORT = {m: i["short_label"] for m, i in tank_names.CONTROL_MODES_INFO.items()}


def shade(ax, windows, label=True):
    for a, b, text in windows:
        ax.axvspan(a, b, color="tab:purple" if "additive" in text else "tab:orange", alpha=0.15, lw=0,
                   label=f"fault: {text}" if label else None)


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
    runs = loader.runs("fault-free")
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, constrained_layout=True)
    first = next(iter(runs.values())).d
    ax1.plot(first["t_s"], first["setpoint_m"], color=COLOR["ref"], ls="--", lw=1.2, label=r"reference $x_{ref}$")
    for i, (mode, r) in enumerate(runs.items()):
        lw = 1.6 - 0.3 * i
        ax1.plot(r.d["t_s"], r.d["level_m"], color=COLOR[mode], lw=lw, label=f"level $x$, {SHORT[mode]}")
        ax2.plot(r.d["t_s"], r.d["u_m3_s"] * U_SCALE, color=COLOR[mode], lw=lw, label=f"pump command $u$, {SHORT[mode]}")
    ax1.set_ylabel("level [m]")
    ax1.set_title("Fault-free response (paper Fig. 3): level")
    ax1.legend(loc="lower right")
    ax1.grid(alpha=0.3)
    ax2.set_ylabel(U_LABEL)
    ax2.set_xlabel("time [s]")
    ax2.set_title("Pump command (saturates at the pump limit during the rise)")
    ax2.legend(loc="upper right")
    ax2.grid(alpha=0.3)
    ax2.set_xlim(first["t_s"][0], first["t_s"][-1])
    finish(fig, out_dir, "fig3_fault_free.png", written)


def comparison_figure(loader, scenario, title, out_name, out_dir, written):
    """2x2: level whole run / level zoom / u whole run / u zoom, every law with a CSV."""
    runs = loader.runs(scenario)
    if not runs:
        raise InputError(f"no CSV of {scenario} in {loader.runs_dir}")
    sc = loader.scenario(scenario)
    any_run = next(iter(runs.values()))
    t_end = any_run.t_end
    windows = sc.windows(t_end)
    zoom = sc.zoom(t_end) or (0.0, t_end)
    ew = sc.error_window(t_end) or zoom
    t = any_run.d["t_s"]

    fig, axs = plt.subplots(2, 2, figsize=(13, 8), constrained_layout=True,
                            gridspec_kw={"width_ratios": [1.25, 1]})
    (a_full, a_zoom), (u_full, u_zoom) = axs
    for ax in (a_full, a_zoom):
        shade(ax, windows, label=ax is a_full)
        ax.plot(t, any_run.d["setpoint_m"], color=COLOR["ref"], ls="--", lw=1.0, label=r"$x_{ref}$")
        for mode, r in runs.items():
            ax.plot(r.d["t_s"], r.d["level_m"], color=COLOR[mode], lw=1.4,
                    label=f"{LABEL[mode]} (max |e| {r.max_abs_error * 1e3:.1f} mm)")
        ax.set_ylabel("level $x$ [m]")
        ax.grid(alpha=0.3)
    a_full.set_xlim(0.0, t_end)
    a_full.set_title("Level, whole run")
    a_full.legend(loc="lower right", fontsize=8)
    a_zoom.set_xlim(*zoom)
    set_ylim_to(a_zoom, [r.d["level_m"] for r in runs.values()] + [any_run.d["setpoint_m"]], zoom, t)
    a_zoom.set_title(f"Level, {fmt_s(zoom[0])}-{fmt_s(zoom[1])} s ({sc.fault_text(t_end)})")
    text = f"max |e| in {fmt_s(ew[0])}-{fmt_s(ew[1])} s:\n" + "\n".join(
        f"{SHORT[m]} {r.max_abs_error * 1e3:.2f} mm" for m, r in runs.items())
    a_zoom.annotate(text, xy=(0.98, 0.04), xycoords="axes fraction", ha="right", va="bottom", fontsize=9,
                    bbox=dict(boxstyle="round", fc="white", ec="0.7"))

    for ax in (u_full, u_zoom):
        shade(ax, windows, label=False)
        for mode, r in runs.items():
            ax.plot(r.d["t_s"], r.d["u_m3_s"] * U_SCALE, color=COLOR[mode], lw=1.3, label=f"$u$, {SHORT[mode]}")
        if "ftc" in runs:
            ax.plot(runs["ftc"].d["t_s"], runs["ftc"].d["u_add_m3_s"] * U_SCALE, color=COLOR["uadd"], lw=1.1, ls="--",
                    label=r"$u_{add}$ (FTC redesign term)")
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_ylabel(U_LABEL)
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    u_full.set_xlim(0.0, t_end)
    # u is saturated to the pump range, u_add is not: at start-up it is orders of
    # magnitude above the pump limit and would flatten everything else.
    u_top = max(float(np.max(r.d["u_m3_s"])) for r in runs.values()) * U_SCALE
    u_bot = min([0.0] + [float(np.min(r.d["u_m3_s"])) for r in runs.values()]) * U_SCALE
    u_full.set_ylim(u_bot - 0.05 * (u_top - u_bot), u_top * 1.3)
    if "ftc" in runs:
        f = runs["ftc"].d
        lo = u_bot - 0.05 * (u_top - u_bot)
        big = (f["u_add_m3_s"] * U_SCALE > u_top * 1.3) | (f["u_add_m3_s"] * U_SCALE < lo)
        if big.any():
            spans = int(np.count_nonzero(np.diff(big.astype(np.int8)) == 1)) + int(big[0])
            when = (f"until t = {f['t_s'][big][-1]:.1f} s" if spans == 1 and big[0]
                    else f"in {spans} span{'s' if spans > 1 else ''}, {f['t_s'][big][0]:.0f}-{f['t_s'][big][-1]:.0f} s")
            u_full.annotate(f"$u_{{add}}$ off scale {when}\n"
                            f"({np.min(f['u_add_m3_s']):.3g} to {np.max(f['u_add_m3_s']):.3g} m$^3$/s; "
                            "$u$ saturates at the pump limits)",
                            xy=(0.22, 0.72), xycoords="axes fraction", ha="left", va="center", fontsize=9,
                            bbox=dict(boxstyle="round", fc="white", ec="0.7"))
    u_full.set_title("Control, whole run")
    u_full.legend(loc="upper right", fontsize=8)
    u_zoom.set_xlim(*zoom)
    zoom_series = [r.d["u_m3_s"] * U_SCALE for r in runs.values()]
    m = window_mask(t, zoom)
    u_lo = min(float(np.min(z[m])) for z in zoom_series)
    u_hi = max(float(np.max(z[m])) for z in zoom_series)
    if "ftc" in runs:
        # u_add within the pump's scale: where the paper's law runs away (a limit cycle) it
        # would flatten the flows that reach the pump.
        add = runs["ftc"].d["u_add_m3_s"] * U_SCALE
        margin = 0.5 * max(u_hi - u_lo, 1e-9)
        clipped = np.clip(add, u_lo - margin, u_hi + margin)
        zoom_series.append(clipped)
        if np.any(clipped[m] != add[m]):
            u_zoom.annotate(f"$u_{{add}}$ clipped: {np.min(add[m]) / U_SCALE:.3g} to "
                            f"{np.max(add[m]) / U_SCALE:.3g} m$^3$/s here",
                            xy=(0.98, 0.96), xycoords="axes fraction", ha="right", va="top", fontsize=9,
                            bbox=dict(boxstyle="round", fc="white", ec="0.7"))
    set_ylim_to(u_zoom, zoom_series, zoom, t)
    u_zoom.set_title(f"Control, {fmt_s(zoom[0])}-{fmt_s(zoom[1])} s")
    fig.suptitle(title, fontsize=13)
    finish(fig, out_dir, out_name, written)
    return {m: r.max_abs_error for m, r in runs.items()}


def summary_figure(loader, out_dir, written):
    fig, axs = plt.subplots(2, 3, figsize=(15, 7.5), constrained_layout=True, sharex=True, sharey="row")
    lims = []
    for col, (scenario, alpha) in enumerate(LOE_SCENARIOS):
        runs = loader.runs(scenario)
        sc = loader.scenario(scenario)
        any_run = next(iter(runs.values()))
        windows = sc.windows(any_run.t_end)
        zoom = sc.zoom(any_run.t_end)
        top, bot = axs[0, col], axs[1, col]
        shade(top, windows, label=col == 0)
        shade(bot, windows, label=False)
        top.plot(any_run.d["t_s"], any_run.d["setpoint_m"], color=COLOR["ref"], ls="--", lw=1.0, label=r"$x_{ref}$")
        for mode, r in runs.items():
            top.plot(r.d["t_s"], r.d["level_m"], color=COLOR[mode], lw=1.4, label=LABEL[mode])
            bot.plot(r.d["t_s"], r.d["u_m3_s"] * U_SCALE, color=COLOR[mode], lw=1.3, label=f"$u$, {SHORT[mode]}")
        if "ftc" in runs:
            bot.plot(runs["ftc"].d["t_s"], runs["ftc"].d["u_add_m3_s"] * U_SCALE, color=COLOR["uadd"], lw=1.1, ls="--",
                     label=r"$u_{add}$ (FTC)")
        top.set_title(f"{scenario}: $\\alpha$ = {alpha:g} + leak, {sc.fault_text(any_run.t_end)}\nmax |e|: " +
                      ", ".join(f"{SHORT[m]} {r.max_abs_error * 1e3:.1f} mm" for m, r in runs.items()),
                      fontsize=10)
        bot.axhline(0.0, color="0.5", lw=0.6)
        bot.set_xlabel("time [s]")
        top.grid(alpha=0.3)
        bot.grid(alpha=0.3)
        m = window_mask(any_run.d["t_s"], zoom)
        xs = [r.d["level_m"][m] for r in runs.values()]
        us = [r.d["u_m3_s"][m] * U_SCALE for r in runs.values()]
        if "ftc" in runs:
            us.append(runs["ftc"].d["u_add_m3_s"][m] * U_SCALE)
        lims.append((zoom, min(s.min() for s in xs), max(max(s.max() for s in xs), 0.4),
                     min(s.min() for s in us), max(s.max() for s in us)))
    zoom = (min(z[0][0] for z in lims), max(z[0][1] for z in lims))
    xlo, xhi = min(z[1] for z in lims), max(z[2] for z in lims)
    ulo, uhi = min(z[3] for z in lims), max(z[4] for z in lims)
    axs[0, 0].set_xlim(*zoom)
    axs[0, 0].set_ylim(xlo - 0.08 * (xhi - xlo), xhi + 0.08 * (xhi - xlo))
    axs[1, 0].set_ylim(ulo - 0.08 * (uhi - ulo), uhi + 0.08 * (uhi - ulo))
    axs[0, 0].set_ylabel("level $x$ [m]")
    axs[1, 0].set_ylabel(U_LABEL)
    axs[0, 0].legend(loc="lower right", fontsize=8)
    axs[1, 0].legend(loc="upper right", fontsize=8)
    fig.suptitle(f"Loss of effectiveness + leak: the three laws, three fault sizes "
                 f"({fmt_s(zoom[0])}-{fmt_s(zoom[1])} s)", fontsize=13)
    finish(fig, out_dir, "fig_summary_alpha.png", written)


def tau_figure(loader, out_dir, written):
    """max |e| (tank-sim's fault window) against tau, with the causal floor |delta_on| tau."""
    present = [s for s in TAU_SCENARIOS if loader.modes(s)]
    if len(present) < 2:
        print("figures.py: note: skipping fig_tau_max_error.png (needs loe30-leak and its transport runs)",
              file=sys.stderr)
        return None
    rows = []
    for s in present:
        sc = loader.scenario(s)
        errs = {m: loader.metrics(s, m).get("max_abs_error_fault_m") for m in loader.modes(s)}
        # The active law's own |delta_on| (its level is at the setpoint at the onset; the others' need not be:
        # the ftc law is in a limit cycle at tau >= 4 s, the nominal law still rings at 8 s).
        own = loader.get(s, "active_ftc").delta_on if "active_ftc" in errs else float("nan")
        rows.append((sc.tau_s, sc.tau_hat_s, s, errs, own))
    rows.sort()
    taus = np.array([r[0] for r in rows])
    # |delta_on| of the fault on the settled tank, no dead time: loe30-leak's first fault step.
    base = next((r for r in rows if r[0] == 0.0), None)
    if base is None:
        raise InputError("fig_tau_max_error.png needs loe30-leak (tau = 0) for |delta_on|")
    delta_on = loader.get(base[2], "nominal" if "nominal" in base[3] else next(iter(base[3]))).delta_on

    fig, ax = plt.subplots(figsize=(8.5, 5.5), constrained_layout=True)
    for mode in MODES:
        pts = [(r[0], r[3][mode]) for r in rows if r[3].get(mode) is not None]
        if pts:
            ax.plot([p[0] for p in pts], [p[1] * 1e3 for p in pts], "o-", color=COLOR[mode], lw=1.6,
                    label=LABEL[mode])
    grid = np.linspace(0.0, float(taus.max()), 50)
    ax.plot(grid, delta_on * grid * 1e3, color="0.2", lw=1.4, ls="--",
            label=f"causal floor $|\\delta_{{on}}|\\,\\tau$ ($|\\delta_{{on}}|$ = {delta_on * 1e3:.2f} mm/s)")
    ax.plot(grid, (1.5 * delta_on * grid + 1e-3) * 1e3, color="0.6", lw=1.0, ls=":",
            label=r"goal for active FTC: $1.5\,|\delta_{on}|\,\tau$ + 1 mm")
    ax.set_xlabel(r"pipe dead time $\tau$ [s] (controller's $\hat\tau = \tau$)")
    ax.set_ylabel("max |e| from fault start to 30 s after its end [mm]")
    ax.set_title("loe30-leak: largest deviation against the pipe's dead time")
    ax.set_xticks(taus)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=9)
    finish(fig, out_dir, "fig_tau_max_error.png", written)

    modes = [m for m in MODES if any(r[3].get(m) is not None for r in rows)]
    print()
    print("| tau [s] | tau_hat [s] | scenario | " + " | ".join(f"max err {SHORT[m]} [mm]" for m in modes) +
          " | floor abs(delta_on) tau [mm] | active / floor | active's own abs(delta_on) [mm/s] |")
    print("|---:|---:|---|" + "---:|" * len(modes) + "---:|---:|---:|")
    for tau, tau_hat, s, errs, own in rows:
        floor = delta_on * tau
        act = errs.get("active_ftc")
        ratio = f"{act / floor:.2f}" if act is not None and floor > 0 else "n/a"
        cells = [f"{errs[m] * 1e3:.2f}" if errs.get(m) is not None else "-" for m in modes]
        print(f"| {fmt_s(tau)} | {fmt_s(tau_hat)} | {s} | " + " | ".join(cells) +
              f" | {floor * 1e3:.2f} | {ratio} | {own * 1e3:.3f} |")
    print(f"abs(delta_on) = {delta_on * 1e3:.3f} mm/s: the true delta (CSV) at loe30-leak's first fault step")
    print()
    return delta_on


def delta_figure(loader, out_dir, written):
    """The observer's delta_hat against the true lumped fault delta, active FTC runs."""
    present = [(s, w) for s, w in DELTA_SCENARIOS if loader.exists(s, "active_ftc")]
    if not present:
        print("figures.py: note: skipping fig_delta_hat.png (needs SCENARIO.active_ftc.csv)", file=sys.stderr)
        return
    fig, axs = plt.subplots(len(present), 1, figsize=(11, 3.6 * len(present)), constrained_layout=True)
    axs = np.atleast_1d(axs)
    for ax, (s, window) in zip(axs, present):
        r = loader.get(s, "active_ftc")
        sc = loader.scenario(s)
        window = window or (0.0, r.t_end)
        shade(ax, sc.windows(r.t_end), label=True)
        d = r.d
        ax.plot(d["t_s"], d["delta_m_s"] * 1e3, color="black", lw=1.2, label=r"true $\delta$ (plant, controller's model)")
        ax.plot(d["t_s"], d["delta_hat_m_s"] * 1e3, color=COLOR["active_ftc"], lw=1.4, ls="--",
                label=r"observer's $\hat\delta$")
        if r.detected_s is not None:
            ax.axvline(r.detected_s, color="tab:red", lw=1.0, ls=":",
                       label=f"fault_detected first set at {r.detected_s:.3f} s")
        ax.set_xlim(*window)
        set_ylim_to(ax, [d["delta_m_s"] * 1e3, d["delta_hat_m_s"] * 1e3], window, d["t_s"])
        ax.set_ylabel("level rate [mm/s]")
        tau = f"$\\tau$ = {fmt_s(sc.tau_s)} s, $\\hat\\tau$ = {fmt_s(sc.tau_hat_s)} s"
        ax.set_title(f"{s} (active FTC; {tau}; {sc.fault_text(r.t_end)})", fontsize=11)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    axs[-1].set_xlabel("time [s]")
    fig.suptitle(r"Lumped fault: the extended-state observer's $\hat\delta$ against the true $\delta$", fontsize=13)
    finish(fig, out_dir, "fig_delta_hat.png", written)


# fig_residuals.png: the diagnosis scenarios, found by their name in the runs (run_scenarios.sh runs every
# config/scenarios/diag-*.json), under the law that accommodates what the diagnosis isolates.
RESIDUAL_PREFIX = "diag-"
RESIDUAL_MODE = "active_ftc"
RESIDUAL_PRE_S = 15.0  # of fault-free residuals before the fault, to show their noise floor
CLASS_RANK = {c: i for i, c in enumerate(tank_names.FAULT_CLASSES)}


def set_ylim_finite(ax, series, t, window, pad=0.12, floor=None):
    """set_ylim_to over the finite values only (the twin and r_p are NaN where not defined); `floor`: the
    smallest span shown, so that a quiet residual's noise is not blown up to the panel's height."""
    m = window_mask(t, window)
    vals = np.concatenate([s[m][np.isfinite(s[m])] for s in series]) if series else np.array([])
    if vals.size == 0:
        return
    lo, hi = float(vals.min()), float(vals.max())
    if floor is not None and hi - lo < floor:
        mid = 0.5 * (hi + lo)
        lo, hi = mid - 0.5 * floor, mid + 0.5 * floor
    span = hi - lo if hi > lo else max(abs(hi), 1e-9)
    ax.set_ylim(lo - pad * span, hi + pad * span)


def mark_changes(axes, changes, window):
    """A vertical line on every panel at each change of the safety state or the isolated class (the state's
    colour when the state changed, black for the class alone), labelled on the first panel."""
    shown = []  # (t, the new state or None, the new class or None)
    for prev, cur in zip(changes, changes[1:]):
        if window[0] <= cur[0] <= window[1]:
            shown.append((cur[0], cur[1] if cur[1] != prev[1] else None, cur[2] if cur[2] != prev[2] else None))
    for k, (t, state, fault_class) in enumerate(shown):
        colour = tank_names.SAFETY_STATES_INFO[state]["colour"] if state in tank_names.SAFETY_STATES_INFO else "black"
        for ax in axes:
            ax.axvline(t, color=colour, lw=1.1, ls="--" if state else ":")
        what = ", ".join(x for x in (f"class {fault_class}" if fault_class else None,
                                     f"state {state}" if state else None) if x)
        axes[0].annotate(f"{t:.2f} s: {what}", xy=(t, 0.97 - 0.13 * k), xycoords=("data", "axes fraction"),
                         xytext=(3, 0), textcoords="offset points", ha="left", va="top", fontsize=8, color=colour,
                         bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none", alpha=0.8))


def residual_figure(loader, out_dir, written):
    """Per diagnosis scenario (a row), active FTC: the level with the twin, the pump, mass-balance and jump
    residuals, the fault window shaded and each change of safety state or class marked."""
    names = [s for s in loader.scenarios_in_runs(RESIDUAL_MODE) if s.startswith(RESIDUAL_PREFIX)]
    if not names:
        print(f"figures.py: note: skipping fig_residuals.png (no {RESIDUAL_PREFIX}*.{RESIDUAL_MODE}.csv)",
              file=sys.stderr)
        return
    # Rows in the class table's order of what each isolates (then by name).
    names.sort(key=lambda s: (CLASS_RANK.get(loader.metrics(s, RESIDUAL_MODE).get("fault_class"), len(CLASS_RANK)),
                              s))
    fig, axs = plt.subplots(len(names), 4, figsize=(19, 3.1 * len(names) + 0.8), constrained_layout=True,
                            squeeze=False, gridspec_kw={"width_ratios": [1.35, 1, 1, 1]})
    for i, (row, s) in enumerate(zip(axs, names)):
        top = i == 0  # the same lines in every row: one legend, in the top row
        r = loader.get(s, RESIDUAL_MODE, diag=True)
        metrics = loader.metrics(s, RESIDUAL_MODE)
        sc = loader.scenario(s)
        d = r.d
        t = d["t_s"]
        span = sc.fault_span(r.t_end)
        view = (max(0.0, span[0] - RESIDUAL_PRE_S), r.t_end) if span else (0.0, r.t_end)
        a_lvl, a_p, a_m, a_j = row
        for ax in row:
            shade(ax, sc.windows(r.t_end), label=ax is a_lvl and top)
            ax.set_xlim(*view)
            ax.grid(alpha=0.3)
        a_lvl.plot(t, d["setpoint_m"], color=COLOR["ref"], ls="--", lw=1.0, label=r"$x_{ref}$")
        a_lvl.plot(t, d["level_m"], color=COLOR[RESIDUAL_MODE], lw=1.4, label="true level $x$")
        a_lvl.plot(t, d["twin_level_m"], color="tab:purple", lw=1.3, ls="-.",
                   label="twin (the level were the reading lying)")
        set_ylim_finite(a_lvl, [d["level_m"], d["setpoint_m"], d["twin_level_m"]], t, view, floor=0.01)
        a_lvl.set_ylabel("level [m]")
        isolated = metrics.get("fault_isolated_s")
        first = sc.first_fault_s
        when = (f"{metrics.get('fault_class')} isolated {isolated - first:.3f} s after the fault's start"
                if isolated is not None and first is not None else "nothing isolated")
        faults = " + ".join(text for _, _, text in sc.windows(r.t_end)) or "no fault"
        a_lvl.set_title(f"{s}: {faults}, {sc.fault_text(r.t_end)}\n{when}", fontsize=10, loc="left")
        if top:
            a_lvl.legend(loc="lower left", fontsize=8, framealpha=0.9)

        # r_p is the flow the pump lost, in mL/s (1e-6 m^3/s); without a report it is not computed (0).
        reports = bool(np.any(np.isfinite(d["pump_reported_m3_s"])))
        a_p.plot(t, d["residual_pump_m3_s"] * 1e6, color="tab:blue", lw=1.0)
        set_ylim_finite(a_p, [d["residual_pump_m3_s"] * 1e6], t, view, floor=2.0)
        a_p.set_ylabel(r"$r_p$ [mL/s]")
        if not reports:
            a_p.annotate("the pump does not report its flow:\nno pump residual", xy=(0.5, 0.5),
                         xycoords="axes fraction", ha="center", va="center", fontsize=9,
                         bbox=dict(boxstyle="round", fc="white", ec="0.7"))
        a_m.plot(t, d["residual_mass_m_s"] * 1e3, color="tab:brown", lw=1.0)
        set_ylim_finite(a_m, [d["residual_mass_m_s"] * 1e3], t, view, floor=0.5)
        a_m.set_ylabel(r"$r_m$ [mm/s]")
        a_j.plot(t, d["residual_jump_m"] * 1e3, color="tab:gray", lw=0.5)
        set_ylim_finite(a_j, [d["residual_jump_m"] * 1e3], t, view, floor=2.0)
        a_j.set_ylabel(r"$r_j$ [mm]")
        for ax in (a_p, a_m, a_j):
            ax.axhline(0.0, color="0.5", lw=0.6)
        mark_changes(row, r.changes, view)
        loader.drop(s)
    for ax, title in zip(axs[0], ["", "pump: reported flow against the commanded one",
                                  "mass balance: the second observer's fault estimate",
                                  "jump: mean of the last n readings minus the n before"]):
        if title:
            ax.set_title(title, fontsize=10)
    for ax in axs[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"Diagnosis: the residuals and what the diagnosis isolates ({SHORT[RESIDUAL_MODE]}; "
                 "dashed: the safety state changed, dotted: the class alone)", fontsize=13)
    finish(fig, out_dir, "fig_residuals.png", written)
