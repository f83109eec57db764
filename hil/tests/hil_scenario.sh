#!/usr/bin/env bash
# HIL (inside a kernel with vcan0): tankd with the SocketCAN driver against
# tank-plant at 100 Hz in real time, the hil-loe30-leak scenario (40 s, fault
# 15-25 s) once under each law. Checks, on the plant's ground truth:
#   before the fault the level is within 2 mm of 0.4 m (both runs);
#   FTC's largest deviation (fault start to 10 s after its end) is <= 0.6 x nominal's.
# Also keeps the candump log of the FTC run and tankd's telemetry for the DBC test.
#   hil_scenario.sh TANKD TANK_PLANT TANKCTL OUT_DIR
set -euo pipefail
. "${BASH_SOURCE[0]%/*}/lib/preamble.sh"
hil_rig_args "$@"
hil_workdir work tank-hil-scn

for mode in nominal ftc; do
  mkdir -p "$work/run-$mode"
  cat > "$work/$mode.json" <<JSON
{"driver": {"type": "socketcan", "socketcan": {"interface": "vcan0"}},
 "control": {"mode": "$mode"},
 "loop": {"period_ms": 10, "lock_memory": false},
 "sim": {"x0_m": 0.4}}
JSON
  candump -L vcan0 > "$out/bus-$mode.log" &
  dump_pid=$!
  "$plant" --config "$work/$mode.json" --scenario "$TANK_SRC/config/scenarios/hil-loe30-leak.json" --interface vcan0 \
    --log "$out/plant-$mode.csv" --duration 45 > "$out/plant-$mode.txt" 2>&1 &
  plant_pid=$!
  hil_tankd "$work/run-$mode" "$out/tankd-$mode.log" "$tankd" "$work/$mode.json"
  tankd_pid=$HIL_TANKD_PID
  TANKD_RUNTIME_DIR="$work/run-$mode" "$tankctl" record "$out/telemetry-$mode.ndjson" --duration 40 > /dev/null
  # tankd runs until the recording is complete, however long its start took
  # on a loaded machine; SIGTERM is its normal stop (last command flow 0).
  kill -TERM "$tankd_pid"
  wait "$tankd_pid" || { echo "tankd ($mode) failed:"; cat "$out/tankd-$mode.log"; exit 1; }
  wait "$plant_pid" || { echo "tank-plant ($mode) failed:"; cat "$out/plant-$mode.txt"; exit 1; }
  kill "$dump_pid" 2>/dev/null || true
  wait "$dump_pid" 2>/dev/null || true
done

"$TANK_PY" "$TANK_SRC/hil/tests/dbc_check.py" "$TANK_SRC/config/tank.dbc" "$out/bus-ftc.log" "$out/telemetry-ftc.ndjson"
"$TANK_PY" - "$out" <<'PY'
import csv, sys
out = sys.argv[1]
res = {}
for mode in ("nominal", "ftc"):
    rows = list(csv.DictReader(open(f"{out}/plant-{mode}.csv")))
    t = [float(r["t"]) for r in rows]
    x = [float(r["x"]) for r in rows]
    before = [abs(0.4 - xi) for ti, xi in zip(t, x) if 10.0 <= ti < 15.0]
    during = [abs(0.4 - xi) for ti, xi in zip(t, x) if 15.0 <= ti <= 35.0]
    assert before and during, f"{mode}: plant log too short ({len(rows)} rows, last t {t[-1] if t else None})"
    res[mode] = (max(before), max(during))
    print(f"hil_scenario {mode}: max |e| before the fault {max(before)*1e3:.2f} mm, during/after {max(during)*1e3:.2f} mm")
ok = True
for mode, (b, d) in res.items():
    if b > 0.002:
        print(f"FAIL {mode}: level not within 2 mm of 0.4 m before the fault ({b*1e3:.2f} mm)"); ok = False
ratio = res["ftc"][1] / res["nominal"][1]
print(f"hil_scenario: FTC / nominal max deviation {ratio:.3f} (bound 0.6)")
if not ratio <= 0.6:
    print("FAIL: FTC deviation above 0.6 x nominal"); ok = False
sys.exit(0 if ok else 1)
PY
