#!/usr/bin/env bash
# HIL chaos (inside a kernel with vcan0): tankd (SocketCAN, FTC, 10 ms) against tank-plant at 100 Hz, and a
# seeded random sequence of rounds, each one event: tankd SIGKILLed and restarted, SIGSTOPped for 0.1-5 s,
# SIGTERMed and restarted, starved of its CPU by a higher-priority SCHED_FIFO hog for 0.1-3 s, a step of
# CLOCK_REALTIME (forward or back, then back again), a tank-plant restart, vcan0 down and up. chaos_check.py
# judges the invariants from tank-plant's log and tankd's telemetry (docs/testing.md#chaos).
#   chaos.sh TANKD TANK_PLANT TANKCTL OUT_DIR [ROUNDS [SEED [EVENTS]]]
# EVENTS: the events to draw from, comma-separated (default all seven). ROUNDS, SEED and EVENTS also come from
# TANK_CHAOS_ROUNDS, TANK_CHAOS_SEED and TANK_CHAOS_EVENTS (run-in-uml.sh passes TANK_*); the
# seed defaults to one drawn from the clock, and is printed either way.
set -euo pipefail
. "${BASH_SOURCE[0]%/*}/lib/preamble.sh"
tankd=$1
plant=$2
tankctl=$3
out=$4
rounds=${5:-${TANK_CHAOS_ROUNDS:-14}}
hil_clock
seed=${6:-${TANK_CHAOS_SEED:-$((HIL_US % 32768))}}
chaos_events=${7:-${TANK_CHAOS_EVENTS:-}}
# The arguments are checked before anything starts: a typo must not cost a guest's boot and a first round.
[[ $rounds =~ ^[1-9][0-9]*$ ]] || hil_fail "ROUNDS must be a whole number >= 1, got '$rounds'"
[[ $seed =~ ^[0-9]+$ ]] || hil_fail "SEED must be a whole number >= 0, got '$seed'"
known_events="kill term stop starve clock plant vcan"
IFS=', ' read -r -a given <<< "${chaos_events:-$known_events}"
events_all=()
for e in "${given[@]}"; do [ -z "$e" ] || events_all+=("$e"); done
((${#events_all[@]} > 0)) || hil_fail "EVENTS names no event (EVENTS: some of $known_events)"
for e in "${events_all[@]}"; do
  [[ " $known_events " == *" $e "* ]] || hil_fail "unknown chaos event '$e' (EVENTS: some of $known_events)"
done
echo "chaos: $rounds rounds, seed $seed, events ${events_all[*]} (make chaos ROUNDS=$rounds SEED=$seed repeats the sequence)"
mkdir -p "$out"
# Recordings on the guest's tmpfs, copied to OUT_DIR at the end: a write to the host's filesystem stops the
# whole guest.
hil_workdir work tank-hil-chaos /dev/shm
mkdir -p "$work/run"
events="$work/events.txt"
: > "$events"
# The priorities: tank-plant stands for the rig's nodes, whose hardware does not wait for a CPU, so it runs
# SCHED_FIFO above the hog; the hog above tankd's RT thread, which it is meant to starve.
tankd_prio=50
hog_prio=60
plant_prio=70
hil_rig_config "$work/tankd.json" '{"loop": {"rt_priority": '"$tankd_prio"'}}'

# Times are CLOCK_MONOTONIC (tankd's telemetry t_s): /proc/uptime (CLOCK_BOOTTIME, the same clock in a
# guest that never suspends), read with a builtin, 10 ms resolution. Each event's time is read just before
# its action, so a reaction measured from it is an upper bound.
mono() { local u _; read -r u _ < /proc/uptime; MONO=$u; }
ev() {  # ev ROUND NAME [VALUE]
  mono
  echo "$1 $2 $MONO ${3:-}" >> "$events"
}

# A restarted tank-plant takes up the tank its last run left (--state): restarting the rig's node does not
# change the water in the tank, which goes on draining while no node runs (the new plant coasts over that
# time, the pump off); a plant restarted at sim.x0_m, or at the old level, would be a real change of the
# plant that the diagnosis is right to see.
plant_n=0
start_plant() {
  plant_n=$((plant_n + 1))
  chrt -f "$plant_prio" "$plant" --config "$work/tankd.json" --interface vcan0 --state "$work/tank-state.json" \
    --log "$work/plant-$plant_n.csv" > "$work/plant-$plant_n.txt" 2> "$work/plant-$plant_n.log" &
  plant_pid=$!
}
stop_plant() {
  kill -TERM "$plant_pid" 2>/dev/null || true
  wait "$plant_pid" 2>/dev/null || true
}
tankd_n=0
start_tankd() {  # as systemd's Restart= would: a fresh process, its recorder until it stops
  tankd_n=$((tankd_n + 1))
  hil_tankd "$work/run" "$work/tankd-$tankd_n.log" "$tankd" "$work/tankd.json"
  tankd_pid=$HIL_TANKD_PID
  TANKD_RUNTIME_DIR="$work/run" "$tankctl" record "$work/telemetry-$tankd_n.ndjson" > /dev/null 2>&1 &
  rec_pid=$!
}
end_tankd() {  # after tankd died: its recorder ends by itself
  wait "$tankd_pid" 2>/dev/null || true
  wait "$rec_pid" 2>/dev/null || true
}
nap_ms() { local s; printf -v s '%d.%03d' $(($1 / 1000)) $(($1 % 1000)); hil_nap "$s"; }
# A random number in [LO, HI] (bash's RANDOM, seeded: the sequence is the seed's).
rand() { R=$(($1 + RANDOM % ($2 - $1 + 1))); }
RANDOM=$seed

start_plant
start_tankd
ev 0 start
hil_nap 4

order=()
for ((r = 1; r <= rounds; r++)); do
  # Every event once in each block of rounds (seven with all of them), the block's order random.
  if ((${#order[@]} == 0)); then
    order=("${events_all[@]}")
    for ((i = ${#order[@]} - 1; i > 0; i--)); do
      rand 0 "$i"; t=${order[$i]}; order[$i]=${order[$R]}; order[$R]=$t
    done
  fi
  e=${order[0]}
  order=("${order[@]:1}")
  echo "chaos: round $r of $rounds: $e"
  case $e in
    kill | term)
      rand 0 1000  # the restart delay, ms (RestartSec)
      delay=$R
      sig=KILL; [ "$e" = term ] && sig=TERM
      ev "$r" "$e" "$delay"
      kill "-$sig" "$tankd_pid"
      end_tankd
      nap_ms "$delay"
      ev "$r" restart
      start_tankd
      ;;
    stop)
      rand 100 5000
      ms=$R
      ev "$r" stop "$ms"
      kill -STOP "$tankd_pid"
      nap_ms "$ms"
      ev "$r" cont
      kill -CONT "$tankd_pid"
      ;;
    starve)
      rand 100 3000
      ms=$R
      ev "$r" starve "$ms"
      # The hog ends itself (nothing else of the guest runs until it does, the script included) and writes
      # its own first and last clock readings.
      chrt -f "$hog_prio" bash -c 'read -r u _ < /proc/uptime; echo "'"$r"' hog_start $u" >> "$1";
        e=$(( ${EPOCHREALTIME/./} + $2 * 1000 )); while (( ${EPOCHREALTIME/./} < e )); do :; done;
        read -r u _ < /proc/uptime; echo "'"$r"' hog_end $u" >> "$1"' hog "$events" "$ms"
      ;;
    clock)
      rand 1 3600
      s=$R
      rand 0 1
      ((R == 0)) && s=$((-s))
      ev "$r" clock_step "$s"
      hil_clock
      printf -v to '%d.%06d' $((HIL_US / 1000000 + s)) $((HIL_US % 1000000))
      date -s "@$to" > /dev/null
      hil_nap 1.5
      ev "$r" clock_back "$((-s))"
      hil_clock
      printf -v to '%d.%06d' $((HIL_US / 1000000 - s)) $((HIL_US % 1000000))
      date -s "@$to" > /dev/null
      ;;
    plant)
      rand 0 1000
      delay=$R
      ev "$r" plant "$delay"
      stop_plant
      nap_ms "$delay"
      ev "$r" plant_start
      start_plant
      ;;
    vcan)
      rand 200 3000
      ms=$R
      ev "$r" vcan_down "$ms"
      ip link set vcan0 down
      nap_ms "$ms"
      ev "$r" vcan_up
      ip link set vcan0 up
      ;;
  esac
  # Time to recover (2 s is the bound judged) and to settle before the next round.
  hil_nap 4
  # A latched state (a false alarm of this round: the checker reports it) would hold every later round
  # off running: the operator's acknowledge releases it, so that each round starts from running. Its exit
  # status is recorded (0: something was latched; 1: nothing was).
  ack_rc=0
  TANKD_RUNTIME_DIR="$work/run" "$tankctl" acknowledge >> "$work/acknowledge.txt" 2>&1 || ack_rc=$?
  ev "$r" ack "$ack_rc"
  hil_nap 1
done
ev "$((rounds + 1))" end
kill -TERM "$tankd_pid" 2>/dev/null || true
end_tankd
stop_plant
echo "$seed" > "$work/seed"
echo "$rounds" > "$work/rounds"
touch "$work/acknowledge.txt"
cp "$work"/*.txt "$work"/*.csv "$work"/*.log "$work"/*.ndjson "$work/tankd.json" "$work/seed" "$work/rounds" \
  "$out/"
"$TANK_PY" "$TANK_SRC/hil/tests/chaos_check.py" "$out"
