#!/bin/sh
# systemd-analyze security --offline=true with a threshold in tenths of the
# printed exposure (13 = 1.3). Prints the full table and the overall line.
# --expect-fail: the unit must score ABOVE the threshold (a test of the test).
# Usage: security.sh [--expect-fail] THRESHOLD UNIT
set -eu
expect_fail=0
if [ "$1" = "--expect-fail" ]; then expect_fail=1; shift; fi
threshold=$1
unit=$2
command -v systemd-analyze >/dev/null || { echo "security: systemd-analyze missing (apt-get install systemd)" >&2; exit 2; }
set +e
out=$(systemd-analyze security --no-pager --offline=true --threshold="$threshold" "$unit" 2>&1)
rc=$?
set -e
overall=$(printf '%s\n' "$out" | grep 'Overall exposure level' || true)
[ -n "$overall" ] || { printf '%s\n' "$out" >&2; echo "security: no overall exposure line" >&2; exit 2; }
if [ $expect_fail -eq 1 ]; then
  if [ $rc -eq 0 ]; then echo "security: $unit passed threshold $threshold but should not: $overall" >&2; exit 1; fi
  echo "security: rejected as expected (threshold $threshold): $overall"
  exit 0
fi
printf '%s\n' "$out" | grep '✗' || true
echo "$overall (threshold $threshold tenths)"
exit $rc
