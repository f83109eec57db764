#!/usr/bin/env bash
# HIL babbling node (inside a kernel with vcan0): tankd (SocketCAN, FTC, 10 ms)
# against tank-plant at 100 Hz, then one and then two `cangen -g 0` flooders
# on the level sensor's ID for 8 s each; babbling_node_check.py judges the
# cycle's compute time and overruns (flood against the same run's quiet
# phase), the babbling report, the safe pump, and the recovery.
#   babbling_node.sh TANKD TANK_PLANT TANKCTL OUT_DIR
# TANK_BABBLING_ABSOLUTE=1 also judges the absolute compute bound (make
# bench-babbling): a benchmark's figure, printed only under make test.
set -euo pipefail
. "${BASH_SOURCE[0]%/*}/lib/preamble.sh"
hil_rig_args "$@"
# The recordings go to a tmpfs while the run lasts, and to OUT_DIR at the end:
# in UML a write to the host's filesystem is a host system call that stops
# the whole guest, tankd's cycle included.
hil_workdir work tank-hil-babble /dev/shm
# The script's clock readings (no process; when every flooder runs, just
# before they are killed) are for the record; the checker times the flood on
# tankd's view.
events="$work/events.txt"
: > "$events"
mkdir -p "$work/run"
hil_rig_config "$work/tankd.json"

# tank-plant stands for the rig's sensor and pump, whose hardware does not
# wait for a CPU: it runs at nice -10, as in the systemd boot test, and the
# recorder at nice -5 so that it keeps up. The flooders run at nice 0 and
# take every cycle of the guest's CPU that nothing else wants (tankd runs
# SCHED_FIFO above all of them).
nice -n -10 "$plant" --config "$work/tankd.json" --interface vcan0 --log "$work/plant.csv" --duration 150 \
  > "$work/plant.txt" 2>&1 &
plant_pid=$!
hil_tankd "$work/run" "$work/tankd.log" "$tankd" "$work/tankd.json"
tankd_pid=$HIL_TANKD_PID
hil_event "$events" record_start
# Until SIGTERM (it then ends its file cleanly); 150 s is only a backstop.
TANKD_RUNTIME_DIR="$work/run" nice -n -5 "$tankctl" record "$work/telemetry.ndjson" --duration 150 > /dev/null &
rec_pid=$!

# While cangen floods, every process start in the guest waits for its CPU, so
# the flood's clock uses none (hil_nap).
# The flood is on the wire when vcan0 carries frames faster than the rig
# itself sends them (sensor, pump status and command at 100 Hz: about 300
# frames/s): more than FLOOD_ON_FPS over a poll.
FLOOD_ON_FPS=1000
flood_on_wire() {  # at most 10 s; status 1 if the flood never shows
  local stats=/sys/class/net/vcan0/statistics/tx_packets n0 n1 t0 end
  hil_clock
  end=$((HIL_US + 10000000))
  read -r n0 < "$stats"
  t0=$HIL_US
  while ((HIL_US < end)); do
    hil_nap 0.02
    read -r n1 < "$stats"
    hil_clock
    (((n1 - n0) * 1000000 > FLOOD_ON_FPS * (HIL_US - t0))) && return 0
    n0=$n1
    t0=$HIL_US
  done
  return 1
}
flood() {  # flood NAME COUNT: COUNT flooders for 8 s from when all of them run cangen and frames flood the bus
  local name=$1 count=$2 pids=() i p comm
  hil_event "$events" "${name}_spawn"
  for ((i = 0; i < count; i++)); do
    cangen vcan0 -I 110 -L 8 -D r -g 0 &
    pids+=($!)
  done
  # Starting a process can take seconds in a loaded guest: the 8 s count from
  # the exec of the last one (read with a builtin: no process per poll).
  for p in "${pids[@]}"; do
    for ((i = 0; i < 500; i++)); do
      comm=""
      read -r comm < "/proc/$p/comm" 2>/dev/null || true
      [ "$comm" = cangen ] && break
      hil_nap 0.02
    done
  done
  # And a process that runs is not yet one that sends: in a loaded guest
  # cangen took 0.5 s from its exec to its first frame (a fresh Debian 12's
  # make test, whose flood then lasted 7.49 s as tankd saw it). The 8 s count
  # from its frames on the bus.
  flood_on_wire || echo "babbling_node: $name: the flood never showed on vcan0's counters in 10 s"
  hil_event "$events" "${name}_start"
  hil_nap 8
  hil_event "$events" "${name}_end"
  kill "${pids[@]}"
  wait "${pids[@]}" 2>/dev/null || true
}
# Each wait is one process and no clock arithmetic, so that a phase that
# starts late (a process can take seconds to start in a loaded guest) does not
# shorten the next: quiet 12 s (the checker's reference phase is 4-12 s), one
# flooder, 18 s for the level to come back (the pump was off for 8 s or more:
# the first flooder floods while the second starts), two flooders, 18 s.
sleep 12
flood flood1 1
sleep 18
flood flood2 2
sleep 18
kill -TERM "$rec_pid"
wait "$rec_pid" || true
kill -TERM "$tankd_pid"
wait "$tankd_pid" || { echo "tankd failed:"; cat "$work/tankd.log"; exit 1; }
kill -TERM "$plant_pid" 2>/dev/null || true
wait "$plant_pid" 2>/dev/null || true
cp "$work/events.txt" "$work/telemetry.ndjson" "$work/plant.csv" "$work/plant.txt" "$work/tankd.log" \
  "$work/tankd.json" "$out/"
grep -E "babbling|at most .* frames per cycle" "$out/tankd.log" | head -n 8 || true
"$TANK_PY" "$TANK_SRC/hil/tests/babbling_node_check.py" ${TANK_BABBLING_ABSOLUTE:+--absolute} "$out"
