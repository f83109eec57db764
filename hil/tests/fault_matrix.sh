#!/usr/bin/env bash
# HIL fault matrix (inside a kernel with vcan0): tankd (SocketCAN, FTC, 10 ms)
# against tank-plant at 100 Hz; each row injects one fault and checks tankd's
# reaction and its deadline in telemetry (see fault_matrix_check.py).
#   fault_matrix.sh TANKD TANK_PLANT TANKCTL OUT_DIR
set -euo pipefail
. "${BASH_SOURCE[0]%/*}/lib/preamble.sh"
hil_rig_args "$@"
scn="$TANK_SRC/config/scenarios"
hil_workdir work tank-hil-mx
# Event times are taken just BEFORE each action, so the reaction times
# measured from them are upper bounds.
events="$out/events.txt"
: > "$events"
mkdir -p "$work/run"
hil_rig_config "$work/tankd.json" '{"driver": {"socketcan": {"reattach_interval_ms": 200}}}'

# candump ends when vcan0 goes down; the log is only used to find the plant's start.
candump -L vcan0 > "$out/bus.log" &
"$plant" --config "$work/tankd.json" --scenario "$scn/hil-fault-matrix.json" --interface vcan0 \
  --log "$out/plant1.csv" --duration 60 > "$out/plant1.txt" 2>&1 &
plant_pid=$!
hil_event "$events" plant1_start
plant1_us=$HIL_US
hil_tankd "$work/run" "$out/tankd1.log" "$tankd" "$work/tankd.json"
tankd_pid=$HIL_TANKD_PID
TANKD_RUNTIME_DIR="$work/run" "$tankctl" record "$out/telemetry1.ndjson" --duration 46 > /dev/null &
rec_pid=$!

hil_sleep_until $((plant1_us + 28000000))
hil_event "$events" vcan_down; ip link set vcan0 down
sleep 1
hil_event "$events" vcan_up; ip link set vcan0 up
candump -L vcan0 > "$out/bus2.log" &
sleep 2
hil_event "$events" plant_killed; kill -9 "$plant_pid"
sleep 1
"$plant" --config "$work/tankd.json" --scenario "$scn/hil-fault-matrix-2.json" --interface vcan0 \
  --log "$out/plant2.csv" --duration 34 > "$out/plant2.txt" 2>&1 &
plant_pid=$!
hil_event "$events" plant2_start
sleep 3
hil_event "$events" tankd_killed; kill -9 "$tankd_pid"
wait "$rec_pid" || true
sleep 1
hil_tankd "$work/run" "$out/tankd2.log" "$tankd" "$work/tankd.json" --duration 14
tankd_pid=$HIL_TANKD_PID
hil_event "$events" tankd2_start
TANKD_RUNTIME_DIR="$work/run" "$tankctl" record "$out/telemetry2.ndjson" --duration 11 > /dev/null
wait "$tankd_pid" || { echo "tankd (second) failed:"; cat "$out/tankd2.log"; exit 1; }
kill -TERM "$plant_pid" 2>/dev/null || true
wait "$plant_pid" 2>/dev/null || true

# --- Part 3: frames that cannot masquerade, one commander per bus ----------------
# A fresh tank-plant, no faults. First, with no tankd: valid LevelSensor
# payloads on PumpCommand's ID (the pump must not run). Then tankd; a second
# tankd on the same interface (another runtime dir) must be refused (73; its
# --duration ends it should it start all the same); then another sender's
# valid PumpCommands on tankd's ID (flow 123457 uL/s, told apart on the bus by
# it): tankd goes to foreign_commander, flow 0, and stays there (latched).
candump -L vcan0 > "$out/bus3.log" &
dump3_pid=$!
"$plant" --config "$work/tankd.json" --scenario "$scn/fault-free.json" --interface vcan0 \
  --log "$out/plant3.csv" --duration 40 > "$out/plant3.txt" 2>&1 &
plant_pid=$!
hil_event "$events" plant3_start
sleep 1
hil_event "$events" masquerade_start
"$TANK_PY" "$TANK_SRC/hil/tests/frame_sender.py" vcan0 level_sensor 210 0.15 2 100 > "$out/masquerade.txt"
hil_event "$events" masquerade_end
sleep 0.5
hil_tankd "$work/run" "$out/tankd3.log" "$tankd" "$work/tankd.json"
tankd_pid=$HIL_TANKD_PID
echo "$tankd_pid" > "$out/tankd3.pid"
hil_event "$events" tankd3_start
# Until tankd stops: process starts take seconds in a loaded guest, so no fixed duration.
TANKD_RUNTIME_DIR="$work/run" "$tankctl" record "$out/telemetry3.ndjson" > /dev/null &
rec_pid=$!
sleep 3
mkdir -p "$work/run-second"
rc=0
"$tankd" --config "$work/tankd.json" --runtime-dir "$work/run-second" --duration 3 2> "$out/tankd_second.log" || rc=$?
echo "$rc" > "$out/tankd_second.rc"
hil_event "$events" foreign_start
"$TANK_PY" "$TANK_SRC/hil/tests/frame_sender.py" vcan0 pump_command 210 123457 1 100 > "$out/foreign.txt"
hil_event "$events" foreign_end
sleep 2  # the latch must hold after the sender stopped
kill -TERM "$tankd_pid" 2>/dev/null || true
wait "$tankd_pid" 2>/dev/null || true
wait "$rec_pid" || true
kill -TERM "$plant_pid" 2>/dev/null || true
wait "$plant_pid" 2>/dev/null || true
kill "$dump3_pid" 2>/dev/null || true
wait "$dump3_pid" 2>/dev/null || true
sleep 0.2
"$TANK_PY" "$TANK_SRC/hil/tests/fault_matrix_check.py" "$out"
