#!/usr/bin/python3
"""Checks the HIL babbling-node run (babbling_node.sh): tankd's telemetry while
one and then two `cangen -g 0` flooders babble on the level sensor's ID.
Exit 0 when every check passes; the figures are printed either way.

The flood is timed on tankd's own view of the bus: it starts with the first
cycle that rejects a frame (cangen's random payloads fail the CRC, 255 in 256,
or the reserved-bit check) and ends with the last one. The script's own clock
readings (taken just before cangen starts and is killed) are printed beside
them: in the loaded UML guest a process can take seconds to start.

Per phase (quiet: 4-12 s of the recording; flood 1; flood 2):
  - the cycle's compute time (`timing.compute_us`; at 100 Hz every cycle is a
    line): p50, p99, max, the share of cycles at or above 50 % of the period,
    and overruns, side by side with the quiet phase and with every quiet
    cycle of the run (from 4 s on, outside the floods: the reference);
  - the absolute bound (docs/testing.md#babbling-node): while flooding, the
    compute max below 50 % of the period and no overrun. It is a benchmark's
    figure, judged only with --absolute (make bench-babbling), printed
    otherwise: in the UML guest on a shared host, the host's scheduling
    stretches single cycles whatever tankd does, also in a run whose quiet
    cycles happened to stay below it (2.95 ms quiet, 6.65 ms flooded, on a
    fresh Debian 12 with nothing wrong in tankd). With --absolute, a run whose
    quiet cycles break the bound themselves says "not judged", and
  - always, judged against the reference, so that it holds under load too:
    the body of the flood's distribution, which the cycle's own work moves
    and the host's scheduling hardly does, p50 at most 2 x the reference's
    + 0.5 ms and p90 at most 2 x + 2 ms, and its share of cycles at or above
    50 % of the period at most 2 x the reference's + 2 percentage points.
    The host's interference comes in bursts, and a guest that cangen keeps
    busy is scheduled by the host as a CPU hog, so the tail (max, p99,
    overruns) of 8 s of flood can differ from the quiet cycles with nothing
    wrong in tankd: those are printed, not judged relatively. The code
    before the drain bound (main at 7794e62, recv until EAGAIN; 2026-12-15,
    load 7-9) fails them: one flooder gave p50 1.8 ms and p90 17 ms, two
    p50 3.4 ms and p90 24 ms, against 0.5 ms and 2.6 ms in the quiet
    cycles, and 32 % and 42 % of the flooded cycles at or above 5 ms
    against 3.6 %. With the bound, over ten runs at loads of 3-9: p50 at
    most 1.6 x and p90 at most 3 x the quiet cycles'.
  - `driver.babbling` reported within 0.5 s of the flood's first frame, and
    from then to its last frame the pump commanded safe (flow 0, state not
    `running`);
  - after the flood: `driver.babbling` clears within the detector's quiet
    span (0.5 s) plus margin, the state is `running` again within
    `safety.recovery_samples` sensor periods plus one cycle and margin, and
    the level comes back to within 2 mm of the setpoint, and stays there
    from 2 s later to the next phase (for at least 4 s: a later safety
    reaction, a host stall's, ends the judged tail and is named).
"""
import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "support"))
from tankpy.hil import read_events  # noqa: E402
from tankpy.telemetry import read_ndjson  # noqa: E402

PERIOD_MS = 10.0           # loop.period_ms of babbling_node.sh's config
SENSOR_PERIOD_S = 0.010    # plant.sensor_rate_hz 100
RECOVERY_SAMPLES = 10      # safety.recovery_samples
REPORT_S = 0.5             # babbling reported within 0.5 s of the first flood frame (docs/testing.md#babbling-node)
CLEAR_S = 0.500            # the detector's quiet span that ends an episode (babble_detector.hpp: max(window, 0.5 s))
MARGIN_S = 0.150           # scheduling in the loaded UML guest: a late cycle, the backlog's drain
LEVEL_TOL_M = 0.002
QUIET = (4.0, 12.0)        # seconds from record_start
MIN_FLOOD_S = 7.5          # babbling_node.sh floods for 8 s once the flood is on vcan0
MIN_TAIL_S = 4.0           # the level's tail judged at least this long (of the 18 s to the next phase)


def pct(xs, q):
    s = sorted(xs)
    return s[min(len(s) - 1, int(q * (len(s) - 1) + 0.5))]


def main():
    args = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    args.add_argument("out", help="babbling_node.sh's output directory")
    args.add_argument("--absolute", action="store_true",
                      help="also judge the absolute bound (the benchmark's figure, not make test's)")
    opts = args.parse_args()
    out = opts.out
    ev = read_events(f"{out}/events.txt")
    tel = read_ndjson(f"{out}/telemetry.ndjson")
    t_rec = ev["record_start"]
    failures = []

    def check(ok, what):
        print(("ok:   " if ok else "FAIL: ") + what)
        if not ok:
            failures.append(what)

    def window(lo, hi):
        return [r for r in tel if lo <= r["wall_s"] < hi]

    def babbling(r):
        return bool(r["driver"].get("babbling", False))

    half_period_us = PERIOD_MS * 1e3 / 2

    def stats(name, lines):
        assert len(lines) > 100, f"{name}: only {len(lines)} telemetry lines"
        comp = [r["timing"]["compute_us"] for r in lines if r["timing"]["compute_us"] is not None]
        # Overruns: the growth of the counter over the lines, each line's own step.
        # Adjacent lines only: the pair around a flood left out of the set does not count.
        overruns = sum(max(0, b["timing"]["overruns"] - a["timing"]["overruns"])
                       for a, b in zip(lines, lines[1:]) if b["cycle"] - a["cycle"] <= 10)
        def grew(get):  # a counter's growth from line to line, over adjacent lines only
            return sum(max(0, get(b) - get(a)) for a, b in zip(lines, lines[1:]) if b["cycle"] - a["cycle"] <= 10)
        return {"name": name, "lines": len(lines), "p50": pct(comp, 0.5), "p90": pct(comp, 0.9),
                "p99": pct(comp, 0.99), "max": max(comp),
                "over_half": sum(1 for c in comp if c >= half_period_us) / len(comp),
                "overruns": overruns, "overruns_per_k": 1000.0 * overruns / len(lines),
                "crc": grew(lambda r: r["driver"]["e2e"]["crc"]),
                "bound_hits": grew(lambda r: r["driver"]["rx_bound_hits"]),
                "overflows": grew(lambda r: r["driver"]["rx_overflows"])}

    def rejected(r):
        e = r["driver"]["e2e"]
        return e["crc"] + e["dlc"] + e["repetition"] + e["insertion"]

    # The flood as tankd saw it: the cycles whose reads rejected frames.
    floods = {}
    for name, nxt in (("flood1", "flood2_spawn"), ("flood2", None)):
        s, e = ev[f"{name}_start"], ev[f"{name}_end"]
        hi = ev[nxt] if nxt else tel[-1]["wall_s"] + 1e-3
        w = window(ev[f"{name}_spawn"], hi)
        grew = [b for a, b in zip(w, w[1:]) if rejected(b) > rejected(a)]
        assert grew, f"{name}: tankd rejected no frame: the flood never reached it"
        floods[name] = (grew[0]["wall_s"], grew[-1]["wall_s"], hi)
        print(f"{name}: first rejected frame at {grew[0]['wall_s'] - s:+.3f} s from the script's start of the 8 s, "
              f"last at {grew[-1]['wall_s'] - e:+.3f} s from its kill")
        check(grew[-1]["wall_s"] - grew[0]["wall_s"] >= MIN_FLOOD_S,
              f"{name}: tankd saw the flood for {grew[-1]['wall_s'] - grew[0]['wall_s']:.1f} s (at least {MIN_FLOOD_S} s)")

    in_flood = lambda r: any(f <= r["wall_s"] <= l for f, l, _ in floods.values())  # noqa: E731
    quiet = stats("quiet", window(t_rec + QUIET[0], t_rec + QUIET[1]))
    ref = stats("all quiet", [r for r in tel if r["wall_s"] >= t_rec + QUIET[0] and not in_flood(r)])
    phases = [quiet, ref] + [stats(name, window(first, last + 1e-3)) for name, (first, last, _) in floods.items()]

    print(f"{'phase':10} {'lines':>6} {'p50 us':>8} {'p90 us':>8} {'p99 us':>8} {'max us':>8} {'>=50%':>7} "
          f"{'overruns':>9} {'e2e.crc':>9} {'bound hits':>11} {'kernel drops':>13}")
    for p in phases:
        print(f"{p['name']:10} {p['lines']:6d} {p['p50']:8.1f} {p['p90']:8.1f} {p['p99']:8.1f} {p['max']:8.1f} "
              f"{p['over_half'] * 100:6.2f}% {p['overruns']:9d} {p['crc']:9d} {p['bound_hits']:11d} "
              f"{p['overflows']:13d}")

    host_clean = ref["max"] < half_period_us and ref["overruns"] == 0
    for p in phases[2:]:
        if not opts.absolute:
            print(f"not judged here (make bench-babbling judges it): {p['name']}: compute max {p['max']:.0f} us, "
                  f"{p['overruns']} overruns against 50 % of the period (quiet cycles: max {ref['max']:.0f} us, "
                  f"{ref['overruns']} overruns)")
        elif host_clean:
            check(p["max"] < half_period_us and p["overruns"] == 0,
                  f"{p['name']}: compute max {p['max']:.0f} us < 50 % of the period ({half_period_us:.0f} us), "
                  f"{p['overruns']} overruns (quiet cycles: max {ref['max']:.0f} us, {ref['overruns']} overruns)")
        else:
            print(f"not judged: {p['name']}: compute max {p['max']:.0f} us, {p['overruns']} overruns against 50 % of "
                  f"the period: the quiet cycles break it too (max {ref['max']:.0f} us, {ref['overruns']} overruns): "
                  f"the host starved the guest")
        check(p["p50"] <= 2.0 * ref["p50"] + 500.0 and p["p90"] <= 2.0 * ref["p90"] + 2000.0,
              f"{p['name']}: compute p50 {p['p50']:.0f} us, p90 {p['p90']:.0f} us (quiet cycles: {ref['p50']:.0f} "
              f"and {ref['p90']:.0f} us, bounds 2 x + 0.5 ms and 2 x + 2 ms)")
        check(p["over_half"] <= 2.0 * ref["over_half"] + 0.02,
              f"{p['name']}: {p['over_half'] * 100:.2f} % of the cycles at or above 50 % of the period "
              f"(quiet cycles: {ref['over_half'] * 100:.2f} %, bound 2 x + 2 points)")

    for name, (s, e, hi) in floods.items():
        first = next((r for r in window(s, e + 1.0) if babbling(r)), None)
        check(first is not None and first["wall_s"] - s <= REPORT_S,
              f"{name}: babbling reported at +{(first['wall_s'] - s) * 1e3:.0f} ms after the first flood frame "
              f"(bound {REPORT_S * 1e3:.0f} ms)" if first else f"{name}: babbling never reported")
        if first is None:
            continue
        during = window(first["wall_s"], e + 1e-3)
        unsafe = [r for r in during if r["flow_m3_s"] != 0.0 or r["state"] == "running"]
        states = sorted({r["state"] for r in during})
        check(not unsafe, f"{name}: pump safe from the report to the last flood frame: {len(unsafe)} of "
              f"{len(during)} lines with flow or running (states {states})")
        cleared = next((r for r in window(e, hi) if not babbling(r)), None)
        check(cleared is not None and cleared["wall_s"] - e <= CLEAR_S + MARGIN_S,
              f"{name}: babbling cleared at +{(cleared['wall_s'] - e) * 1e3:.0f} ms after the last flood frame "
              f"(bound {(CLEAR_S + MARGIN_S) * 1e3:.0f} ms)" if cleared else f"{name}: babbling never cleared")
        if cleared is None:
            continue
        back = next((r for r in window(cleared["wall_s"], hi) if r["state"] == "running"), None)
        bound_s = RECOVERY_SAMPLES * SENSOR_PERIOD_S + PERIOD_MS * 1e-3 + MARGIN_S
        check(back is not None and back["wall_s"] - cleared["wall_s"] <= bound_s,
              f"{name}: running at +{(back['wall_s'] - cleared['wall_s']) * 1e3:.0f} ms after babbling cleared, "
              f"+{(back['wall_s'] - e) * 1e3:.0f} ms after the last flood frame (bound {bound_s * 1e3:.0f} ms: "
              f"{RECOVERY_SAMPLES} samples + a cycle + margin)" if back else f"{name}: never running again")
        after = window(e, hi)
        drop = max(r["setpoint_m"] - r["level_m"] for r in window(s, e + 1.0) if r["level_m"] is not None)
        settled = next((r for r in after if r["level_m"] is not None and abs(r["level_m"] - r["setpoint_m"]) <= LEVEL_TOL_M
                        and r["state"] == "running"), None)
        tail = [r for r in after if settled is not None and r["wall_s"] >= settled["wall_s"] + 2.0]
        # The tail judges the recovery from this flood. A later safety
        # reaction (a state other than running: in the loaded guest, a host
        # stall that starves tankd of samples for longer than the sensor
        # timeout) stops the pump and dips the level on its own; hil.stall
        # judges that reaction. The tail ends there, and says why.
        reaction = next((r for r in tail if r["state"] != "running"), None)
        end_note = "the next phase"
        if reaction is not None:
            stretched = max((r["timing"]["compute_us"] for r in after if r["wall_s"] <= reaction["wall_s"]), default=0.0)
            end_note = (f"a {reaction['state']} at +{reaction['wall_s'] - e:.1f} s (the longest cycle before it: "
                        f"{stretched / 1e3:.1f} ms; {reaction['timing'].get('overruns', '?')} overruns so far)")
            tail = [r for r in tail if r["wall_s"] < reaction["wall_s"]]
        worst = max(tail, key=lambda r: abs(r["level_m"] - r["setpoint_m"]), default=None)
        worst_tail = abs(worst["level_m"] - worst["setpoint_m"]) if worst else float("inf")
        tail_s = tail[-1]["wall_s"] - tail[0]["wall_s"] if tail else 0.0
        check(settled is not None and tail_s >= MIN_TAIL_S and worst_tail <= LEVEL_TOL_M,
              f"{name}: level fell {drop * 1e3:.1f} mm; back within {LEVEL_TOL_M * 1e3:.0f} mm of the setpoint at "
              f"+{(settled['wall_s'] - e):.1f} s after the flood, then at most {worst_tail * 1e3:.2f} mm off"
              + (f" (at +{worst['wall_s'] - e:.1f} s, state {worst['state']})" if worst else "")
              + f" over {tail_s:.1f} s (at least {MIN_TAIL_S:.0f} s) until {end_note}"
              if settled else f"{name}: level never back within {LEVEL_TOL_M * 1e3:.0f} mm")

    if failures:
        print(f"babbling_node: {len(failures)} check(s) failed")
        return 1
    print("babbling_node: all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
