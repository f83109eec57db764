#!/usr/bin/env bash
# can-available.sh — does this (host) kernel give us usable virtual CAN?
#
#   hil/uml/can-available.sh [--existing] [-v] [IFACE]     (IFACE: vcan0)
#
# Exit 0 when AF_CAN raw sockets work and IFACE exists and is up, or (without
# --existing) when a vcan interface can be created here (tried with a throw-away
# link that is deleted again).  Exit 1 otherwise.  -v says why on stderr.
# run-in-uml.sh uses '--existing vcan0' to decide whether it needs a UML guest.
set -uo pipefail

existing=0 verbose=0 iface=vcan0
for a in "$@"; do
  case $a in
    --existing) existing=1 ;;
    -v|--verbose) verbose=1 ;;
    -h|--help) sed -n '2,9p' "$0" >&2; exit 2 ;;
    -*) echo "can-available: unknown option '$a'" >&2; exit 2 ;;
    *) iface=$a ;;
  esac
done
no() { [ "$verbose" -eq 0 ] || echo "can-available: no: $*" >&2; exit 1; }
yes() { [ "$verbose" -eq 0 ] || echo "can-available: yes: $*" >&2; exit 0; }

# Can the kernel open an AF_CAN raw socket (this autoloads can/can-raw)?
af_can() {
  local py
  for py in /usr/bin/python3 python3; do
    if command -v "$py" >/dev/null 2>&1; then
      "$py" -c 'import socket; socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()' \
        >/dev/null 2>&1
      return
    fi
  done
  [ -d /proc/net/can ]   # no python: can.ko's procfs directory is the next best sign
}

iface_up() {
  local d=/sys/class/net/$1
  [ -d "$d" ] || return 1
  [ "$(cat "$d/type" 2>/dev/null)" = 280 ] || return 1   # ARPHRD_CAN
  [ $(( $(cat "$d/flags" 2>/dev/null || echo 0) & 1 )) -eq 1 ]   # IFF_UP
}

if iface_up "$iface"; then
  af_can || no "$iface is there but AF_CAN sockets cannot be opened"
  yes "$iface exists and is up"
fi
[ "$existing" -eq 0 ] || no "$iface does not exist or is not an up CAN interface"
af_can || no "the kernel has no AF_CAN (CONFIG_CAN unset or can/can-raw not loadable)"

command -v ip >/dev/null 2>&1 || no "no 'ip' command (iproute2)"
probe=vcanprobe$$
if ip link add dev "$probe" type vcan >/dev/null 2>&1; then
  ip link delete dev "$probe" >/dev/null 2>&1
  yes "a vcan interface can be created here ('ip link add dev $iface type vcan')"
fi
no "cannot create a vcan interface (no vcan module, or not root)"
