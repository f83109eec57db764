#!/bin/sh
# The sysusers.d entry creates the tankd system user and group, without a
# login shell, in a throwaway root (the host's /etc is not touched).
# Usage: sysusers.sh FILE
set -eu
root=$(mktemp -d /var/tmp/tankd-sysusers.XXXXXX)
trap 'rm -rf "$root"' EXIT
mkdir -p "$root/etc"
systemd-sysusers --root="$root" "$(realpath "$1")"
fail=0
user=$(grep '^tankd:' "$root/etc/passwd" || true)
group=$(grep '^tankd:' "$root/etc/group" || true)
echo "passwd: $user"
echo "group:  $group"
uid=$(echo "$user" | cut -d: -f3)
gid=$(echo "$user" | cut -d: -f4)
[ -n "$user" ] || { echo "no tankd user created" >&2; fail=1; }
[ -n "$group" ] && [ "$(echo "$group" | cut -d: -f3)" = "$gid" ] || { echo "no tankd group, or not the user's primary group" >&2; fail=1; }
[ -n "$uid" ] && [ "$uid" -lt 1000 ] && [ "$uid" -gt 0 ] || { echo "tankd uid '$uid' is not a system uid" >&2; fail=1; }
[ "$(echo "$user" | cut -d: -f7)" = /usr/sbin/nologin ] || { echo "tankd has a login shell" >&2; fail=1; }
exit $fail
