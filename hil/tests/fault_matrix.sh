#!/usr/bin/env bash
# HIL fault matrix (inside a kernel with vcan0): tankd (SocketCAN, FTC, 10 ms)
# against tank-plant at 100 Hz; each row injects one fault and checks tankd's
# reaction and its deadline in telemetry (see fault_matrix_check.py).
#   fault_matrix.sh TANKD TANK_PLANT TANKCTL OUT_DIR
set -euo pipefail
tankd=$1
plant=$2
tankctl=$3
out=$4
here=$(cd "$(dirname "$0")/../.." && pwd)
scn="$here/config/scenarios"
mkdir -p "$out"
work=$(mktemp -d /var/tmp/tank-hil-mx.XXXXXX)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
now() { date +%s.%N; }
# Event times are taken just BEFORE each action (a process costs ~0.1 s in the
# guest), so the reaction times measured from them are upper bounds.
events="$out/events.txt"
: > "$events"
mkdir -p "$work/run"
cat > "$work/tankd.json" <<JSON
{"driver": {"type": "socketcan", "socketcan": {"interface": "vcan0", "reattach_interval_ms": 200}},
 "control": {"mode": "ftc"}, "loop": {"period_ms": 10, "lock_memory": false}, "sim": {"x0_m": 0.4}}
JSON

# candump ends when vcan0 goes down; the log is only used to find the plant's start.
candump -L vcan0 > "$out/bus.log" &
"$plant" --config "$work/tankd.json" --scenario "$scn/hil-fault-matrix.json" --interface vcan0 \
  --log "$out/plant1.csv" --duration 60 > "$out/plant1.txt" 2>&1 &
plant_pid=$!
echo "plant1_start $(now)" >> "$events"
"$tankd" --config "$work/tankd.json" --runtime-dir "$work/run" 2> "$out/tankd1.log" &
tankd_pid=$!
for _ in $(seq 100); do [ -S "$work/run/telemetry.sock" ] && break; sleep 0.05; done
TANKD_RUNTIME_DIR="$work/run" "$tankctl" record "$out/telemetry1.ndjson" --duration 46 > /dev/null &
rec_pid=$!

sleep_until() { local t=$1; local d; d=$(awk -v a="$t" -v b="$(now)" 'BEGIN { printf "%.6f", (a > b) ? a - b : 0 }'); sleep "$d"; }
t0=$(awk '/plant1_start/ { print $2 }' "$events")
sleep_until "$(awk -v t="$t0" 'BEGIN { printf "%.6f", t + 28 }')"
t=$(now); ip link set vcan0 down; echo "vcan_down $t" >> "$events"
sleep 1
t=$(now); ip link set vcan0 up; echo "vcan_up $t" >> "$events"
candump -L vcan0 > "$out/bus2.log" &
sleep 2
t=$(now); kill -9 "$plant_pid"; echo "plant_killed $t" >> "$events"
sleep 1
"$plant" --config "$work/tankd.json" --scenario "$scn/hil-fault-matrix-2.json" --interface vcan0 \
  --log "$out/plant2.csv" --duration 34 > "$out/plant2.txt" 2>&1 &
plant_pid=$!
echo "plant2_start $(now)" >> "$events"
sleep 3
t=$(now); kill -9 "$tankd_pid"; echo "tankd_killed $t" >> "$events"
wait "$rec_pid" || true
sleep 1
rm -f "$work/run/telemetry.sock" "$work/run/control.sock"  # the killed tankd's, so the wait below sees the new ones
"$tankd" --config "$work/tankd.json" --runtime-dir "$work/run" --duration 14 2> "$out/tankd2.log" &
tankd_pid=$!
for _ in $(seq 100); do [ -S "$work/run/telemetry.sock" ] && break; sleep 0.05; done
echo "tankd2_start $(now)" >> "$events"
TANKD_RUNTIME_DIR="$work/run" "$tankctl" record "$out/telemetry2.ndjson" --duration 11 > /dev/null
wait "$tankd_pid" || { echo "tankd (second) failed:"; cat "$out/tankd2.log"; exit 1; }
kill -TERM "$plant_pid" 2>/dev/null || true
wait "$plant_pid" 2>/dev/null || true
sleep 0.2
/usr/bin/python3 "$here/hil/tests/fault_matrix_check.py" "$out"
