#!/usr/bin/env bash
# HIL (inside a kernel with vcan0): tankd's SocketCAN driver receives level
# frames, runs, and sends CRC-protected PumpCommand frames; with no sensor it
# goes to the safe state and keeps running.
#   driver_smoke.sh TANKD TANKCTL
set -euo pipefail
. "${BASH_SOURCE[0]%/*}/lib/preamble.sh"
tankd=$1
tankctl=$2
hil_workdir work tank-hil-drv
cat > "$work/tankd.json" <<JSON
{"driver": {"type": "socketcan", "socketcan": {"interface": "vcan0"}},
 "loop": {"period_ms": 10, "lock_memory": false}}
JSON
candump -L vcan0,210:7FF > "$work/bus.log" &
dump_pid=$!
hil_tankd "$work/run" "$work/tankd.log" "$tankd" "$work/tankd.json"
tankd_pid=$HIL_TANKD_PID
# Until tankd stops (SIGTERM below).
TANKD_RUNTIME_DIR="$work/run" "$tankctl" record "$work/tel.ndjson" > /dev/null &
record_pid=$!
hil_wait_path -s "$work/tel.ndjson" 30 "$record_pid" || hil_fail "tankctl record got no telemetry"
# 3 s of level frames, however long the sender's python takes to start in a
# loaded guest (seconds, at times), then 1 s without them (the sensor timeout
# is 100 ms), then tankd's normal stop: SIGTERM, last command flow 0.
"$TANK_PY" "$TANK_SRC/hil/tests/frame_sender.py" vcan0 level_sensor 110 0.39 3 100
hil_nap 1
kill -TERM "$tankd_pid"
wait "$tankd_pid" || { cat "$work/tankd.log"; hil_fail "tankd failed"; }
wait "$record_pid" || hil_fail "tankctl record failed"
sleep 0.2
kill "$dump_pid" 2>/dev/null || true
"$TANK_PY" - "$work/tel.ndjson" "$work/bus.log" <<'PY'
import sys
from tankpy.can import crc_ok, read_candump
from tankpy.telemetry import read_ndjson
rows = read_ndjson(sys.argv[1])
states = [r["state"] for r in rows]
running = [r for r in rows if r["state"] == "running"]
assert running, f"never running: {sorted(set(states))}"
assert all(r["flow_m3_s"] > 0 for r in running[5:]), "running without flow"
assert "sensor_timeout" in states[states.index("running"):], "no timeout after the sensor stopped"
last = rows[-1]
assert last["flow_m3_s"] == 0.0, last
frames = [data for _, _, data in read_candump(sys.argv[2])]
assert len(frames) > 100, f"only {len(frames)} PumpCommand frames"
bad = 0
counters = []
for payload in frames:
    bad += not crc_ok("pump_command", payload)
    counters.append(payload[6])
assert bad == 0, f"{bad} frames with a bad CRC"
jumps = sum(1 for a, b in zip(counters, counters[1:]) if b != (a + 1) % 16)
assert jumps == 0, f"{jumps} counter jumps"
print(f"driver_smoke: {len(rows)} telemetry lines, {len(running)} running, {len(frames)} PumpCommand frames, CRC ok, "
      f"counters in sequence, states {sorted(set(states))}, e2e {last['driver']['e2e']}")
PY
