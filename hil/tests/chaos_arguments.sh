#!/usr/bin/env bash
# chaos.sh refuses bad arguments by name before it starts anything (no guest, no tankd, no plant): an unknown
# event, an empty event list, ROUNDS and SEED that are not whole numbers. On the host; nothing runs.
set -euo pipefail
chaos="${BASH_SOURCE[0]%/*}/chaos.sh"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
fails=0
expect() {  # expect MESSAGE ROUNDS SEED [EVENTS]
  local want=$1 err rc=0
  shift
  err=$(bash "$chaos" /bin/false /bin/false /bin/false "$out/o" "$@" 2>&1 >/dev/null) || rc=$?
  if ((rc == 0)) || [[ $err != *"$want"* ]]; then
    echo "FAIL: chaos.sh $*: exit $rc, '$err' (expected a failure saying '$want')" >&2
    fails=$((fails + 1))
  else
    echo "ok: chaos.sh $*: $err"
  fi
}
expect "unknown chaos event 'bogus' (EVENTS: some of kill term stop starve clock plant vcan)" 2 1 kill,bogus
expect "unknown chaos event 'KILL'" 2 1 KILL
expect "EVENTS names no event" 2 1 ,
expect "ROUNDS must be a whole number >= 1, got '0'" 0 1
expect "ROUNDS must be a whole number >= 1, got 'ten'" ten 1
expect "SEED must be a whole number >= 0, got '-3'" 2 -3
expect "SEED must be a whole number >= 0, got '1e3'" 2 1e3
[ ! -e "$out/o" ] || { echo "FAIL: chaos.sh made its output folder before refusing" >&2; fails=$((fails + 1)); }
exit $((fails > 0))
