#!/usr/bin/env bash
# smoke-test.sh — checks that SocketCAN works where it runs: vcan0 exists and is
# up, and frames sent with cansend come back through candump.  Meant to be run
# through run-in-uml.sh (exit 0 = pass):
#   hil/uml/run-in-uml.sh --timeout 120 -- hil/uml/smoke-test.sh
# In a UML guest every new process costs ~0.1 s, so this uses bash builtins
# (read, [[ ]], printf) rather than cat/grep/awk where it can.
set -euo pipefail
HIL_NAME=smoke-test
. "${BASH_SOURCE[0]%/*}/../tests/lib/preamble.sh"

iface=${TANK_CAN_IFACE:-vcan0}
uptime_s() { local u _; read -r u _ </proc/uptime && echo "$u"; }

[ -r /proc/uptime ] && echo "smoke-test: started at uptime $(uptime_s)s"
hil_need_tools can-utils candump cansend

d=/sys/class/net/$iface
[ -d "$d" ] || hil_fail "$iface does not exist"
read -r type <"$d/type"; read -r flags <"$d/flags"; read -r qlen <"$d/tx_queue_len"; read -r mtu <"$d/mtu"
[ "$type" = 280 ] || hil_fail "$iface is not a CAN interface (ARPHRD $type)"
(( flags & 1 )) || hil_fail "$iface is not up (flags $flags)"
hil_ok "$iface exists and is up (txqueuelen $qlen, mtu $mtu)"

# -L: log format "(time) iface id#data"; -n 2: exit after two frames;
# -T 5000: give up after 5 s without a frame.
exec {dump}< <(exec candump -L -n 2 -T 5000 "$iface" 2>&1)
cand=$!
hil_at_exit 'kill "$cand" 2>/dev/null || true'

# Wait (up to 5 s) until candump's socket is bound: can.ko lists every receiver
# in /proc/net/can/rcvlist_all.  Without that file, just give it a second.
registered() {
  local line
  [ -r /proc/net/can/rcvlist_all ] || return 2
  while read -r line; do [[ " $line " == *" $iface "* ]] && return 0; done </proc/net/can/rcvlist_all
  return 1
}
for _ in {1..50}; do
  rc=0; registered || rc=$?
  [ "$rc" -eq 1 ] || break
  hil_nap 0.1
done
[ "$rc" -ne 2 ] || hil_nap 1
[ "$rc" -ne 1 ] || hil_fail "candump did not bind to $iface within 5 s"

frames=(123#DEADBEEF 1ABCDEF0#0011223344556677)   # standard and extended id
for f in "${frames[@]}"; do cansend "$iface" "$f" || hil_fail "cansend $iface $f failed"; done

for f in "${frames[@]}"; do
  line=""
  read -r -t 10 -u "$dump" line || hil_fail "candump received no frame (wanted $f)"
  [[ $line == *" $iface $f" ]] || hil_fail "candump received '$line', expected '$iface $f'"
done
rc=0; wait "$cand" || rc=$?
[ "$rc" -eq 0 ] || hil_fail "candump exited with status $rc"
hil_ok "cansend -> candump on $iface: ${#frames[@]} frames (standard and extended id) received intact"
echo "smoke-test: PASS"
