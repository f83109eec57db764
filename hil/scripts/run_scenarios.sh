#!/usr/bin/env bash
# Runs the offline scenarios on the simulated plant under the three control
# laws: the paper's six scenarios, then the transport-delay, persistent-fault
# and model-error ones of the active FTC law, then every diagnosis scenario
# (config/scenarios/diag-*.json: one fault the diagnosis isolates per class).
#
#   hil/scripts/run_scenarios.sh TANK_SIM_BINARY RUNS_DIR
#
# For every SCENARIO in the list below and MODE a control law (tank_names.py control_modes) it writes
#   RUNS_DIR/SCENARIO.MODE.csv   every 10th step (tank-sim --out --out-every 10: 10 ms
#                                rows at the 1 ms step, about 200 MB for all runs, not 2 GB)
#   RUNS_DIR/SCENARIO.MODE.json  the metrics line tank-sim prints
#   RUNS_DIR/scenarios.txt       the scenarios in the order run, one a line
#                                (metrics_table.py prints its rows in that order)
# The config and scenario files are taken from the repository this script
# lives in (config/tankd.json, config/scenarios/SCENARIO.json); set
# TANKD_CONFIG to use another config file.
#
# Every run is attempted; the script exits 1 if any of them failed (tank-sim
# exit status != 0, or no metrics line), 2 on bad usage.
set -u -o pipefail

usage() {
  echo "usage: $0 TANK_SIM_BINARY RUNS_DIR" >&2
  exit 2
}
[[ $# -eq 2 ]] || usage

sim=$1
runs=$2
script_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$script_dir/../.." && pwd)
config=${TANKD_CONFIG:-$repo/config/tankd.json}
scenario_dir=$repo/config/scenarios

scenarios=(fault-free loe20-leak loe30-leak loe40-leak additive-periodic loe30-leak-transport1s
           loe30-leak-transport2s loe30-leak-transport4s loe30-leak-transport8s
           loe30-leak-persistent loe30-leak-outlet+10pct)
# The diagnosis scenarios by their files: a new diag-*.json is run without editing this list.
for f in "$scenario_dir"/diag-*.json; do
  [[ -f $f ]] && scenarios+=("$(basename "$f" .json)")
done
mapfile -t modes < <(/usr/bin/python3 "$script_dir/tank_names.py" control_modes)
[[ ${#modes[@]} -gt 0 ]] || { echo "$0: no control modes from $script_dir/tank_names.py" >&2; exit 2; }

if [[ ! -x $sim ]]; then
  echo "$0: tank-sim binary '$sim' does not exist or is not executable" >&2
  exit 2
fi
if [[ ! -f $config ]]; then
  echo "$0: config file '$config' not found" >&2
  exit 2
fi
mkdir -p "$runs" || { echo "$0: cannot create '$runs'" >&2; exit 2; }
printf '%s\n' "${scenarios[@]}" >"$runs/scenarios.txt" || { echo "$0: cannot write '$runs/scenarios.txt'" >&2; exit 2; }

failed=()
for scenario in "${scenarios[@]}"; do
  scenario_file=$scenario_dir/$scenario.json
  for mode in "${modes[@]}"; do
    name=$scenario.$mode
    csv=$runs/$name.csv
    json=$runs/$name.json
    err=$runs/$name.stderr
    rm -f "$csv" "$json" "$err"
    if [[ ! -f $scenario_file ]]; then
      echo "$name: FAILED: scenario file '$scenario_file' not found" >&2
      failed+=("$name")
      continue
    fi
    # tank-sim prints exactly one JSON object on stdout.
    if "$sim" --config "$config" --scenario "$scenario_file" --mode "$mode" --out "$csv" --out-every 10 \
        >"$json.tmp" 2>"$err" && [[ -s $json.tmp ]] && grep -q '^{.*}$' "$json.tmp"; then
      mv "$json.tmp" "$json"
      [[ -s $err ]] || rm -f "$err"
      echo "$name: ok $(cat "$json")"
    else
      rc=$?
      echo "$name: FAILED (status $rc); stderr:" >&2
      sed 's/^/  /' "$err" >&2
      rm -f "$json.tmp" "$csv"
      failed+=("$name")
    fi
  done
done

if [[ ${#failed[@]} -gt 0 ]]; then
  echo "$0: ${#failed[@]} run(s) failed: ${failed[*]}" >&2
  exit 1
fi
echo "all ${#scenarios[@]} scenarios x ${#modes[@]} modes written to $runs"
