#!/bin/bash
# shellcheck disable=SC2016  # wait_for conditions are eval'ed later: single quotes
# checker.sh — the boot test's checker, run by tank-boot-checker.service
# inside the UML guest once tankd.service and tank-plant.service have started.
#
# It acts on the service as an operator would and collects evidence; it does
# not judge.  Every file goes to /tank-results (shared with the host), where
# check_results.py decides pass or fail.  In order:
#   initial      systemctl show, /proc/PID/task/*/stat, status, limits, passwd/group,
#                vcan0 from /sys, tankctl status, 1 s of telemetry as root
#   access       as nobody (not in group tankd): tankctl status (must be refused),
#                0.5 s of telemetry (must work); as tankop (member of tankd): status (must work)
#   watchdog     stall_loop 10 s (test hook) -> systemd's watchdog kills, Restart= restarts
#   sigkill      kill -KILL MainPID -> restarted by Restart=on-failure
#   reload       new setpoint in /etc/tankd/tankd.json, systemctl reload, 1 s of telemetry
#   operating    a fault run (an overrun, a sensor timeout) recorded until Ctrl-C;
#                an invalid edit that systemctl reload must refuse; tankctl reload; the journal
#                by priority and by TANKD_EVENT (exported as JSON in the collect step)
#   stop         systemctl stop tankd; the bus log (candump) and tank-plant's CSV
#   journal      journalctl -u tankd, journalctl -b
# Then writes checker-done and powers off.  In the guest each process costs
# ~0.1 s and each systemctl ~0.4 s: builtins where possible, few polls.
set -u
R=/tank-results
W=/run/tank-boot-test          # scratch on tmpfs, writable by nobody too (RuntimeDirectory=)
U=tankd.service
CTL=/run/tankd/control.sock
: >"$R/checker.log"
: >"$R/steps.txt"

exec {idle}<> <(:)
nap() { read -r -t "$1" -u "$idle" _ || true; }
uptime_cs() { local u _; read -r u _ </proc/uptime; echo $(( ${u/./} )); }   # centiseconds
log() { local u _; read -r u _ </proc/uptime; printf '%8s %s\n' "$u" "$*" >>"$R/checker.log"; }
# step NAME RC: what the checker did and how that went, for check_results.py.
step() { printf '%s %s\n' "$1" "$2" >>"$R/steps.txt"; log "step $1: rc $2"; }

declare -A P
props() {
  P=()
  local line
  while IFS= read -r line; do P[${line%%=*}]=${line#*=}; done \
    < <(/usr/bin/systemctl show "$U" -p ActiveState,SubState,MainPID,NRestarts,Result 2>>"$R/checker.log")
}
# wait_for WHAT TIMEOUT_S CONDITION: poll the unit until CONDITION (on P) holds.
# CONDITION is eval'ed at each poll, hence passed in single quotes (SC2016).
wait_for() {
  local deadline=$(( $(uptime_cs) + $2 * 100 ))
  while :; do
    props
    if eval "$3"; then log "$1: ${P[*]@K}"; return 0; fi
    if (( $(uptime_cs) > deadline )); then log "timeout ($2 s) waiting for $1: ${P[*]@K}"; return 1; fi
    nap 0.2
  done
}
snapshot() { /usr/bin/systemctl show "$U" >"$R/show-$1.txt" 2>&1; }
ctl_raw() {  # JSON request to the control socket as root -> one response line on stdout
  /usr/bin/python3 -I -S -c '
import socket, sys
s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.settimeout(5)
s.connect(sys.argv[1])
s.sendall(sys.argv[2].encode() + b"\n")
print(s.makefile().readline(), end="")' "$CTL" "$1"
}

log "checker started"
/usr/bin/candump -L vcan0 >"$W/bus.log" 2>"$W/candump.err" & dump_pid=$!

# --- initial -----------------------------------------------------------------
wait_for "tankd active" 60 '[ "${P[ActiveState]}" = active ]'; step initial_active $?
# One systemctl for the three units (blocks separated by an empty line).
/usr/bin/systemctl show "$U" tank-plant.service systemd-networkd.service >"$R/show-initial.txt" 2>&1
pid=${P[MainPID]}
echo "$pid" >"$R/pid-initial.txt"
# Copies with builtins (a cp or cat is a process, ~0.1-1 s in the guest).
copy() { local -a l; mapfile -t l <"$1" && printf '%s\n' "${l[@]}" >"$R/$2"; }
for t in /proc/"$pid"/task/*; do
  read -r st <"$t/stat" && printf '%s\n' "$st"
done >"$R/tasks-initial.txt" 2>>"$R/checker.log"
copy "/proc/$pid/status" proc-status-initial.txt
copy "/proc/$pid/limits" proc-limits-initial.txt
copy /etc/passwd passwd.txt
copy /etc/group group.txt
{ read -r typ </sys/class/net/vcan0/type; read -r fl </sys/class/net/vcan0/flags
  read -r op </sys/class/net/vcan0/operstate; echo "type $typ flags $fl operstate $op"; } >"$R/vcan0.txt" 2>&1
/usr/bin/stat -c '%a %U %G %n' /run/tankd /run/tankd/* >"$R/runtime-dir.txt" 2>&1
/usr/bin/tankctl status --json >"$R/status-initial.json" 2>&1; step status_root $?
/usr/bin/tankctl status >"$R/status-initial.txt" 2>&1; step status_summary $?
/usr/bin/tankctl record "$W/telemetry-initial.ndjson" --duration 1 >/dev/null 2>>"$R/checker.log"; step telemetry_root $?

# --- tank-monitor: begin ------------------------------------------------------
# tank-monitor.service beside tankd: active as its own user, a scrape of
# /metrics once tankd's telemetry flows (tank_up 1), and the monitor's user
# refused on the control socket.
M=tank-monitor.service
scrape() {  # FILE: GET /metrics until tank_up is 1 (at most 30 s), saved to FILE
  /usr/bin/python3 -I -S -c '
import sys, time, urllib.request
end = time.monotonic() + 30
text = ""
while time.monotonic() < end:
    try:
        text = urllib.request.urlopen("http://127.0.0.1:9478/metrics", timeout=5).read().decode()
        if "\ntank_up 1\n" in text:
            break
    except OSError as e:
        text = "error: %s\n" % e
    time.sleep(0.5)
sys.stdout.write(text)' >"$R/$1" 2>&1
}
mon_deadline=$(( $(uptime_cs) + 3000 ))
while [ "$(/usr/bin/systemctl show -p ActiveState --value "$M" 2>>"$R/checker.log")" != active ] &&
      (( $(uptime_cs) < mon_deadline )); do nap 0.2; done
/usr/bin/systemctl show "$M" -p ActiveState,SubState,MainPID,NRestarts,Result,User >"$R/show-monitor.txt" 2>&1
scrape monitor-metrics.txt; step monitor_scrape $?
/usr/bin/setpriv --reuid=tank-monitor --regid=tank-monitor --clear-groups -- /usr/bin/tankctl status \
  >"$R/monitor-control.txt" 2>&1; step monitor_control $?
# --- tank-monitor: end --------------------------------------------------------

# --- access --------------------------------------------------------------------
nobody=(/usr/bin/setpriv --reuid=nobody --regid=nogroup --clear-groups --)
"${nobody[@]}" /usr/bin/tankctl status >"$R/nobody-control.txt" 2>&1; step nobody_control $?
"${nobody[@]}" /usr/bin/tankctl record "$W/telemetry-nobody.ndjson" --duration 0.5 \
  >"$R/nobody-telemetry.txt" 2>&1; step nobody_telemetry $?
/usr/bin/setpriv --reuid=tankop --regid=tankop --init-groups -- /usr/bin/tankctl status --json \
  >"$R/tankd-group-control.txt" 2>&1; step tankd_group_control $?

# --- watchdog -------------------------------------------------------------------
log "stall_loop 10 s on pid $pid"
ctl_raw '{"cmd":"stall_loop","seconds":10}' >"$R/stall-response.json" 2>&1; step stall_request $?
wait_for "restart after the watchdog" 40 \
  '[ "${P[NRestarts]}" -ge 1 ] && [ "${P[ActiveState]}" = active ] && [ "${P[MainPID]}" != "$pid" ] && [ "${P[MainPID]}" != 0 ]'
step watchdog_restart $?
snapshot watchdog
pid=${P[MainPID]}
echo "$pid" >"$R/pid-watchdog.txt"

# --- sigkill -------------------------------------------------------------------
nap 0.5   # a few telemetry periods of the new instance before it is killed
log "SIGKILL pid $pid"
kill -KILL "$pid"; step sigkill_sent $?
wait_for "restart after SIGKILL" 40 \
  '[ "${P[NRestarts]}" -ge 2 ] && [ "${P[ActiveState]}" = active ] && [ "${P[MainPID]}" != "$pid" ] && [ "${P[MainPID]}" != 0 ]'
step sigkill_restart $?
snapshot sigkill
pid=${P[MainPID]}
echo "$pid" >"$R/pid-sigkill.txt"

# --- reload --------------------------------------------------------------------
# The operator's edit, with builtins: setpoint 0.4 -> 0.45 m.
mapfile -t cfg </etc/tankd/tankd.json
printf '%s\n' "${cfg[@]/\"setpoint_m\": 0.4,/\"setpoint_m\": 0.45,}" >/etc/tankd/tankd.json; step config_edit $?
copy /etc/tankd/tankd.json reload-config.json
/usr/bin/systemctl reload "$U" >"$R/reload.txt" 2>&1; step reload $?
nap 0.5
/usr/bin/tankctl record "$W/telemetry-reload.ndjson" --duration 1 >/dev/null 2>>"$R/checker.log"; step telemetry_reload $?
snapshot reload

# --- operating -----------------------------------------------------------------
# Kept apart from the other blocks. A fault run while `tankctl record` runs
# until it is interrupted: an overrun (a 0.3 s stall, below the 2 s watchdog),
# then a sensor timeout (tank-plant stopped for 0.6 s with SIGSTOP).
/usr/bin/tankctl record "$W/telemetry-fault.ndjson" >"$R/record-fault.txt" 2>&1 & rec_pid=$!
nap 0.5
ctl_raw '{"cmd":"stall_loop","seconds":0.3}' >"$R/stall-short-response.json" 2>&1; step overrun_request $?
nap 1
plant_pid=$(/usr/bin/systemctl show -p MainPID --value tank-plant.service 2>>"$R/checker.log")
log "SIGSTOP tank-plant pid $plant_pid for 0.6 s"
kill -STOP "$plant_pid"; step plant_sigstop $?
nap 0.6
kill -CONT "$plant_pid"; step plant_sigcont $?
nap 1.5   # recovery_samples good samples bring tankd back to running
kill -INT "$rec_pid"; wait "$rec_pid"; step record_fault_until_interrupted $?
echo "$pid" >"$R/pid-fault.txt"
# An invalid edit: systemctl reload must fail, and the running configuration stay.
mapfile -t good </etc/tankd/tankd.json
printf '%s\n' "${good[@]/\"setpoint_m\": 0.45,/\"setpoint_m\": \"high\",}" >/etc/tankd/tankd.json; step config_break $?
copy /etc/tankd/tankd.json reload-invalid-config.json
/usr/bin/systemctl reload "$U" >"$R/reload-invalid.txt" 2>&1; step reload_invalid $?
/usr/bin/tankctl record "$W/telemetry-after-invalid.ndjson" --duration 1 >/dev/null 2>>"$R/checker.log"
step telemetry_after_invalid $?
snapshot reload-invalid
printf '%s\n' "${good[@]}" >/etc/tankd/tankd.json; step config_restore $?
/usr/bin/tankctl reload >"$R/tankctl-reload.txt" 2>&1; step tankctl_reload $?
# tankctl watch across the stop below: it must end with exit 0 (tankd's last line says stopped).
/usr/bin/tankctl watch --json >"$W/watch-stop.ndjson" 2>"$R/watch-stop.err" & watch_pid=$!
nap 0.3
# --- tank-monitor: begin ------------------------------------------------------
# After the watchdog kill and the SIGKILL, the monitor has reconnected by itself.
scrape monitor-metrics-end.txt; step monitor_scrape_end $?
# --- tank-monitor: end --------------------------------------------------------

# --- stop ----------------------------------------------------------------------
read -r stop_up _ </proc/uptime
/usr/bin/systemctl stop "$U" >"$R/stop.txt" 2>&1; step stop $?
date_stop=$(/usr/bin/date +%s.%N)
echo "$date_stop" >"$R/stop-realtime.txt"
log "tankd stopped (uptime at the request $stop_up)"
nap 0.5  # the plant and candump see the bus after the stop
snapshot stop
# Bounded: a watch that does not end is killed and counts as rc 124.
for _ in {1..50}; do kill -0 "$watch_pid" 2>/dev/null || break; nap 0.1; done
if kill -0 "$watch_pid" 2>/dev/null; then kill -KILL "$watch_pid"; wait "$watch_pid"; step watch_exit_at_stop 124
else wait "$watch_pid"; step watch_exit_at_stop $?; fi
kill -TERM "$dump_pid"; wait "$dump_pid"; step candump $?
/usr/bin/systemctl stop tank-plant.service >/dev/null 2>&1; step plant_stop $?

# --- collect -------------------------------------------------------------------
/usr/bin/cp "$W"/*.ndjson "$W/bus.log" "$W/candump.err" "$R/" 2>>"$R/checker.log"
/usr/bin/cp /run/tank-plant/*.csv "$R/" 2>>"$R/checker.log"
/usr/bin/journalctl -u "$U" -o short-monotonic --no-pager >"$R/journal-tankd.txt" 2>&1; step journal_tankd $?
# --- tank-monitor: begin ------------------------------------------------------
/usr/bin/journalctl -u tank-monitor.service -o short-monotonic --no-pager >"$R/journal-monitor.txt" 2>&1
# --- tank-monitor: end --------------------------------------------------------
/usr/bin/journalctl -b -o short-monotonic --no-pager >"$R/journal-all.txt" 2>&1
# The journal as an operator filters it, with every field.
/usr/bin/journalctl -u "$U" -p warning -o json --no-pager >"$R/journal-warning.json" 2>&1; step journal_warning $?
/usr/bin/journalctl -u "$U" TANKD_EVENT=safety_transition -o json --no-pager >"$R/journal-transitions.json" 2>&1
step journal_transitions $?
/usr/bin/journalctl -u "$U" -o json --no-pager >"$R/journal-tankd.json" 2>&1
# ...and as printed, for docs/operating.md's operator session.
/usr/bin/journalctl -u "$U" -p warning --no-pager >"$R/journal-warning.txt" 2>&1
/usr/bin/journalctl -u "$U" TANKD_EVENT=safety_transition --no-pager >"$R/journal-transitions.txt" 2>&1
/usr/bin/systemd-analyze >"$R/analyze.txt" 2>&1
log "checker done"
/usr/bin/sync
: >"$R/checker-done"
/usr/bin/systemctl poweroff --no-block
