#!/usr/bin/python3
"""Decodes the PumpCommand frames tankd sent (a candump -L log) with
python3-canmatrix and config/tank.dbc, and compares each with tankd's
telemetry for the cycle that sent it (matched by the driver's command count).

    dbc_check.py DBC CANDUMP_LOG TELEMETRY_NDJSON
"""
import json
import sys

import canmatrix
import canmatrix.formats


def main():
    dbc, log, tel = sys.argv[1:4]
    db = canmatrix.formats.loadp_flat(dbc)
    frame_def = db.frame_by_id(canmatrix.ArbitrationId(0x210))
    assert frame_def is not None, "PumpCommand (0x210) missing from the DBC"
    frames = []
    for line in open(log, encoding="utf-8"):
        parts = line.split()
        if len(parts) < 3 or "#" not in parts[2]:
            continue
        can_id, data = parts[2].split("#")
        if int(can_id, 16) == 0x210:
            frames.append(frame_def.decode(bytearray.fromhex(data)))
    by_count = {}
    for line in open(tel, encoding="utf-8"):
        r = json.loads(line)
        if r["driver"]["write"] == "ok":
            by_count[r["driver"]["commands"]] = r
    checked = mismatches = 0
    for k, sig in enumerate(frames, start=1):
        r = by_count.get(k)
        if r is None:
            continue
        checked += 1
        flow_ul_s = sig["Pump_Flow_uLps"].raw_value
        want_flow = round(r["flow_m3_s"] * 1e9)
        want_mode = {"nominal": 0, "ftc": 1, "active_ftc": 2}[r["mode"]]
        ok = (abs(flow_ul_s - want_flow) <= 1 and sig["Pump_Mode"].raw_value == want_mode
              and sig["Pump_SafeState"].raw_value == (0 if r["state"] == "running" else 1)
              and sig["Pump_Enable"].raw_value == (1 if r["state"] == "running" else 0))
        if not ok:
            mismatches += 1
            if mismatches <= 5:
                print(f"mismatch at command {k}: frame {dict((n, s.raw_value) for n, s in sig.items())}, "
                      f"telemetry flow {r['flow_m3_s']} state {r['state']} mode {r['mode']}")
    print(f"dbc_check: {len(frames)} PumpCommand frames decoded with canmatrix, {checked} matched to telemetry, "
          f"{mismatches} mismatches")
    if checked < 1000 or mismatches:
        sys.exit(1)


if __name__ == "__main__":
    main()
