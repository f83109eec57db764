#!/usr/bin/env bash
# hil.active_ftc_transport2s: the three laws in real time over vcan against a
# plant with a 2 s pipe dead time (one UML boot, hil/tests/active_ftc_transport_run.sh),
# then, on the host, tank-sim on the same config and scenario and the checker
# (hil/tests/active_ftc_check.py; docs/testing.md says what it asserts).
#   active_ftc_transport.sh TANKD TANK_PLANT TANKCTL TANK_SIM OUT_DIR
set -euo pipefail
. "${BASH_SOURCE[0]%/*}/lib/preamble.sh"
tankd=$1
plant=$2
tankctl=$3
tank_sim=$4
out=$5
scenario=$TANK_SRC/config/scenarios/hil-loe30-leak-transport2s.json
rm -rf "$out"
# A void run (the checker's exit 75: the guest stalled for more than the law's
# 20 % delay margin, so the run did not measure the law) is made again, at most
# three runs in all; a failure of any bound ends the test at once. Each run's
# files stay in OUT_DIR/run-N.
for n in 1 2 3; do
  run_out=$out/run-$n
  mkdir -p "$run_out"
  echo "hil.active_ftc_transport2s: run $n"
  "$TANK_SRC/hil/uml/run-in-uml.sh" --timeout 360 -- \
    "$TANK_SRC/hil/tests/active_ftc_transport_run.sh" "$tankd" "$plant" "$tankctl" "$scenario" "$run_out"
  rc=0
  "$TANK_PY" "$TANK_SRC/hil/tests/active_ftc_check.py" --out "$run_out" --tank-sim "$tank_sim" \
    --scenario "$scenario" || rc=$?
  [[ $rc -eq 75 ]] || exit "$rc"
done
echo "hil.active_ftc_transport2s: FAILED: three void runs in a row (the host is too loaded for this test)"
exit 1
