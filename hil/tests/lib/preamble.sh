# hil/tests/lib/preamble.sh: sourced by the HIL scripts, on the host or inside the User-Mode Linux guest
# (hil/uml/run-in-uml.sh), where the host's filesystem is the root but /tmp is the guest's own tmpfs, and
# where every new process costs ~0.1 s (more under load): shell builtins wherever they do.
#   . "${BASH_SOURCE[0]%/*}/lib/preamble.sh"          (HIL_NAME=NAME first to name the script otherwise)
# Sets TANK_SRC (the source tree), TANK_PY (Debian's python3: the checkers use its standard library), and
# PYTHONPATH to the test helpers (tests/support: the tankpy package) for inline checkers; at exit, kills the
# script's background jobs and removes its work directories.
HIL_NAME=${HIL_NAME:-${0##*/}}
HIL_NAME=${HIL_NAME%.sh}
TANK_SRC=$(cd "${BASH_SOURCE[0]%/*}/../../.." && pwd)
TANK_PY=/usr/bin/python3
export PYTHONPATH="$TANK_SRC/tests/support${PYTHONPATH:+:$PYTHONPATH}"

hil_fail() { echo "$HIL_NAME: FAIL: $*" >&2; exit 1; }
hil_ok() { echo "$HIL_NAME: ok: $*"; }

# hil_need_tools PACKAGE COMMAND...: fails unless every COMMAND is there, naming the Debian package.
hil_need_tools() {
  local pkg=$1 c
  shift
  for c in "$@"; do
    command -v "$c" >/dev/null 2>&1 || hil_fail "'$c' not found: install the Debian package $pkg"
  done
}

# hil_rig_args TANKD TANK_PLANT TANKCTL OUT_DIR: the arguments of the scripts that run tankd against tank-plant,
# into tankd, plant, tankctl and out (created).
hil_rig_args() {
  (($# == 4)) || hil_fail "usage: $HIL_NAME TANKD TANK_PLANT TANKCTL OUT_DIR (got $# arguments)"
  tankd=$1 plant=$2 tankctl=$3 out=$4
  mkdir -p "$out"
}

_hil_dirs=()
_hil_at_exit=()
_hil_cleanup() {
  local c pids d
  for c in "${_hil_at_exit[@]}"; do eval "$c"; done
  pids=$(jobs -p)
  # shellcheck disable=SC2086  # one pid per word
  [ -z "$pids" ] || kill $pids 2>/dev/null || true
  for d in "${_hil_dirs[@]}"; do
    if [ "${TANK_KEEP_TMP:-0}" = 1 ]; then echo "$HIL_NAME: kept $d"; else rm -rf -- "$d"; fi
  done
}
# hil_at_exit COMMAND: one more thing to do at exit (the script's own trap would replace the preamble's).
hil_at_exit() { _hil_at_exit+=("$1"); }
trap _hil_cleanup EXIT

# hil_workdir VAR PREFIX [BASE]: a fresh directory BASE/PREFIX.XXXXXX into VAR, removed at exit (kept with
# TANK_KEEP_TMP=1). BASE defaults to /var/tmp, which the host and the guest share; /dev/shm is the guest's
# tmpfs, for files written while tankd's cycle runs (a write to the host's filesystem stops the whole guest).
hil_workdir() {
  local -n _dir=$1
  _dir=$(mktemp -d "${3:-/var/tmp}/$2.XXXXXX")
  _hil_dirs+=("$_dir")
}

# hil_nap S: sleeps S seconds without a process (a read that times out on a pipe nobody writes).
exec {_hil_idle}<> <(:)
hil_nap() { read -r -t "$1" -u "$_hil_idle" _ || true; }

# The wall clock in whole microseconds, into HIL_US (no process).
hil_clock() { HIL_US=${EPOCHREALTIME//[!0-9]/}; }

# hil_sleep_until US: until the wall clock reads US microseconds.
hil_sleep_until() {
  local d s
  hil_clock
  d=$(($1 - HIL_US))
  ((d > 0)) || return 0
  printf -v s '%d.%06d' $((d / 1000000)) $((d % 1000000))
  hil_nap "$s"
}

# hil_event FILE NAME: appends "NAME SECONDS" to FILE, the wall clock read just before (HIL_US keeps it);
# tankpy.hil.read_events reads the file.
hil_event() {
  hil_clock
  printf '%s %d.%06d\n' "$2" $((HIL_US / 1000000)) $((HIL_US % 1000000)) >>"$1"
}

# hil_wait_path TEST PATH [SECONDS [PID]]: until [ TEST PATH ] holds (-S a socket, -s a non-empty file), at
# most SECONDS (whole, default 30), and only while PID (if given) runs; status 1 if it never does.
hil_wait_path() {
  local end
  hil_clock
  end=$((HIL_US + ${3:-30} * 1000000))
  until [ "$1" "$2" ]; do
    [ -z "${4:-}" ] || kill -0 "$4" 2>/dev/null || return 1
    hil_clock
    ((HIL_US < end)) || return 1
    hil_nap 0.05
  done
}

# hil_rig_config FILE [OVERRIDES]: writes the bench's tankd.json to FILE, tankd's and tank-plant's both: SocketCAN
# on vcan0, FTC at 10 ms without locking memory (the guest has little), the plant starting at 0.4 m; OVERRIDES
# (a JSON object) merged over it key by key, as the scenario files' overrides are.
hil_rig_config() {
  "$TANK_PY" - "$1" "${2:-{\}}" <<'PY' || hil_fail "hil_rig_config: OVERRIDES is not a JSON object: ${2:-}"
import json, sys
base = {"driver": {"type": "socketcan", "socketcan": {"interface": "vcan0"}}, "control": {"mode": "ftc"},
        "loop": {"period_ms": 10, "lock_memory": False}, "sim": {"x0_m": 0.4}}
def merge(a, b):
    for k, v in b.items():
        a[k] = merge(a.get(k, {}), v) if isinstance(v, dict) and isinstance(a.get(k), dict) else v
    return a
over = json.loads(sys.argv[2])
if not isinstance(over, dict):
    sys.exit(1)
with open(sys.argv[1], "w") as f:
    json.dump(merge(base, over), f, indent=1)
    f.write("\n")
PY
}

# hil_tankd RUN_DIR LOG TANKD CONFIG [ARGS...]: starts TANKD --config CONFIG --runtime-dir RUN_DIR ARGS in the
# background, its stderr in LOG, its pid in HIL_TANKD_PID; returns once both its sockets are in RUN_DIR, and
# fails with its log if it exits first or they are not there within 30 s. A killed tankd's sockets are
# removed first, so that the wait sees the new ones.
hil_tankd() {
  local run_dir=$1 log=$2 tankd=$3 config=$4
  shift 4
  # Only the processes needed: a process start can take seconds in a loaded guest, and the plant's clock runs.
  [ -d "$run_dir" ] || mkdir -p "$run_dir"
  if [ -e "$run_dir/telemetry.sock" ] || [ -e "$run_dir/control.sock" ]; then
    rm -f "$run_dir/telemetry.sock" "$run_dir/control.sock"
  fi
  "$tankd" --config "$config" --runtime-dir "$run_dir" "$@" 2>"$log" &
  HIL_TANKD_PID=$!
  if ! hil_wait_path -S "$run_dir/telemetry.sock" 30 "$HIL_TANKD_PID" ||
     ! hil_wait_path -S "$run_dir/control.sock" 30 "$HIL_TANKD_PID"; then
    cat "$log" >&2
    hil_fail "tankd --config $config made no sockets in $run_dir (it exited, or 30 s passed)"
  fi
}
