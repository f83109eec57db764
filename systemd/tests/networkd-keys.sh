#!/bin/sh
# systemd-analyze verify does not read .network/.netdev files and networkd
# has no verify mode in systemd 252, so this checks that every Section.Key
# used is one that this systemd-networkd knows: its parser's key table is in
# the binary as NUL-terminated "Section.Key" strings. (Values are checked for
# real by the UML boot test, where networkd creates vcan0.)
# --expect-fail: some key must be unknown (a test of the test).
# Usage: networkd-keys.sh [--expect-fail] FILE...
set -eu
expect_fail=0
if [ "$1" = "--expect-fail" ]; then expect_fail=1; shift; fi
networkd=/lib/systemd/systemd-networkd
[ -x "$networkd" ] || { echo "networkd-keys: $networkd missing (apt-get install systemd)" >&2; exit 2; }
LC_ALL=C grep -aqP '\x00\QCAN.BitRate\E\x00' "$networkd" || { echo "networkd-keys: cannot read the key table of $networkd" >&2; exit 2; }
unknown=0
checked=0
for f in "$@"; do
  section=
  n=0
  while IFS= read -r line || [ -n "$line" ]; do
    case $line in
      '#'* | ';'* | '') continue ;;
      '['*']') section=${line#[}; section=${section%]}; continue ;;
      *=*) key=${line%%=*} ;;
      *) echo "$f:$((n + 1)): not a key=value line: $line" >&2; unknown=$((unknown + 1)); continue ;;
    esac
    n=$((n + 1))
    checked=$((checked + 1))
    if [ -z "$section" ] || ! LC_ALL=C grep -aqP "\\x00\\Q$section.$key\\E\\x00" "$networkd"; then
      echo "$f: unknown key $section.$key (not in $networkd)" >&2
      unknown=$((unknown + 1))
    fi
  done <"$f"
done
if [ $expect_fail -eq 1 ]; then
  [ $unknown -gt 0 ] || { echo "networkd-keys: all $checked keys known, but an unknown one was expected" >&2; exit 1; }
  echo "networkd-keys: rejected as expected ($unknown unknown key(s))"
  exit 0
fi
[ $unknown -eq 0 ] || exit 1
echo "networkd-keys: $checked keys in $# file(s), all known to $networkd"
