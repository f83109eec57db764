#!/usr/bin/env bash
# HIL (inside a kernel with vcan0): every system call tankd makes on the
# SocketCAN driver — start (mlockall, SCHED_FIFO, CAN and netlink sockets),
# a stand-in sensor, a command client, a telemetry client, a SIGHUP reload,
# the stop — is allowed by tankd.service's SystemCallFilter=. tankd runs
# under strace; syscalls_allowed.py compares. Plus the comparison's own
# negative check (with ~@resources, sched_setscheduler must be reported).
#   tankd-syscalls.sh TANKD TANKCTL UNIT LEVEL_SENDER
set -euo pipefail
. "${BASH_SOURCE[0]%/*}/../../hil/tests/lib/preamble.sh"
tankd=$1
tankctl=$2
unit=$3
frame_sender=$4
here=$TANK_SRC/systemd/tests
command -v strace >/dev/null || { echo "tankd-syscalls: strace missing (apt-get install strace)" >&2; exit 2; }
hil_workdir work tank-syscalls
mkdir -p "$work/run"
cat >"$work/tankd.json" <<JSON
{"driver": {"type": "socketcan", "socketcan": {"interface": "vcan0"}}, "loop": {"period_ms": 10}}
JSON
strace -f -qq -o "$work/trace" "$tankd" --config "$work/tankd.json" --runtime-dir "$work/run" --duration 60 \
  2>"$work/tankd.log" &
strace_pid=$!
hil_wait_path -S "$work/run/control.sock" 30 "$strace_pid" || { cat "$work/tankd.log" >&2; hil_fail "tankd did not start"; }
# tankd's pid: the traced process that executed tankd (strace -f prefixes each line with the pid).
tankd_pid=$(awk '/^[0-9]+ +execve\(/ {print $1; exit}' "$work/trace")
[ -n "$tankd_pid" ] || { echo "tankd-syscalls: cannot find tankd's pid" >&2; exit 1; }
"$TANK_PY" "$frame_sender" vcan0 level_sensor 110 0.39 30 100 >/dev/null &
TANKD_RUNTIME_DIR="$work/run" "$tankctl" status >/dev/null
TANKD_RUNTIME_DIR="$work/run" "$tankctl" record "$work/tel.ndjson" --duration 1 >/dev/null
kill -HUP "$tankd_pid"
for _ in $(seq 100); do grep -q 'reload applied' "$work/tankd.log" && break; sleep 0.1; done
kill -TERM "$tankd_pid"
wait "$strace_pid"
fail=0
grep -q 'SCHED_FIFO granted, memory locked' "$work/tankd.log" || { echo "tankd-syscalls: no SCHED_FIFO/mlockall in the run" >&2; fail=1; }
grep -q 'reload applied' "$work/tankd.log" || { echo "tankd-syscalls: the SIGHUP reload did not happen" >&2; fail=1; }
grep -q 'last pump command flow 0' "$work/tankd.log" || { echo "tankd-syscalls: tankd did not stop cleanly" >&2; fail=1; }
grep -q 'socket(AF_CAN' "$work/trace" || { echo "tankd-syscalls: no CAN socket in the trace" >&2; fail=1; }
grep -q 'socket(AF_NETLINK' "$work/trace" || { echo "tankd-syscalls: no netlink socket (libsocketcan) in the trace" >&2; fail=1; }
[ $fail -eq 0 ] || { cat "$work/tankd.log" >&2; exit 1; }
"$TANK_PY" "$here/syscalls_allowed.py" "$unit" "$work/trace"
"$TANK_PY" "$here/syscalls_allowed.py" "$unit" "$work/trace" --also-deny @resources --expect-denied sched_setscheduler
