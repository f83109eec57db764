# shellcheck shell=sh
# stage1-init.sh — PID 1 of the UML guest before systemd (sourced by busybox sh
# from the init that boot-test.sh writes; that init sets P, MOD and KVER).
#
# Builds the guest's root and hands PID 1 to systemd:
#   overlay: lower = the host's / (hostfs, read-only through the overlay),
#            upper + work = a tmpfs, seeded with $P/stage (the install tree and
#            the harness's files);
#   /etc/systemd/system: a tmpfs of its own (what the host enabled stays out),
#            seeded with $P/stage/etc/systemd/system;
#   /tank-results: a bind of $P/results, the only directory shared with the host.
# Busybox applets are called by full path: through hostfs the host's /proc is
# visible until ours is mounted, and an applet re-executing /proc/self/exe
# would start a second UML kernel.
BB=/bin/busybox
T=$P/t
R=$T/root
mark() { read -r up _ </proc/uptime; echo "$up $1" >>"$P/results/stage1-times.txt"; }
halt() { $BB poweroff -f; while :; do $BB sleep 1; done; }
fail() { echo "tank-boot-test (stage 1): $*" >&2; echo "$*" >"$P/stage1-failed"; halt; }

$BB mount -t proc proc /proc || fail "mount /proc"
$BB mount -t sysfs sysfs /sys || fail "mount /sys"
[ -c /dev/tty1 ] || $BB mount -t devtmpfs devtmpfs /dev || fail "mount /dev"
exec </dev/null >/dev/tty1 2>&1
mark "stage 1 started"

$BB insmod "$MOD/kernel/fs/overlayfs/overlay.ko" || fail "insmod $MOD/kernel/fs/overlayfs/overlay.ko"
$BB mount -t tmpfs -o mode=0755 tmpfs "$T" || fail "mount the tmpfs for the upper layer on $T"
$BB mkdir -p "$T/upper" "$T/work" "$R" || fail "mkdir in $T"
$BB cp -a "$P/stage/." "$T/upper/" || fail "cp $P/stage into the upper layer"
# A whiteout: without /.dockerenv systemd does not take the guest for a docker
# container (it would go to rescue mode).
$BB mknod "$T/upper/.dockerenv" c 0 0 || fail "mknod the whiteout of /.dockerenv"
mark "upper layer copied"
$BB mount -t overlay overlay -o "lowerdir=/,upperdir=$T/upper,workdir=$T/work" "$R" ||
  fail "mount the overlay root (lowerdir=/, upper and work on tmpfs)"
$BB mount -t tmpfs -o mode=0755 tmpfs "$R/etc/systemd/system" || fail "mount a tmpfs on /etc/systemd/system"
$BB cp -a "$P/stage/etc/systemd/system/." "$R/etc/systemd/system/" || fail "cp the harness's /etc/systemd/system"
$BB mkdir -p "$R/tank-results" || fail "mkdir /tank-results"
$BB mount -o bind "$P/results" "$R/tank-results" || fail "bind $P/results on /tank-results"
$BB mount -t proc proc "$R/proc" || fail "mount the new root's /proc"
$BB mount -t sysfs sysfs "$R/sys" || fail "mount the new root's /sys"
$BB mount -t devtmpfs devtmpfs "$R/dev" || fail "mount the new root's /dev"

# Enable the units as an administrator would (systemctl, offline in a chroot).
# shellcheck disable=SC2086  # ENABLE is a list of unit names
$BB chroot "$R" /usr/bin/systemctl --quiet enable $ENABLE >"$P/results/enable.log" 2>&1 ||
  fail "systemctl enable $ENABLE failed: $($BB cat "$P/results/enable.log")"

mark "units enabled; pivot_root and exec systemd"
cd "$R" || fail "cd $R"
$BB mkdir -p oldroot || fail "mkdir /oldroot"
$BB pivot_root . oldroot || fail "pivot_root"
cd / || fail "cd /"
$BB umount -l /oldroot || fail "umount -l /oldroot"
# shellcheck disable=SC2093  # fail only runs when the exec itself fails
exec $BB chroot . /usr/lib/systemd/systemd
fail "exec systemd"
