#!/usr/bin/python3
"""Decodes the PumpCommand frames tankd sent (a candump -L log) with
python3-canmatrix and config/tank.dbc, and compares each with tankd's
telemetry for the cycle that sent it (matched by the driver's command count).

    dbc_check.py DBC CANDUMP_LOG TELEMETRY_NDJSON
"""
import sys
from pathlib import Path

import canmatrix
import canmatrix.formats

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "support"))
from tankpy.can import PUMP_COMMAND_ID, read_candump  # noqa: E402
from tankpy.telemetry import read_ndjson  # noqa: E402
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import tank_names  # noqa: E402  (generated from the C++ tables)


def main():
    dbc, log, tel = sys.argv[1:4]
    db = canmatrix.formats.loadp_flat(dbc)
    frame_def = db.frame_by_id(canmatrix.ArbitrationId(PUMP_COMMAND_ID))
    assert frame_def is not None, f"PumpCommand ({PUMP_COMMAND_ID:#x}) missing from the DBC"
    frames = [frame_def.decode(bytearray(data)) for _, can_id, data in read_candump(log) if can_id == PUMP_COMMAND_ID]
    by_count = {}
    for r in read_ndjson(tel):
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
        want_mode = tank_names.CONTROL_MODES_INFO[r["mode"]]["can_mode"]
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
