#!/usr/bin/env bash
# plant_smoke.sh — HIL smoke test of tank-plant on a SocketCAN interface.
# Runs where vcan0 exists, i.e. through the UML runner (exit 0 = pass):
#   hil/uml/run-in-uml.sh --timeout 120 -- hil/tests/plant_smoke.sh BUILD/hil/tank-plant [CONFIG]
# (ctest: hil.uml_plant_smoke). CONFIG defaults to config/tankd.json.
#
# 1. starts tank-plant with CONFIG and a small scenario (pump timeout 1000 ms
#    through overrides: each cansend costs ~0.15 s in the guest, more under load),
# 2. captures ~1.5 s of traffic with candump: LevelSensor at ~100 Hz, DLC 8,
#    valid CRC-8/SAE-J1850, counter +1 mod 16,
# 3. sends one PumpCommand with a bad CRC (must be rejected) and then a few
#    valid ones with cansend (CRC computed here),
# 4. stops tank-plant with SIGTERM (exit 0 wanted) and checks its CSV log and
#    summary: the pump ran while commands came, and stopped about
#    pump_timeout_ms after the last one.
# In a UML guest every process costs ~0.1 s: bash builtins where possible,
# one python3 (standard library only) for the analysis at the end.
set -euo pipefail
HIL_NAME=plant-smoke
. "${BASH_SOURCE[0]%/*}/lib/preamble.sh"

[ $# -ge 1 ] || { echo "usage: $0 TANK_PLANT [CONFIG]" >&2; exit 2; }
plant=$1
config=${2:-$TANK_SRC/config/tankd.json}
iface=${TANK_CAN_IFACE:-vcan0}
timeout_ms=1000
cmd_id=0x210      # driver.socketcan.pump_command_id in config/tankd.json (default)
flow_ul_s=100000   # 1e-4 m3/s, half the pump's maximum
n_cmds=10

[ -x "$plant" ] || hil_fail "tank-plant '$plant' is not executable"
[ -r "$config" ] || hil_fail "config '$config' not readable"
[ -x "$TANK_PY" ] || hil_fail "$TANK_PY not found"
hil_need_tools can-utils candump cansend
[ -d "/sys/class/net/$iface" ] || hil_fail "$iface does not exist (run through hil/uml/run-in-uml.sh)"

hil_workdir tmp plant-smoke "${TMPDIR:-/tmp}"

# CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, xorout 0xFF) of the byte arguments,
# into $crc (no command substitution: each would fork, ~0.1 s in the guest).
crc8() {
  local b i
  crc=0xFF
  for b in "$@"; do
    crc=$(( crc ^ b ))
    for i in 1 2 3 4 5 6 7 8; do
      if (( crc & 0x80 )); then crc=$(( ((crc << 1) ^ 0x1D) & 0xFF )); else crc=$(( (crc << 1) & 0xFF )); fi
    done
  done
  crc=$(( crc ^ 0xFF ))
}
crc8 0x31 0x32 0x33 0x34 0x35 0x36 0x37 0x38 0x39
(( crc == 0x4B )) || hil_fail "crc8 self-check"

# PumpCommand's data ID (folded into its CRC), from the generated names
# (hil/scripts/tank_names.py via tankpy.can): one fork, here, not per frame.
pc_data_id=$("$TANK_PY" -c 'from tankpy.can import DATA_IDS; print(DATA_IDS["pump_command"])') ||
  hil_fail "cannot read PumpCommand's data ID from tankpy.can"

# PumpCommand frame text for cansend, into $frame: flow uL/s (u32 LE),
# byte 4 bit 0 = enable (mode nominal, no safe state), counter, CRC over the
# data ID (low, high byte) and bytes 0-6.
pump_frame() {  # FLOW_UL_S ENABLE COUNTER [BAD_CRC]
  local b=( $(( $1 & 0xFF )) $(( ($1 >> 8) & 0xFF )) $(( ($1 >> 16) & 0xFF )) $(( ($1 >> 24) & 0xFF )) "$2" 0 $(( $3 & 0x0F )) )
  crc8 $(( pc_data_id & 0xFF )) $(( pc_data_id >> 8 )) "${b[@]}"
  [ "${4:-0}" = 1 ] && crc=$(( crc ^ 0xFF ))
  printf -v frame '%03X#%02X%02X%02X%02X%02X%02X%02X%02X' "$cmd_id" "${b[@]}" "$crc"
}

cat >"$tmp/scenario.json" <<JSON
{
  "name": "plant-smoke",
  "description": "tank-plant HIL smoke test: no faults",
  "duration_s": 60,
  "overrides": { "plant": { "sensor_rate_hz": 100, "pump_timeout_ms": $timeout_ms } },
  "faults": []
}
JSON

"$plant" --config "$config" --scenario "$tmp/scenario.json" --interface "$iface" --log "$tmp/plant.csv" \
  >"$tmp/summary.json" 2>"$tmp/plant.err" &
plant_pid=$!

# Ready when its PumpCommand filter is registered (can.ko lists receivers).
ready=0
for _ in {1..100}; do
  kill -0 "$plant_pid" 2>/dev/null || { cat "$tmp/plant.err" >&2; hil_fail "tank-plant exited early"; }
  for f in /proc/net/can/rcvlist_fil /proc/net/can/rcvlist_sff /proc/net/can/rcvlist_all; do
    [ -r "$f" ] || continue
    while read -r line; do [[ $line == *"$iface"*" 210 "* || $line == *"$iface"*" 00000210 "* ]] && ready=1; done <"$f"
  done
  [ "$ready" = 1 ] && break
  hil_nap 0.1
done
[ "$ready" = 1 ] || { echo "$HIL_NAME: warning: no receiver seen in /proc/net/can; waiting 1 s" >&2; hil_nap 1; }
hil_ok "tank-plant running (pid $plant_pid)"

# --- 1. ~1.5 s of traffic ----------------------------------------------------
candump -L "$iface" >"$tmp/dump1.log" 2>&1 &
dump_pid=$!
hil_nap 1.6
kill -TERM "$dump_pid" 2>/dev/null || true
wait "$dump_pid" 2>/dev/null || true

# --- 2. PumpCommand frames (candump records when they were on the bus) ------
pump_frame "$flow_ul_s" 1 0 1; bad=$frame
cmds=()
for ((i = 0; i < n_cmds; i++)); do pump_frame "$flow_ul_s" 1 "$i"; cmds+=("$frame"); done
candump -L "$iface,$(printf '%03X' "$cmd_id"):7FF" >"$tmp/dump2.log" 2>&1 &
dump_pid=$!
hil_nap 0.5
cansend "$iface" "$bad" || hil_fail "cansend $bad"
hil_nap $(( timeout_ms / 1000 + 1 ))   # > timeout: the bad frame must not start the pump
for fr in "${cmds[@]}"; do cansend "$iface" "$fr" || hil_fail "cansend $fr"; done
hil_ok "sent 1 bad-CRC PumpCommand, then $n_cmds valid ones (${cmds[0]} ...)"
hil_nap $(( timeout_ms / 1000 + 1 )).5
kill -TERM "$dump_pid" 2>/dev/null || true
wait "$dump_pid" 2>/dev/null || true

# --- 3. stop --------------------------------------------------------------------
kill -TERM "$plant_pid"
rc=0; wait "$plant_pid" || rc=$?
[ "$rc" -eq 0 ] || { cat "$tmp/plant.err" >&2; hil_fail "tank-plant exited with $rc on SIGTERM (want 0)"; }
hil_ok "tank-plant exited 0 on SIGTERM"

# --- 4. analysis ----------------------------------------------------------------
"$TANK_PY" - "$tmp/dump1.log" "$tmp/dump2.log" "$tmp/plant.csv" "$tmp/summary.json" "$timeout_ms" "$n_cmds" "$bad" <<'PY'
import csv, json, sys
from tankpy.can import LEVEL_SENSOR_ID, crc8_j1850 as crc8, crc_ok, read_candump
from tankpy.hil import read_plant_summary

dump, dump2, log, summary_path = sys.argv[1:5]
timeout_s = float(sys.argv[5]) / 1000.0
n_cmds = int(sys.argv[6])
bad_frame = sys.argv[7]
problems = []

assert crc8(b"123456789") == 0x4B

frames = [(t, data) for t, can_id, data in read_candump(dump) if can_id == LEVEL_SENSOR_ID]
if len(frames) < 10:
    print(f"plant-smoke: FAIL: only {len(frames)} LevelSensor frames captured", file=sys.stderr)
    sys.exit(1)
t0 = frames[0][0]
window = [f for f in frames if f[0] - t0 < 1.0]
span = frames[-1][0] - t0
rate = (len(frames) - 1) / span if span > 0 else 0.0
print(f"plant-smoke: {len(frames)} LevelSensor frames over {span:.3f} s: {rate:.1f} Hz; {len(window)} in the first 1.0 s")
if not 80 <= len(window) <= 120:
    problems.append(f"{len(window)} LevelSensor frames in 1 s, want ~100")
if not 85.0 <= rate <= 115.0:
    problems.append(f"LevelSensor rate {rate:.1f} Hz, want ~100")
bad_dlc = sum(1 for _, d in frames if len(d) != 8)
bad_crc = sum(1 for _, d in frames if len(d) == 8 and not crc_ok("level_sensor", d))
not_valid = sum(1 for _, d in frames if len(d) == 8 and not d[4] & 1)
reserved = sum(1 for _, d in frames if len(d) == 8 and (d[4] & 0xFE or d[5] or d[6] & 0xF0))
seq = sum(1 for (_, a), (_, b) in zip(frames, frames[1:]) if len(a) == 8 and len(b) == 8 and (b[6] - a[6]) % 16 != 1)
for what, n in (("DLC != 8", bad_dlc), ("bad CRC", bad_crc), ("valid bit 0", not_valid),
                ("reserved bits set", reserved), ("counter not +1", seq)):
    if n:
        problems.append(f"{n} LevelSensor frames with {what}")
if not problems:
    print("plant-smoke: ok: LevelSensor frames ~100 Hz, DLC 8, E2E CRC valid, counter +1 mod 16")

# The plant's CSV (at the sensor rate) and the summary line.
try:
    s = read_plant_summary(summary_path)
except Exception as e:  # noqa: BLE001
    print(f"plant-smoke: FAIL: no JSON summary on stdout: {e}", file=sys.stderr)
    sys.exit(1)
start_rt = s["start_realtime_s"]
bad_data = bytes.fromhex(bad_frame.partition("#")[2])
cmd_ts = [t - start_rt for t, _, data in read_candump(dump2) if data != bad_data]  # in plant time
if len(cmd_ts) != n_cmds:
    problems.append(f"candump saw {len(cmd_ts)} valid PumpCommand frames, want {n_cmds}")
rows = list(csv.DictReader(open(log)))
want = ["t", "x", "xd", "q_delivered", "pump_cmd_flow", "cmd_valid", "pump_on", "level_sent_um", "bus_faults",
        "cmd_age_ms", "late_ms"]
if not rows or list(rows[0].keys()) != want:
    problems.append(f"CSV columns {list(rows[0].keys()) if rows else None}, want {want}")
elif cmd_ts:
    on = [i for i, r in enumerate(rows) if r["pump_on"] == "1"]
    gaps = max(b - a for a, b in zip(cmd_ts, cmd_ts[1:])) if len(cmd_ts) > 1 else 0.0
    print(f"plant-smoke: commands at plant t {cmd_ts[0]:.3f}..{cmd_ts[-1]:.3f} s (largest gap {gaps:.3f} s)")
    if not on:
        problems.append("the pump never started (pump_on never 1)")
    else:
        first, last = on[0], on[-1]
        t_on = float(rows[first]["t"])
        t_off = float(rows[last + 1]["t"]) if last + 1 < len(rows) else float("inf")
        print(f"plant-smoke: pump on at t {t_on:.3f} s, off at t {t_off:.3f} s (timeout {timeout_s:.3f} s)")
        if any(rows[i]["pump_on"] != "1" for i in range(first, last + 1)):
            problems.append("the pump stopped between commands (gap > timeout: guest too slow?)")
        if not cmd_ts[0] - 0.02 <= t_on <= cmd_ts[0] + 0.1:
            problems.append(f"pump started at t {t_on:.3f}, the first valid command was at {cmd_ts[0]:.3f}")
        late = t_off - (cmd_ts[-1] + timeout_s)
        if not -0.02 <= late <= 0.1:
            problems.append(f"pump stopped {t_off - cmd_ts[-1]:.3f} s after the last command, want {timeout_s:.3f} s")
        tail = rows[last + 1:]
        if len(tail) < 20 or any(r["pump_on"] != "0" or r["cmd_valid"] != "0" for r in tail):
            problems.append("the pump did not stay off after the timeout")
        if abs(float(rows[last]["pump_cmd_flow"]) - 1e-4) > 1e-9:
            problems.append(f"pump_cmd_flow {rows[last]['pump_cmd_flow']}, want 1e-4")
        x_on, x_end = float(rows[first]["x"]), float(rows[-1]["x"])
        if not x_end > x_on:
            problems.append(f"the level did not rise while the pump ran ({x_on} -> {x_end})")
        if not any("pump" in p for p in problems):
            print(f"plant-smoke: ok: pump started {1000 * (t_on - cmd_ts[0]):.0f} ms after the first valid command"
                  f" and stopped {1000 * (t_off - cmd_ts[-1]):.0f} ms after the last (pump_timeout_ms"
                  f" {1000 * timeout_s:.0f})")
    sent = [r for r in rows if r["level_sent_um"] != ""]
    if any(abs(int(r["level_sent_um"]) - float(r["x"]) * 1e6) > 1.0 for r in sent):
        problems.append("level_sent_um differs from x by more than 1 um (noise is 0)")

# The summary line.
if s is not None:
    print("plant-smoke: summary " + json.dumps(s))
    c = s["commands"]
    if c["accepted"] != n_cmds:
        problems.append(f"commands accepted {c['accepted']}, want {n_cmds}")
    if c["rejected"]["crc"] != 1:
        problems.append(f"commands rejected for CRC {c['rejected']['crc']}, want 1")
    if s["pump_timeouts"] != 1:
        problems.append(f"pump_timeouts {s['pump_timeouts']}, want 1")
    if s["frames_sent"]["level_sensor"] < 100:
        problems.append(f"frames_sent.level_sensor {s['frames_sent']['level_sensor']}")

for p in problems:
    print(f"plant-smoke: FAIL: {p}", file=sys.stderr)
sys.exit(1 if problems else 0)
PY
echo "$HIL_NAME: PASS"
