#!/usr/bin/env bash
# HIL, the guest half of hil.active_ftc_transport2s (inside a kernel with
# vcan0; hil/tests/active_ftc_transport.sh runs it through run-in-uml.sh and
# judges the results on the host): tankd with the SocketCAN driver against
# tank-plant at 100 Hz in real time, scenario hil-loe30-leak-transport2s
# (70 s, pipe dead time 2 s, fault 20-30 s), once per law, one after the other.
# Per law it leaves in OUT_DIR: MODE.json (the config tankd, tank-plant and, on
# the host, tank-sim read), plant-MODE.csv (ground truth), plant-MODE.json (the
# plant's summary), telemetry-MODE.ndjson (tankctl record), tankd-MODE.log.
#   active_ftc_transport_run.sh TANKD TANK_PLANT TANKCTL SCENARIO OUT_DIR
set -euo pipefail
. "${BASH_SOURCE[0]%/*}/lib/preamble.sh"
tankd=$1
plant=$2
tankctl=$3
scenario=$4
out=$5
mkdir -p "$out"
hil_workdir work tank-hil-aftc
# Every law, from the law table (hil/scripts/tank_names.py).
mapfile -t modes < <(/usr/bin/python3 "$(dirname "$0")/../scripts/tank_names.py" control_modes)
[ "${#modes[@]}" -gt 0 ] || { echo "no control modes from hil/scripts/tank_names.py"; exit 1; }

for mode in "${modes[@]}"; do
  # control.input_delay_s is tau_hat, tankd's belief (it reads no scenario);
  # the scenario's overrides give the plant its own 2 s (sim.input_delay_s).
  # The sensor and pump timeouts are 500 ms, not 100 and 250: a stall of the
  # loaded guest is then latency, which the checker measures and allows for,
  # not a safety reaction (those are hil.fault_matrix's); up to 400 ms, 20 %
  # of tau, beyond which the checker declares the run void.
  cat > "$out/$mode.json" <<JSON
{"driver": {"type": "socketcan", "socketcan": {"interface": "vcan0"}},
 "control": {"mode": "$mode", "input_delay_s": 2.0},
 "loop": {"period_ms": 10, "lock_memory": false},
 "safety": {"sensor_timeout_ms": 500},
 "plant": {"pump_timeout_ms": 500}}
JSON
  rm -f "$out/telemetry-$mode.ndjson"
  # tankd first: it waits in startup (flow 0) for the first sample, so that its
  # law starts with the plant's time 0, as tank-sim's does.
  hil_tankd "$work/run-$mode" "$out/tankd-$mode.log" "$tankd" "$out/$mode.json"
  tankd_pid=$HIL_TANKD_PID
  # Until tankd stops (SIGTERM below).
  TANKD_RUNTIME_DIR="$work/run-$mode" "$tankctl" record "$out/telemetry-$mode.ndjson" > /dev/null &
  record_pid=$!
  hil_wait_path -s "$out/telemetry-$mode.ndjson" 30 "$record_pid" || hil_fail "tankctl record ($mode) got no telemetry"
  "$plant" --config "$out/$mode.json" --scenario "$scenario" --interface vcan0 \
    --log "$out/plant-$mode.csv" > "$out/plant-$mode.json" 2> "$out/plant-$mode.err" ||
    { echo "tank-plant ($mode) failed:"; cat "$out/plant-$mode.err"; exit 1; }
  # SIGTERM is tankd's normal stop (last command flow 0); the recording ends with it.
  kill -TERM "$tankd_pid"
  wait "$tankd_pid" || { echo "tankd ($mode) failed:"; cat "$out/tankd-$mode.log"; exit 1; }
  wait "$record_pid" || { echo "tankctl record ($mode) failed"; exit 1; }
  echo "active_ftc_transport: $mode run done"
done
