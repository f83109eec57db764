#!/usr/bin/env bash
# HIL diagnosis matrix (inside a kernel with vcan0): tankd (SocketCAN, active FTC, 10 ms, the shipped
# diagnosis) against tank-plant at 100 Hz with 1 mm sensor noise and PumpStatus; one run per case, each
# with a fresh plant and tankd, the fault at plant time 15 s (hil/tests/diagnosis_check.py says what each
# case must show).
#   diagnosis_matrix.sh TANKD TANK_PLANT TANKCTL OUT_DIR
set -euo pipefail
. "${BASH_SOURCE[0]%/*}/lib/preamble.sh"
hil_rig_args "$@"
hil_workdir work tank-hil-diag
hil_rig_config "$work/tankd.json" '{"driver": {"socketcan": {"pump_status": "optional"}},
  "control": {"mode": "active_ftc", "active": {"sensor_noise_m": 0.001}},
  "sim": {"sensor_noise_m": 0.001, "flow_noise_m3_s": 1.0e-6},
  "diagnosis": {"sensor_noise_m": 0.001, "flow_noise_m3_s": 1.0e-6}}'

# case NAME DURATION SCENARIO-JSON: one run.
case_run() {
  local name=$1 duration=$2 dir="$out/$1" plant_pid tankd_pid
  mkdir -p "$dir" "$work/run-$name"
  printf '%s\n' "$3" > "$work/$name.json"
  candump -L vcan0 > "$dir/bus.log" &
  local dump_pid=$!
  "$plant" --config "$work/tankd.json" --scenario "$work/$name.json" --interface vcan0 \
    --log "$dir/plant.csv" --duration "$duration" > "$dir/plant.txt" 2>&1 &
  plant_pid=$!
  hil_event "$dir/events.txt" plant_start
  hil_tankd "$work/run-$name" "$dir/tankd.log" "$tankd" "$work/tankd.json"
  tankd_pid=$HIL_TANKD_PID
  TANKD_RUNTIME_DIR="$work/run-$name" "$tankctl" record "$dir/telemetry.ndjson" --duration $((duration - 3)) \
    > /dev/null || true
  kill -TERM "$tankd_pid" 2>/dev/null || true
  wait "$tankd_pid" 2>/dev/null || true
  wait "$plant_pid" 2>/dev/null || true
  kill "$dump_pid" 2>/dev/null || true
  wait "$dump_pid" 2>/dev/null || true
}

# The cases, one line each: NAME DURATION SCENARIO-JSON (hil/tests/diagnosis_cases.json).
cases=$("$TANK_PY" - "$TANK_SRC/hil/tests/diagnosis_cases.json" <<'PY'
import json, sys
doc = json.load(open(sys.argv[1]))
for c in doc["cases"]:
    fault = dict(c["fault"], start_s=doc["onset_s"])
    scenario = {"name": "hil-diag-" + c["name"], "duration_s": c["duration_s"], "faults": [fault]}
    print(c["name"], c["duration_s"], json.dumps(scenario))
PY
)
while read -r name duration scenario; do
  case_run "$name" "$duration" "$scenario"
done <<< "$cases"
"$TANK_PY" "$TANK_SRC/hil/tests/diagnosis_check.py" "$out" "$TANK_SRC/hil/tests/diagnosis_cases.json"
