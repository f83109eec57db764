#!/bin/sh
# systemd-analyze verify on unit files, with ANY output on stderr counted as a
# failure: verify exits 0 on unknown keys and unparsable values, it only warns.
# verify also checks that ExecStart= binaries exist: the units name /usr/bin,
# so the copies checked here point /usr/bin/ at the staged install tree
# (stage-install.sh); nothing else in the units is changed.
# Usage: verify-units.sh STAGE UNIT...
set -eu
stage=$1
shift
[ -x "$stage/usr/bin/tankd" ] || { echo "verify-units: no staged install in $stage (run stage-install.sh)" >&2; exit 2; }
command -v systemd-analyze >/dev/null || { echo "verify-units: systemd-analyze missing (apt-get install systemd)" >&2; exit 2; }
tmp=$(mktemp -d /var/tmp/tankd-verify.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
for u in "$@"; do
  sed -e "/^Exec[A-Za-z]*=/s#/usr/bin/#$stage/usr/bin/#g" "$u" >"$tmp/$(basename "$u")"
done
set +e
(cd "$tmp" && systemd-analyze verify --man=no --generators=no ./*) >"$tmp.out" 2>"$tmp.err"
rc=$?
set -e
cat "$tmp.out"
if [ $rc -ne 0 ] || [ -s "$tmp.err" ]; then
  sed "s#$stage##g" "$tmp.err" >&2
  echo "verify-units: FAILED (exit $rc, $(wc -l <"$tmp.err") line(s) on stderr) for: $*" >&2
  rm -f "$tmp.out" "$tmp.err"
  exit 1
fi
rm -f "$tmp.out" "$tmp.err"
echo "verify-units: clean: $*"
