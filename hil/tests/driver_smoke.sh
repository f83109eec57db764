#!/usr/bin/env bash
# HIL (inside a kernel with vcan0): tankd's SocketCAN driver receives level
# frames, runs, and sends CRC-protected PumpCommand frames; with no sensor it
# goes to the safe state and keeps running.
#   driver_smoke.sh TANKD TANKCTL
set -euo pipefail
tankd=$1
tankctl=$2
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d /var/tmp/tank-hil-drv.XXXXXX)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
mkdir -p "$work/run"
cat > "$work/tankd.json" <<JSON
{"driver": {"type": "socketcan", "socketcan": {"interface": "vcan0"}},
 "loop": {"period_ms": 10, "lock_memory": false}}
JSON
candump -L vcan0,210:7FF > "$work/bus.log" &
"$tankd" --config "$work/tankd.json" --runtime-dir "$work/run" --duration 8 2> "$work/tankd.log" &
tankd_pid=$!
for _ in $(seq 100); do [ -S "$work/run/telemetry.sock" ] && break; sleep 0.05; done
/usr/bin/python3 "$here/level_sender.py" vcan0 0.39 3 100 &
TANKD_RUNTIME_DIR="$work/run" "$tankctl" record "$work/tel.ndjson" --duration 5 > /dev/null
wait "$tankd_pid"
sleep 0.2
kill %1 2>/dev/null || true
/usr/bin/python3 - "$work/tel.ndjson" "$work/bus.log" "$here" <<'PY'
import json, sys
sys.path.insert(0, sys.argv[3])
from level_sender import crc8_j1850 as crc8
rows = [json.loads(l) for l in open(sys.argv[1])]
states = [r["state"] for r in rows]
running = [r for r in rows if r["state"] == "running"]
assert running, f"never running: {sorted(set(states))}"
assert all(r["flow_m3_s"] > 0 for r in running[5:]), "running without flow"
assert "sensor_timeout" in states[states.index("running"):], "no timeout after the sensor stopped"
last = rows[-1]
assert last["flow_m3_s"] == 0.0, last
frames = [l.split() for l in open(sys.argv[2]) if "#" in l]
assert len(frames) > 100, f"only {len(frames)} PumpCommand frames"
bad = 0
counters = []
for f in frames:
    payload = bytes.fromhex(f[2].split("#")[1])
    bad += crc8(payload[:7]) != payload[7]
    counters.append(payload[6])
assert bad == 0, f"{bad} frames with a bad CRC"
jumps = sum(1 for a, b in zip(counters, counters[1:]) if b != (a + 1) % 16)
assert jumps == 0, f"{jumps} counter jumps"
print(f"driver_smoke: {len(rows)} telemetry lines, {len(running)} running, {len(frames)} PumpCommand frames, CRC ok, "
      f"counters in sequence, states {sorted(set(states))}, e2e {last['driver']['e2e']}")
PY
