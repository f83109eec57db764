#!/bin/sh
# Proof that verify-units.sh can fail: tankd.service with one defect at a time
# (each of which systemd-analyze verify only warns about, exiting 0, or a
# missing binary) must be rejected, with the defect named on stderr.
# Usage: verify-rejects-broken.sh STAGE SYSTEMD_DIR
set -eu
stage=$1
unit=$2/tankd.service
here=$(dirname "$0")
tmp=$(mktemp -d /var/tmp/tankd-broken.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fail=0
# check NAME SED-EXPRESSION EXPECTED-STDERR-TEXT
check() {
  mkdir -p "$tmp/$1"
  sed -e "$2" "$unit" >"$tmp/$1/tankd.service"
  if cmp -s "$unit" "$tmp/$1/tankd.service"; then
    echo "FAIL $1: the defect was not injected (sed '$2' changed nothing)" >&2
    fail=1
    return
  fi
  if "$here/verify-units.sh" "$stage" "$tmp/$1/tankd.service" >/dev/null 2>"$tmp/$1/err"; then
    echo "FAIL $1: verify-units.sh accepted the broken unit" >&2
    fail=1
  elif ! grep -qF "$3" "$tmp/$1/err"; then
    echo "FAIL $1: rejected, but stderr does not say '$3':" >&2
    cat "$tmp/$1/err" >&2
    fail=1
  else
    echo "ok $1: rejected: $(grep -F "$3" "$tmp/$1/err" | head -1)"
  fi
}
# The unmodified unit passes the same pipeline, so the rejections below are
# the defects' doing.
"$here/verify-units.sh" "$stage" "$unit" >/dev/null
check unknown-key 's/^Restart=on-failure$/Restart=on-failure\nRestrt=on-failure/' "Unknown key 'Restrt' in section [Service]"
check bad-value 's/^WatchdogSec=2s$/WatchdogSec=two/' "Failed to parse"
check bad-family 's/^RestrictAddressFamilies=AF_UNIX AF_CAN AF_NETLINK$/RestrictAddressFamilies=AF_UNIX AF_CANN AF_NETLINK/' "AF_CANN"
check bad-syscall-group 's/^SystemCallFilter=~@privileged$/SystemCallFilter=~@privilegd/' "@privilegd"
check missing-binary 's#^ExecStart=/usr/bin/tankd #ExecStart=/usr/bin/tankd-missing #' "is not executable"
exit $fail
