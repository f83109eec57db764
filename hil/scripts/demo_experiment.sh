#!/usr/bin/env bash
# make demo, the experiment part: the paper's loe30-leak experiment played on
# tankd live (the sim driver, in real time: 150 s) with `tankctl experiment
# run`, then on the twin (tank-sim) from the live run folder's own copies, and
# the two compared: their metrics side by side and laid over each other.
#   hil/scripts/demo_experiment.sh BUILD_DIR OUT_DIR
# Leaves OUT_DIR/loe30-live/ and OUT_DIR/loe30-twin/ (run folders: manifest,
# metrics, figure.svg), OUT_DIR/loe30-live-vs-twin.md and .svg.
set -euo pipefail
build=$(cd "${1:?usage: demo_experiment.sh BUILD_DIR OUT_DIR}" && pwd)  # absolute: the twin runs from the run folder
out=${2:?usage: demo_experiment.sh BUILD_DIR OUT_DIR}
here=$(cd "$(dirname "$0")/../.." && pwd)
tankd="$build/daemon/tankd"
tankctl="$build/daemon/tankctl"
tank_sim="$build/hil/tank-sim"
mkdir -p "$out"
run_dir=$(mktemp -d /tmp/tankd-experiment.XXXXXX)
export TANKD_RUNTIME_DIR="$run_dir"
tankd_pid=
cleanup() {
  [ -n "$tankd_pid" ] && kill "$tankd_pid" 2>/dev/null
  rm -rf "$run_dir"
}
trap cleanup EXIT

# The demo's tankd (config/tankd-demo.json: the sim plant at rest at the 0.4 m
# setpoint, 0.2 mm sensor noise, a 10 ms loop, 100 Hz telemetry) without its
# scenario, under the active law: the experiment brings the faults.
config="$run_dir/tankd.json"
/usr/bin/python3 - "$here/config/tankd-demo.json" "$config" <<'PY'
import json, sys
doc = json.load(open(sys.argv[1]))
doc["sim"].pop("scenario", None)
doc["control"]["mode"] = "active_ftc"
json.dump(doc, open(sys.argv[2], "w"), indent=2)
PY
rm -rf "$out/loe30-live" "$out/loe30-twin"
echo "demo: tankd on the simulated plant, sockets in $run_dir (not a service)"
"$tankd" --config "$config" --runtime-dir "$run_dir" 2> "$out/tankd-experiment.log" &
tankd_pid=$!
for _ in $(seq 100); do [ -S "$run_dir/control.sock" ] && break; sleep 0.05; done
[ -S "$run_dir/control.sock" ] || { echo "demo: tankd did not start:"; cat "$out/tankd-experiment.log"; exit 1; }

echo "demo: the paper's loe30-leak on tankd, in real time (150 s)"
"$tankctl" experiment run "$here/config/scenarios/loe30-leak.json" --out-dir "$out/loe30-live"
kill "$tankd_pid"
wait "$tankd_pid" || true
tankd_pid=

echo "demo: the same on the twin, from the live run's copies"
(cd "$out/loe30-live" && "$tank_sim" --config config/tankd.json --experiment experiment/loe30-leak.json \
  --out-dir ../loe30-twin > ../loe30-twin.json)
"$tankctl" experiment compare "$out/loe30-live" "$out/loe30-twin" --figure "$out/loe30-live-vs-twin.svg" \
  | tee "$out/loe30-live-vs-twin.md"
