#!/usr/bin/python3
"""Figures and a summary from a tankd telemetry recording (tankctl record).

    /usr/bin/python3 hil/scripts/plot_recording.py RECORDING.ndjson --out DIR

Writes DIR/demo_live.png: level and setpoint, pump flow and the FTC term in
L/min, and the safety states that occurred, against the recording's time;
the faults are shaded (loss of effectiveness + leak, the sensor silence) and
each switch of law is marked. Prints the largest deviation in each fault
window, per law in force, the switches and the sensor silences.
"""
import argparse
import json
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import tank_names  # noqa: E402  (hil/scripts, generated from the C++ tables)


def load(path):
    rows = []
    with open(path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line:
                continue
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError as e:
                sys.exit(f"{path}:{n}: not a JSON line: {e}")
    if len(rows) < 10:
        sys.exit(f"{path}: only {len(rows)} samples; was tankd running?")
    return rows


def fault_windows(t, rows, name):
    """[(start, end)] where `name` is among the active faults."""
    out, start = [], None
    for ti, r in zip(t, rows):
        on = name in r["faults"]
        if on and start is None:
            start = ti
        if not on and start is not None:
            out.append((start, ti))
            start = None
    if start is not None:
        out.append((start, t[-1]))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recording")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    rows = load(a.recording)
    t0 = rows[0]["t_s"]
    t = [r["t_s"] - t0 for r in rows]
    num = lambda v: float("nan") if v is None else v  # noqa: E731
    x = [num(r["level_m"]) for r in rows]
    xref = [r["setpoint_m"] for r in rows]
    l_min = 6e4  # m^3/s -> L/min
    flow = [r["flow_m3_s"] * l_min for r in rows]
    u_add = [r["u_add_m3_s"] * l_min for r in rows]

    seqs = [r["seq"] for r in rows]
    gaps = sum(1 for p, q in zip(seqs, seqs[1:]) if q != p + 1)
    print(f"recording: {len(rows)} samples over {t[-1]:.1f} s, seq gaps {gaps}, "
          f"overruns {rows[-1]['timing']['overruns']}, rt {rows[-1]['rt']}, "
          f"latency p99 {rows[-1]['timing']['latency_p99_us']:.0f} us")

    loe = fault_windows(t, rows, "loss_of_effectiveness")
    print("| fault window [s] | law | max abs(e) [mm] |")
    print("|---|---|---:|")
    worst = []
    for s, e in loe:
        sel = [i for i, ti in enumerate(t) if s <= ti <= e + 7.0 and "sensor_timeout" not in rows[i]["faults"]]
        mode = rows[sel[0]]["mode"]
        m = max(abs(xref[i] - x[i]) for i in sel if not math.isnan(x[i]))
        worst.append((mode, m))
        print(f"| {s:.1f}-{e:.1f} | {mode} | {m * 1e3:.2f} |")
    if worst and worst[0][0] == "nominal" and worst[0][1] > 0:
        for mode, m in worst[1:]:
            print(f"{mode} / nominal max deviation: {m / worst[0][1]:.3f}")
    order = tank_names.SAFETY_STATES
    seen = {r["state"] for r in rows}
    states = [n for n in order if n in seen] + sorted(seen - set(order))
    print("safety states seen:", ", ".join(states))
    switches = [(t[i], rows[i - 1]["mode"], rows[i]["mode"]) for i in range(1, len(rows))
                if rows[i]["mode"] != rows[i - 1]["mode"]]
    for ts, frm, to in switches:
        print(f"law switch at {ts:.2f} s: {frm} -> {to}")
    silence = fault_windows(t, rows, "sensor_silence")
    for s, e in silence:
        print(f"sensor silence {s:.2f}-{e:.2f} s")

    fig, ax = plt.subplots(3, 1, figsize=(12, 9), sharex=True,
                           gridspec_kw={"height_ratios": [3, 2, max(1, 0.45 * len(states))]})
    for axi in ax:
        for i, (s, e) in enumerate(loe):
            axi.axvspan(s, e, color="tab:orange", alpha=0.15, lw=0,
                        label="loss of effectiveness + leak" if i == 0 and axi is ax[0] else None)
        for i, (s, e) in enumerate(silence):
            axi.axvspan(s, e, color="0.3", alpha=0.25, lw=0,
                        label="sensor silence" if i == 0 and axi is ax[0] else None)
        for i, (ts, frm, to) in enumerate(switches):
            axi.axvline(ts, color="tab:purple", lw=1.2, ls="-.",
                        label="switch of law" if i == 0 and axi is ax[0] else None)
    for ts, frm, to in switches:
        ax[0].annotate(f"{frm} → {to}", xy=(ts, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -3),
                       textcoords="offset points", ha="left", va="top", fontsize=9, color="tab:purple")
    ax[0].plot(t, xref, "k--", lw=1, label="setpoint $x_{ref}$")
    ax[0].plot(t, x, lw=1.2, label="level $x$ (sensor)")
    ax[0].set_ylabel("level [m]")
    laws = [rows[0]["mode"]] + [f"{to} from {ts:.0f} s" for ts, _, to in switches]
    ax[0].set_title("tankd live on the simulated plant: " + ", then ".join(laws))
    lo = min(v for v in x if not math.isnan(v))
    ax[0].set_ylim(max(0.0, lo - 0.005), max(xref) + 0.005)
    ax[0].legend(loc="lower left", fontsize=9)
    ax[0].grid(alpha=0.3)
    ax[1].plot(t, flow, lw=1.2, label="pump flow (after safety)")
    ax[1].plot(t, u_add, lw=1, ls="--", label="$u_{add}$ (FTC term)")
    ax[1].set_ylabel("flow [L/min]")
    ax[1].legend(loc="upper right")
    ax[1].grid(alpha=0.3)
    ax[2].plot(t, [states.index(r["state"]) for r in rows], drawstyle="steps-post")
    ax[2].set_yticks(range(len(states)))
    ax[2].set_yticklabels(states, fontsize=8)
    ax[2].set_ylim(-0.5, len(states) - 0.5)
    ax[2].set_ylabel("safety state")
    ax[2].set_xlabel("time since the recording started [s]")
    ax[2].grid(alpha=0.3)
    fig.tight_layout()
    path = f"{a.out}/demo_live.png"
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
