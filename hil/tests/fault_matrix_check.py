#!/usr/bin/python3
"""Checks the HIL fault matrix's recordings (fault_matrix.sh): one row per
fault, its expected reaction and its deadline. Exit 0 when every row passes.

Times: plant time p = wall clock - plant start, where the plant start is the
first LevelSensor frame on the bus (candump) after the script started it.
The instants of the out-of-band faults come from the bus too, to within one
10 ms frame: vcan0 went down after the last frame candump saw; tank-plant
died after its last LevelSensor frame; tankd died after its last PumpCommand.
(The script's own clock readings are ~0.1 s off in the guest, where every
process start costs that much.)
"""
import csv
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "support"))
from tankpy.can import LEVEL_SENSOR_ID, PUMP_COMMAND_ID, crc_ok, read_candump  # noqa: E402
from tankpy.hil import read_events, read_plant_summary  # noqa: E402
from tankpy.telemetry import read_ndjson  # noqa: E402

TIMEOUT_S = 0.100   # safety.sensor_timeout_ms
MARGIN_S = 0.080    # one 10 ms cycle + one 10 ms frame + scheduling jitter in the UML guest
RECOVERY_S = 0.6    # recovery_samples (10) x 10 ms + reattach/restart slack


def load(out):
    ev = read_events(f"{out}/events.txt")
    tel1 = read_ndjson(f"{out}/telemetry1.ndjson")
    tel2 = read_ndjson(f"{out}/telemetry2.ndjson")
    t0 = next((t for t, can_id in frames(f"{out}/bus.log")
               if can_id == LEVEL_SENSOR_ID and t >= ev["plant1_start"] - 1.0), None)
    assert t0 is not None, "no LevelSensor frame on the bus"
    return ev, tel1, tel2, t0


def frames(path):
    return [(t, can_id) for t, can_id, _ in read_candump(path)]


def last_before(fr, t, can_id=None):
    ts = [f[0] for f in fr if f[0] < t and (can_id is None or f[1] == can_id)]
    assert ts, f"no frame before {t}"
    return ts[-1]


def main():
    out = sys.argv[1]
    ev, tel1, tel2, t0 = load(out)
    p = lambda r: r["wall_s"] - t0  # noqa: E731
    rows = []

    def row(name, reaction, ok, detail):
        rows.append((name, reaction, ok, detail))

    def window(lo, hi, tel=tel1, base=t0):
        return [r for r in tel if lo <= r["wall_s"] - base < hi]

    def first(pred, lo, hi, tel=tel1, base=t0):
        for r in window(lo, hi, tel, base):
            if pred(r):
                return r
        return None

    def counter(r, k):
        return r["driver"]["e2e"][k]

    safe = lambda r: r["flow_m3_s"] == 0.0 and r["state"] != "running"  # noqa: E731
    running = lambda r: r["state"] == "running"  # noqa: E731

    def timeout_row(name, s, e, e2e_key=None):
        # Judged on tankd's own clock, so that a starved guest cannot blur it:
        # tankd never commands flow with a sample older than timeout + one
        # cycle (+ 10 ms margin), and the fault does bring it to the safe state.
        limit_ms = TIMEOUT_S * 1e3 + 10.0 + 10.0
        around = window(s - 0.5, e + 1.0)
        stale_flow = [r for r in around if r["flow_m3_s"] > 0.0 and r["sensor_age_ms"] is not None
                      and r["sensor_age_ms"] > limit_ms]
        hit = first(safe, s, e + 0.5)
        first_safe = next((r for r in around if safe(r) and r["state"] == "sensor_timeout"), None)
        ok = hit is not None and not stale_flow
        detail = (f"safe at sample age {first_safe['sensor_age_ms']:.0f} ms" if first_safe else
                  (f"safe ({hit['state']})" if hit else "never safe"))
        detail += f", flow with a stale sample: {len(stale_flow)}"
        if e2e_key:
            before = window(s - 0.5, s)[-1]
            after = window(e, e + 0.3)[-1]
            grew = counter(after, e2e_key) > counter(before, e2e_key)
            ok = ok and grew
            detail += f", e2e.{e2e_key} {counter(before, e2e_key)} -> {counter(after, e2e_key)}"
        back = first(running, e, e + RECOVERY_S + 1.0) if hit is not None else None
        ok = ok and back is not None
        detail += f", running again at +{(p(back) - e) * 1e3:.0f} ms after the fault" if back else ", no recovery"
        row(name, f"no flow with a sample older than {limit_ms:.0f} ms (timeout + cycle + margin); recovers",
            ok, detail)

    timeout_row("sensor silence (frames dropped 4-5 s)", 4.0, 5.0)
    timeout_row("bad CRC (7-8 s)", 7.0, 8.0, "crc")
    timeout_row("repeated counter (10-11 s)", 10.0, 11.0, "repetition")
    w = window(12.9, 14.2)
    before, after = window(12.4, 12.9)[-1], window(14.0, 14.3)[-1]
    row("skipped counters (13-14 s)", "accepted, counted, control continues",
        all(running(r) for r in w) and counter(after, "sequence") > counter(before, "sequence"),
        f"running throughout: {all(running(r) for r in w)}, e2e.sequence {counter(before, 'sequence')} -> "
        f"{counter(after, 'sequence')}, lost_frames {counter(after, 'lost_frames')}")
    timeout_row("wrong DLC (16-17 s)", 16.0, 17.0, "dlc")
    w = window(18.9, 20.2)
    worst = max(abs(0.4 - r["level_m"]) for r in w)
    row("foreign-ID insertion (19-20 s)", "ignored (kernel filter), level unaffected",
        all(running(r) for r in w) and worst < 0.005, f"running throughout, max |x - 0.4| {worst * 1e3:.2f} mm")

    def driver_row(name, s, e):
        hit = first(lambda r: r["state"] == "driver_fault", s, e)
        deadline = s + MARGIN_S
        ok = hit is not None and p(hit) <= deadline and all(safe(r) for r in window(deadline, e))
        back = first(running, e, e + RECOVERY_S + 0.5)
        ok = ok and back is not None and p(back) <= e + RECOVERY_S
        row(name, f"driver_fault, flow 0 within {MARGIN_S * 1e3:.0f} ms, recovers within {RECOVERY_S:.1f} s", ok,
            (f"driver_fault at +{(p(hit) - s) * 1e3:.0f} ms" if hit else "no driver_fault")
            + (f", running again at +{(p(back) - e) * 1e3:.0f} ms" if back else ", no recovery")
            + f", bus_state seen {sorted({r['driver']['bus_state'] for r in window(s, e)})}")

    driver_row("error frames: error-passive (22-23 s)", 22.0, 23.0)
    driver_row("error frames: bus-off (25-26 s)", 25.0, 26.0)

    bus1 = frames(f"{out}/bus.log")
    bus2 = frames(f"{out}/bus2.log")
    down, up = bus1[-1][0] - t0, ev["vcan_up"] - t0
    hit = first(safe, down, up)
    back = first(running, up, up + 3.0)
    reatt = window(up, up + 3.0)[-1]["driver"]["reattaches"] if window(up, up + 3.0) else 0
    row("vcan0 down, then up", f"flow 0 within {TIMEOUT_S * 1e3 + MARGIN_S * 1e3:.0f} ms; reattaches, recovers "
        "without restart within 1.5 s", hit is not None and p(hit) - down <= TIMEOUT_S + MARGIN_S and back is not None
        and p(back) - up <= 1.5 and reatt >= 1,
        (f"safe at +{(p(hit) - down) * 1e3:.0f} ms ({hit['state']})" if hit else "never safe")
        + (f", running at +{(p(back) - up) * 1e3:.0f} ms after up" if back else ", no recovery") + f", reattaches {reatt}")

    kill, restart = last_before(bus2, ev["plant2_start"], LEVEL_SENSOR_ID) - t0, ev["plant2_start"] - t0
    hit = first(safe, kill, restart)
    back = first(running, restart, restart + 3.0)
    row("tank-plant killed, restarted", "flow 0 within 180 ms; runs again within 1.5 s of the restart",
        hit is not None and p(hit) - kill <= TIMEOUT_S + MARGIN_S and back is not None and p(back) - restart <= 1.5,
        (f"safe at +{(p(hit) - kill) * 1e3:.0f} ms" if hit else "never safe")
        + (f", running at +{(p(back) - restart) * 1e3:.0f} ms" if back else ", no recovery"))

    summary2 = read_plant_summary(f"{out}/plant2.txt")
    t2 = summary2["start_realtime_s"]
    plant2 = list(csv.DictReader(open(f"{out}/plant2.csv")))
    # tankd's death: the PumpCommand stream after plant2 started stops (the
    # first gap of more than 100 ms); the second tankd resumes it later.
    cmds = [f[0] for f in bus2 if f[1] == PUMP_COMMAND_ID and f[0] >= ev["plant2_start"]]
    last_cmd = next(a for a, b in zip(cmds, cmds[1:] + [float("inf")]) if b - a > 0.1)
    k = last_cmd - t2
    on_before = [r for r in plant2 if k - 0.5 <= float(r["t"]) < k]
    off = next((r for r in plant2 if float(r["t"]) >= k and r["pump_on"] in ("0", "false")), None)
    limit = 0.250 + 0.010 + 0.030
    row("tankd killed", "the plant stops the pump within its timeout (250 ms) plus one frame (and a 10 ms CSV row)",
        bool(on_before) and all(r["pump_on"] in ("1", "true") for r in on_before) and off is not None
        and float(off["t"]) - k <= limit,
        f"pump off at +{(float(off['t']) - k) * 1e3:.0f} ms after tankd's last PumpCommand (limit {limit * 1e3:.0f} ms)" if off
        else "pump never stopped")

    over = [r for r in tel2 if r["level_m"] is not None and r["level_m"] >= 0.6]
    row("high-high level (over-fill)", "flow 0 from the first sample at or above 0.6 m",
        bool(over) and all(r["flow_m3_s"] == 0.0 and r["state"] == "high_high" for r in over),
        f"{len(over)} samples at or above 0.6 m, all flow 0 / high_high: "
        f"{all(r['flow_m3_s'] == 0.0 and r['state'] == 'high_high' for r in over)}")

    # --- Part 3: masquerade, a second tankd, a foreign commander ---
    summary3 = read_plant_summary(f"{out}/plant3.txt")
    t3 = summary3["start_realtime_s"]
    plant3 = list(csv.DictReader(open(f"{out}/plant3.csv")))
    bus3 = read_candump(f"{out}/bus3.log")
    masq = [(t, d) for t, can_id, d in bus3 if can_id == PUMP_COMMAND_ID and d and len(d) == 8
            and ev["masquerade_start"] - 0.5 <= t < ev["masquerade_end"] + 0.5]
    masq_valid_level = sum(1 for _, d in masq if crc_ok("level_sensor", d))
    masq_valid_cmd = sum(1 for _, d in masq if crc_ok("pump_command", d))
    lo, hi = masq[0][0] - t3 if masq else 0.0, masq[-1][0] - t3 + 0.3 if masq else 0.0
    during = [r for r in plant3 if lo <= float(r["t"]) < hi]
    pump_on = [r for r in during if r["pump_on"] in ("1", "true")]
    rejected_crc = summary3["commands"]["rejected"]["crc"]
    row("masquerade: valid LevelSensor payloads on PumpCommand's ID, no tankd",
        "tank-plant rejects them (CRC: the data ID), the pump does not run",
        len(masq) >= 100 and masq_valid_level == len(masq) and masq_valid_cmd == 0 and bool(during) and not pump_on
        and rejected_crc >= len(masq),
        f"{len(masq)} frames on 0x{PUMP_COMMAND_ID:03X}, {masq_valid_level} valid as LevelSensor, {masq_valid_cmd} as "
        f"PumpCommand; plant rejected {rejected_crc} for CRC; pump on in {len(pump_on)} of {len(during)} CSV rows")

    second_rc = int(open(f"{out}/tankd_second.rc").read().strip())
    second_log = open(f"{out}/tankd_second.log", errors="replace").read()
    holder = open(f"{out}/tankd3.pid").read().strip()
    named = "driver.socketcan.interface vcan0" in second_log and f"pid {holder}" in second_log
    row("a second tankd on vcan0 (another runtime dir)", "refused: exit 73, naming the interface and the holder",
        second_rc == 73 and named, f"exit {second_rc}, names vcan0 and pid {holder}: {named}")

    tel3 = read_ndjson(f"{out}/telemetry3.ndjson")
    foreign = [t for t, can_id, d in bus3 if can_id == PUMP_COMMAND_ID and d and len(d) == 8
               and int.from_bytes(d[0:4], "little") == 123457 and crc_ok("pump_command", d)]
    if foreign and tel3:
        f0, f1 = foreign[0], foreign[-1]
        before = [r for r in tel3 if r["wall_s"] < f0]
        hit = next((r for r in tel3 if r["wall_s"] >= f0 and r["state"] == "foreign_commander"), None)
        # Up to 1.5 s after the sender ended: the script stops tankd 2 s after it (its last line says stopped).
        after = [r for r in tel3 if hit is not None and hit["wall_s"] <= r["wall_s"] < ev["foreign_end"] + 1.5]
        held = bool(after) and all(r["state"] == "foreign_commander" and r["flow_m3_s"] == 0.0 for r in after)
        long_enough = bool(after) and after[-1]["wall_s"] >= f1 + 0.5
        ok = (bool(before) and before[-1]["state"] == "running" and hit is not None
              and hit["wall_s"] - f0 <= MARGIN_S and held and long_enough)
        detail = (f"running before: {bool(before) and before[-1]['state'] == 'running'}, "
                  + (f"foreign_commander at +{(hit['wall_s'] - f0) * 1e3:.0f} ms after its first frame"
                     if hit else "no foreign_commander")
                  + f", flow 0 and held through {after[-1]['wall_s'] - f1 if after else 0:.1f} s after its last: {held}")
    else:
        ok, detail = False, f"{len(foreign)} foreign PumpCommands on the bus, {len(tel3)} telemetry lines"
    row("a foreign commander: valid PumpCommands from another sender on tankd's ID",
        f"foreign_commander, flow 0 within {MARGIN_S * 1e3:.0f} ms of its first frame; latched after it stops",
        ok, detail)

    print("| fault | expected reaction and deadline | result | measured |")
    print("|---|---|---|---|")
    for name, reaction, ok, detail in rows:
        print(f"| {name} | {reaction} | {'pass' if ok else 'FAIL'} | {detail} |")
    failed = [r for r in rows if not r[2]]
    print(f"fault matrix: {len(rows) - len(failed)} of {len(rows)} rows pass")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
