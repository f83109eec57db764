#!/bin/sh
# Builds the .deb with CPack (into a temp dir, so `make package` is not
# disturbed) and checks it: control fields, Depends from dpkg-shlibdeps, the
# conffile, the same files as `cmake --install`, and the maintainer scripts
# through install, reinstall (upgrade path), remove and purge in a throwaway
# root (dpkg --root, scripts run with DPKG_ROOT set). The host's /etc/passwd,
# /etc/group and systemd state are not touched; the test checks that too.
# Usage: check-package.sh BUILD_DIR VERSION
set -eu
build=$1
version=$2
tmp=$(mktemp -d /var/tmp/tankd-package.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fail=0
bad() { echo "FAIL: $*" >&2; fail=1; }
ok() { echo "ok: $*"; }

cpack -G DEB --config "$build/CPackConfig.cmake" -B "$tmp/out" >"$tmp/cpack.log" 2>&1 || { cat "$tmp/cpack.log" >&2; exit 1; }
deb=$(ls "$tmp"/out/tankd_"$version"_*.deb 2>/dev/null | head -1)
[ -n "$deb" ] || { cat "$tmp/cpack.log" >&2; echo "FAIL: no tankd_${version}_*.deb" >&2; exit 1; }
ok "built $(basename "$deb") ($(stat -c %s "$deb") bytes)"

field() { dpkg-deb -f "$deb" "$1"; }
[ "$(field Package)" = tankd ] || bad "Package is '$(field Package)'"
[ "$(field Version)" = "$version" ] || bad "Version is '$(field Version)', expected $version"
depends=$(field Depends)
echo "Depends: $depends"
for dep in systemd libc6 libstdc++6 libsystemd0 libsocketcan2 libspdlog libmicrohttpd12 libjs-dygraphs libplplot17; do
  printf '%s\n' "$depends" | tr ',' '\n' | grep -q "^ *$dep" || bad "Depends lacks $dep (dpkg-shlibdeps should find it)"
done
ctrl=$tmp/ctrl
mkdir "$ctrl"
dpkg-deb -e "$deb" "$ctrl"
[ "$(cat "$ctrl/conffiles")" = /etc/tankd/tankd.json ] || bad "conffiles is '$(cat "$ctrl/conffiles" 2>/dev/null)'"
for s in postinst prerm postrm; do
  [ -x "$ctrl/$s" ] || bad "$s missing or not executable"
  sh -n "$ctrl/$s" || bad "$s: syntax error"
done
# The package holds exactly what cmake --install lays out.
DESTDIR=$tmp/stage cmake --install "$build" --prefix /usr >/dev/null
(cd "$tmp/stage" && find . -type f | sed 's#^\.##' | sort) >"$tmp/installed.txt"
dpkg-deb -c "$deb" | awk '$1 !~ /^d/ {print $6}' | sed 's#^\.##' | sort >"$tmp/packaged.txt"
if cmp -s "$tmp/installed.txt" "$tmp/packaged.txt"; then
  ok "$(wc -l <"$tmp/packaged.txt") files, the same as cmake --install"
else
  bad "package and cmake --install differ:"
  diff "$tmp/installed.txt" "$tmp/packaged.txt" >&2 || true
fi
[ $fail -eq 0 ] || exit 1

# Install, reinstall, remove, purge in a throwaway root. Its dpkg database is
# empty, so the Depends (checked above) cannot be satisfied there.
host_state=$(cat /etc/passwd /etc/group; ls -l /etc/systemd/system/multi-user.target.wants 2>/dev/null || true)
root=$tmp/root
mkdir -p "$root/var/lib/dpkg/updates" "$root/var/lib/dpkg/info" "$root/etc"
: >"$root/var/lib/dpkg/status"
dpkg_root() { dpkg --root="$root" --force-script-chrootless --force-depends --log=/dev/null "$@" >>"$tmp/dpkg.log" 2>&1; }
dpkg_root -i "$deb" || { cat "$tmp/dpkg.log" >&2; bad "dpkg -i failed"; exit 1; }
[ "$(dpkg-query --root="$root" -W -f='${Status}' tankd)" = "install ok installed" ] || bad "not installed in the root"
grep -q '^tankd:x:[0-9]*:[0-9]*:.*:/usr/sbin/nologin$' "$root/etc/passwd" || bad "postinst did not create the tankd user"
grep -q '^tankd:x:' "$root/etc/group" || bad "postinst did not create the tankd group"
grep -q '^tank-monitor:x:[0-9]*:[0-9]*:.*:/usr/sbin/nologin$' "$root/etc/passwd" || bad "postinst did not create the tank-monitor user"
[ -x "$root/usr/bin/tankd" ] && [ -f "$root/etc/tankd/tankd.json" ] || bad "files missing after install"
ok "installed; postinst created $(grep '^tankd:' "$root/etc/passwd")"
# Reinstall = postinst configure with the old version: user kept, edited conffile kept.
echo '{}' >"$root/etc/tankd/tankd.json"
dpkg_root --force-confold -i "$deb" || { cat "$tmp/dpkg.log" >&2; bad "reinstall failed"; }
[ "$(grep -c '^tankd:' "$root/etc/passwd")" = 1 ] || bad "reinstall duplicated the tankd user"
[ "$(cat "$root/etc/tankd/tankd.json")" = '{}' ] || bad "reinstall replaced the edited conffile"
ok "reinstalled; the edited /etc/tankd/tankd.json was kept"
mkdir -p "$root/etc/systemd/system/multi-user.target.wants"
ln -s /usr/lib/systemd/system/tankd.service "$root/etc/systemd/system/multi-user.target.wants/tankd.service"
dpkg_root -r tankd || { cat "$tmp/dpkg.log" >&2; bad "remove failed"; }
[ ! -e "$root/usr/bin/tankd" ] || bad "remove left /usr/bin/tankd"
[ -f "$root/etc/tankd/tankd.json" ] || bad "remove deleted the conffile (only purge may)"
dpkg_root --purge tankd || { cat "$tmp/dpkg.log" >&2; bad "purge failed"; }
[ ! -e "$root/etc/tankd" ] || bad "purge left /etc/tankd"
[ ! -L "$root/etc/systemd/system/multi-user.target.wants/tankd.service" ] || bad "purge left the enablement link"
ok "removed (conffile kept), purged (conffile and enablement link gone)"
[ "$(cat /etc/passwd /etc/group; ls -l /etc/systemd/system/multi-user.target.wants 2>/dev/null || true)" = "$host_state" ] ||
  bad "the host's users, groups or enabled units changed"
exit $fail
