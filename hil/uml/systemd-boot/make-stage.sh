#!/usr/bin/env bash
# make-stage.sh STAGE KVER HARNESS_DIR — add the boot test's own files to the
# staging tree that becomes the guest's upper layer (after cmake --install).
# Everything here is test-specific; the shipped units are used as installed.
set -euo pipefail
stage=$1 kver=$2 here=$3
sd=$stage/etc/systemd/system
mkdir -p "$sd/systemd-networkd.service.d" "$stage/etc/modules-load.d" "$stage/etc/sysusers.d" "$stage/usr/lib/modules" "$stage/etc/tankd"

# A machine of its own: a fresh machine ID, no file systems to mount.
od -An -N16 -tx1 /dev/urandom | tr -d ' \n' >"$stage/etc/machine-id"
echo >>"$stage/etc/machine-id"
: >"$stage/etc/fstab"

# systemd-modules-load and the kernel's modprobe find the UML kernel's modules.
ln -sfn "/usr/lib/uml/modules/$kver" "$stage/usr/lib/modules/$kver"
printf '%s\n' can can_raw vcan >"$stage/etc/modules-load.d/tank-boot-test.conf"

# Units that cannot work in UML (no binfmt_misc, no static device nodes to
# create, no network time, no modprobe binary: kmod is not installed), and
# units that only cost boot time here (every process costs ~0.1 s in UML, far
# more under load): logins (gettys, logind, utmp), D-Bus (systemctl talks to
# systemd directly; networkd does without), moving the journal to /var (it
# stays in /run), remounting the overlay root, the random seed, sysctl.d,
# network units from the kernel command line, static /dev nodes.
for u in kmod-static-nodes.service systemd-binfmt.service proc-sys-fs-binfmt_misc.automount \
         proc-sys-fs-binfmt_misc.mount systemd-timesyncd.service getty.target systemd-logind.service \
         systemd-user-sessions.service systemd-update-utmp.service systemd-update-utmp-runlevel.service \
         dbus.service dbus.socket systemd-journal-flush.service modprobe@.service systemd-remount-fs.service \
         systemd-random-seed.service systemd-sysctl.service systemd-network-generator.service \
         systemd-tmpfiles-setup-dev.service; do
  ln -sfn /dev/null "$sd/$u"
done
# Without udev, networkd waits for udev to initialise each link (vcan0 stays
# "pending"); with a read-only /sys it behaves as in a container and doesn't.
cat >"$sd/systemd-networkd.service.d/tank-boot-test.conf" <<'EOF'
[Service]
ReadOnlyPaths=/sys
EOF

# The checker is copied into the stage: the guest mounts a tmpfs on /tmp, so a
# source tree there (a clone in /tmp) would not be seen through the lower layer.
install -D -m 0755 "$here/checker.sh" "$stage/usr/local/libexec/tank-boot-test/checker.sh"
sed "s|@CHECKER@|/usr/local/libexec/tank-boot-test/checker.sh|g" "$here/tank-boot-checker.service.in" \
  >"$sd/tank-boot-checker.service"

# The rig's config for this test: the SocketCAN driver on vcan0, a real-time
# priority other than the default (the checker compares it), the test hook
# that stalls the RT loop, the plant starting at the setpoint.  The loop runs
# at 20 ms (telemetry 50 Hz) and tank-plant integrates at 5 ms: the whole guest
# runs on a fraction of one host core, and at 10 ms under a loaded host the
# RT thread's overruns starved the I/O thread that sends the watchdog pings
# (a watchdog kill before the test's own, once in six runs).
cp "$here/tankd-test.json" "$stage/etc/tankd/tankd.json"

# tank-plant's ground truth (CSV at the sensor rate) for the checks of the
# pump's flow: the unit's own command line plus --log.  Nice=-10: tank-plant
# stands for the rig's hardware, whose pump timeout does not wait for a CPU;
# in the guest it competes with systemd, journald and the checker.
mkdir -p "$sd/tank-plant.service.d"
cat >"$sd/tank-plant.service.d/tank-boot-test.conf" <<'EOF2'
[Service]
RuntimeDirectory=tank-plant
RuntimeDirectoryPreserve=yes
Nice=-10
ExecStart=
ExecStart=/usr/bin/tank-plant --config /etc/tankd/tankd.json --log /run/tank-plant/plant.csv
EOF2

# An operator account in group tankd (as `usermod -aG tankd NAME` would make
# it): the checker's positive case for the control socket.
cat >"$stage/etc/sysusers.d/tank-boot-test.conf" <<'EOF2'
u tankop - "tankd boot test operator" / /usr/sbin/nologin
m tankop tankd
EOF2

# --- tank-monitor: begin ------------------------------------------------------
# tank-monitor.service as shipped, enabled as `systemctl enable` would (the
# link systemd's [Install] WantedBy=multi-user.target names); the checker
# scrapes it beside tankd (its blocks in checker.sh, its checks in
# check_results.py are marked like this one).
mkdir -p "$sd/multi-user.target.wants"
ln -sfn /usr/lib/systemd/system/tank-monitor.service "$sd/multi-user.target.wants/tank-monitor.service"
# --- tank-monitor: end --------------------------------------------------------
