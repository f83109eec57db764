#!/usr/bin/env bash
# HIL stalls (inside a kernel with vcan0): tankd (SocketCAN, FTC, 10 ms) holds the setpoint against tank-plant
# at 100 Hz with no fault; tankd is stopped (SIGSTOP) for 1.5 s, then for 4 s, and at last aborted (SIGABRT, as
# the service watchdog does). stall_check.py judges each stall (no false alarm, overshoot, back at the setpoint)
# and the abort's last gasp (a flow-0 PumpCommand on the bus after the signal).
#   stall.sh TANKD TANK_PLANT TANKCTL OUT_DIR
set -euo pipefail
. "${BASH_SOURCE[0]%/*}/lib/preamble.sh"
hil_rig_args "$@"
hil_workdir work tank-hil-stall
events="$out/events.txt"
: > "$events"
mkdir -p "$work/run"
hil_rig_config "$work/tankd.json"
# The abort's core dump would land on the host's filesystem.
ulimit -c 0

candump -L vcan0 > "$out/bus.log" &
"$plant" --config "$work/tankd.json" --scenario "$TANK_SRC/config/scenarios/fault-free.json" --interface vcan0 \
  --log "$out/plant.csv" --duration 75 > "$out/plant.txt" 2>&1 &
plant_pid=$!
hil_event "$events" plant_start
hil_tankd "$work/run" "$out/tankd.log" "$tankd" "$work/tankd.json"
tankd_pid=$HIL_TANKD_PID
TANKD_RUNTIME_DIR="$work/run" "$tankctl" record "$out/telemetry.ndjson" > /dev/null &
rec_pid=$!

hil_nap 12  # settled at the setpoint
for s in 1.5 4; do
  hil_event "$events" "stop_$s"; kill -STOP "$tankd_pid"
  hil_nap "$s"
  hil_event "$events" "cont_$s"; kill -CONT "$tankd_pid"
  hil_nap 17
done
hil_event "$events" abort; kill -ABRT "$tankd_pid"
rc=0
wait "$tankd_pid" || rc=$?
echo "tankd_status $rc" >> "$events"
wait "$rec_pid" || true
hil_nap 1
kill -TERM "$plant_pid" 2>/dev/null || true
wait "$plant_pid" 2>/dev/null || true
"$TANK_PY" "$TANK_SRC/hil/tests/stall_check.py" "$out"
