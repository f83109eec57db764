#!/usr/bin/python3
"""Judge the boot test from the files checker.sh left in RESULTS_DIR.

    check_results.py RESULTS_DIR [--config hil/uml/systemd-boot/tankd-test.json]

Prints one line per check ("ok: ..." or "FAIL: ..."); exit 0 when all pass.
A missing or unreadable file fails the checks that need it, never passes them.
"""
import argparse
import json
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", "tests", "support"))
# The test config keeps the default CAN IDs.
from tankpy.can import PUMP_COMMAND_ID, crc_ok, parse_candump  # noqa: E402
from tankpy.monitor import parse_exposition  # noqa: E402
from tankpy.procfs import SCHED_FIFO  # noqa: E402
from tankpy import telemetry  # noqa: E402


class Checks:
    def __init__(self, results):
        self.results = results
        self.failed = []
        self.passed = 0

    def check(self, ok, what, detail=""):
        if ok:
            self.passed += 1
            print(f"ok: {what}" + (f" ({detail})" if detail else ""))
        else:
            self.failed.append(what)
            print(f"FAIL: {what}" + (f": {detail}" if detail else ""))
        return ok

    def text(self, name):
        try:
            with open(os.path.join(self.results, name), encoding="utf-8", errors="replace") as f:
                return f.read()
        except OSError:
            return None

    def need(self, name):
        t = self.text(name)
        if t is None:
            self.check(False, f"result file {name} exists", "missing: the checker did not get that far")
        return t


def parse_show(text, block=0):
    """Properties of the BLOCK-th unit of a `systemctl show` (units separated by an empty line)."""
    blocks = [[]]
    for line in (text or "").splitlines():
        if line.strip():
            blocks[-1].append(line)
        elif blocks[-1]:
            blocks.append([])
    props = {}
    for line in blocks[block] if block < len(blocks) else []:
        k, _, v = line.partition("=")
        props[k] = v
    return props


def parse_db(text):
    """name -> fields of a passwd or group file."""
    return {f[0]: f for f in (line.split(":") for line in (text or "").splitlines()) if len(f) >= 3}


def parse_ndjson(text):
    """The JSON objects of a result file's lines; a line that is not JSON is skipped, never fatal."""
    return telemetry.parse_ndjson(text, strict=False)




def pump_commands(bus_text):
    """(t_s, flow_ul_s, byte4, crc_ok) of every PumpCommand in a candump -L log."""
    return [(t, int.from_bytes(d[0:4], "little"), d[4], crc_ok("pump_command", d))
            for t, can_id, d in parse_candump(bus_text) if can_id == PUMP_COMMAND_ID and d and len(d) == 8]


def plant_rows(csv_text):
    rows = []
    lines = (csv_text or "").splitlines()
    if not lines:
        return rows
    head = lines[0].split(",")
    for line in lines[1:]:
        f = line.split(",")
        if len(f) != len(head):
            continue
        r = dict(zip(head, f))
        try:
            rows.append({"t": float(r["t"]), "x": float(r["x"]), "cmd_flow": float(r["pump_cmd_flow"]),
                         "cmd_valid": r["cmd_valid"] == "1", "pump_on": r["pump_on"] == "1",
                         "q": float(r["q_delivered"])})
        except (KeyError, ValueError):
            pass
    return rows


def parse_journal_json(text):
    """The entries of `journalctl -o json` (one object per line)."""
    return [e for e in parse_ndjson(text) if isinstance(e, dict)]


def telemetry_transitions(lines):
    """(from, to, cycle) for every state change between consecutive telemetry lines."""
    out = []
    for a, b in zip(lines, lines[1:]):
        if a.get("state") != b.get("state"):
            out.append((a.get("state"), b.get("state"), b.get("cycle")))
    return out


# Info-level lines of tankd that must never show up under -p warning.
INFO_LINES = ("ready: the RT loop runs", "telemetry on /run/tankd/telemetry.sock", "reload applied:",
              "driver socketcan active", "SIGTERM: stopping")


def operating_checks(c, step_ok, steps, cfg_setpoint):
    """The operating checks, kept in one block: the journal's priorities and TANKD_* fields on a fault run, and a
    reload that reports (and fails on an invalid file)."""
    fault_pid = (c.need("pid-fault.txt") or "").strip()
    tel = parse_ndjson(c.need("telemetry-fault.ndjson"))
    c.check(step_ok("record_fault_until_interrupted")[0] and len(tel) >= 100,
            "tankctl record without --duration runs until SIGINT and exits 0",
            f"rc {steps.get('record_fault_until_interrupted')}, {len(tel)} lines; "
            f"{(c.text('record-fault.txt') or '').strip()!r}")
    seqs = [t.get("seq") for t in tel]
    gapless = all(isinstance(a, int) and b == a + 1 for a, b in zip(seqs, seqs[1:]))
    c.check(all(t.get("v") == 2 for t in tel) and len(tel) > 0, "every telemetry line carries \"v\": 2")

    warn = parse_journal_json(c.need("journal-warning.json"))
    ours = [e for e in warn if e.get("SYSLOG_IDENTIFIER") == "tankd"]
    prios = sorted({e.get("PRIORITY") for e in ours})
    info_seen = [e.get("MESSAGE") for e in ours if any(str(e.get("MESSAGE", "")).startswith(i) for i in INFO_LINES)]
    c.check(step_ok("journal_warning")[0] and len(ours) > 0 and all(p in ("0", "1", "2", "3", "4") for p in prios)
            and not info_seen,
            "journalctl -u tankd -p warning lists tankd's warnings and errors, and no info line",
            f"{len(ours)} tankd entries, priorities {prios}; info lines among them: {info_seen[:3]}")
    fault_warn = [e for e in ours if e.get("_PID") == fault_pid]
    overruns = [e for e in fault_warn if e.get("TANKD_EVENT") == "overrun" and e.get("PRIORITY") == "4"]
    timeouts = [e for e in fault_warn if e.get("TANKD_EVENT") == "safety_transition"
                and e.get("TANKD_STATE") == "sensor_timeout" and e.get("PRIORITY") == "4"]
    c.check(len(overruns) >= 1 and len(timeouts) >= 1,
            "-p warning holds the fault run's overrun and sensor-timeout warnings (PRIORITY=4, TANKD_EVENT set)",
            f"pid {fault_pid}: overruns {[e.get('MESSAGE') for e in overruns][:2]}, "
            f"sensor timeouts {[e.get('MESSAGE') for e in timeouts][:2]}")

    allj = parse_journal_json(c.need("journal-tankd.json"))
    mine = [e for e in allj if e.get("SYSLOG_IDENTIFIER") == "tankd"]
    ready = [e for e in mine if e.get("MESSAGE") == "ready: the RT loop runs"]
    cmds = [e for e in mine if e.get("TANKD_EVENT") == "command" and e.get("TANKD_COMMAND") == "stall_loop"
            and e.get("TANKD_RESULT") == "accepted"]
    c.check(len(ready) >= 3 and all(e.get("PRIORITY") == "6" for e in ready)
            and cmds and all(e.get("TANKD_PEER_UID") == "0" and e.get("TANKD_PEER_PID") for e in cmds),
            "tankd's entries are native: info at PRIORITY=6, commands with the peer's uid and pid",
            f"{len(mine)} entries; 'ready' priorities {[e.get('PRIORITY') for e in ready]}; "
            f"stall_loop commands: {[(e.get('TANKD_PEER_UID'), e.get('TANKD_PEER_PID')) for e in cmds]}")

    trans = parse_journal_json(c.need("journal-transitions.json"))
    cycles = [t.get("cycle") for t in tel if isinstance(t.get("cycle"), int)]
    lo, hi = (min(cycles), max(cycles)) if cycles else (0, -1)
    journal_tr = [(e.get("TANKD_FROM"), e.get("TANKD_STATE"), int(e.get("TANKD_CYCLE", "-1")))
                  for e in trans if e.get("_PID") == fault_pid and lo < int(e.get("TANKD_CYCLE", "-1")) <= hi]
    tel_tr = telemetry_transitions(tel)
    c.check(step_ok("journal_transitions")[0] and gapless and tel_tr and journal_tr == tel_tr
            and ("running", "sensor_timeout") in [(a, b) for a, b, _ in tel_tr],
            "journalctl -u tankd TANKD_EVENT=safety_transition lists exactly the transitions the telemetry showed",
            f"telemetry (cycles {lo}-{hi}, {'no' if gapless else 'with'} seq gaps): {tel_tr}; journal: {journal_tr}")

    # Reload that reports.
    rinv = c.need("reload-invalid.txt") or ""
    ok_inv = step_ok("reload_invalid", want_zero=False)[0]
    rc_inv = steps.get("reload_invalid")
    tai = parse_ndjson(c.need("telemetry-after-invalid.ndjson"))
    xr = {t.get("setpoint_m") for t in tai}
    rejected = [e for e in mine if str(e.get("MESSAGE", "")).startswith("reload rejected: control.setpoint_m")
                and e.get("PRIORITY") == "3" and e.get("TANKD_EVENT") == "reload"]
    show_inv = parse_show(c.text("show-reload-invalid.txt"))
    c.check(ok_inv and len(tai) >= 20 and xr == {cfg_setpoint} and rejected
            and show_inv.get("ActiveState") == "active" and show_inv.get("MainPID") == fault_pid,
            "systemctl reload of an invalid file fails, the problem is in the journal, the old configuration runs on",
            f"rc {rc_inv} ({rinv.strip()[:120]!r}); xref after {sorted(x for x in xr if x is not None)}; "
            f"journal: {[e.get('MESSAGE') for e in rejected][:1]}; {show_inv.get('ActiveState')}, "
            f"MainPID {show_inv.get('MainPID')}")
    tr = c.need("tankctl-reload.txt") or ""
    c.check(step_ok("tankctl_reload")[0] and "/etc/tankd/tankd.json" in tr,
            "tankctl reload of the restored file succeeds and says what changed", tr.strip().replace("\n", " | "))
    ws = parse_ndjson(c.text("watch-stop.ndjson"))
    c.check(step_ok("watch_exit_at_stop")[0] and ws and ws[-1].get("state") == "stopped",
            "tankctl watch --json ends with exit 0 when tankd stops (its last line says stopped)",
            f"rc {steps.get('watch_exit_at_stop')}, {len(ws)} lines, last state "
            f"{ws[-1].get('state') if ws else None}; {(c.text('watch-stop.err') or '').strip()!r}")
    summary = c.need("status-initial.txt") or ""
    c.check(step_ok("status_summary")[0] and re.search(r"^state +running$", summary, re.M)
            and re.search(r"^level +[0-9.]+ mm +setpoint 400\.0 mm$", summary, re.M)
            and re.search(r"^flow +[0-9.]+ L/min$", summary, re.M),
            "tankctl status prints the human summary (state, level and setpoint in mm, flow in L/min)",
            summary.strip().replace("\n", " | ")[:200])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("--config", default=os.path.join(HERE, "tankd-test.json"))
    a = ap.parse_args()
    c = Checks(a.results)
    with open(a.config, encoding="utf-8") as f:
        cfg = json.load(f)
    rt_priority = cfg["loop"]["rt_priority"]
    setpoint0 = cfg["control"]["setpoint_m"]
    setpoint1 = 0.45  # what checker.sh writes before `systemctl reload`
    pump_timeout_s = cfg["plant"]["pump_timeout_ms"] / 1000.0
    sensor_period_s = 1.0 / cfg.get("plant", {}).get("sensor_rate_hz", 100.0)

    steps = {}
    for line in (c.need("steps.txt") or "").splitlines():
        name, _, rc = line.partition(" ")
        steps[name] = int(rc) if rc.strip().lstrip("-").isdigit() else None

    def step_ok(name, want_zero=True):
        rc = steps.get(name)
        return rc is not None and ((rc == 0) == want_zero), f"checker step {name}: rc {rc}"

    journal = c.need("journal-tankd.txt") or ""

    # --- boot: networkd made vcan0, the units started -----------------------
    shown = c.need("show-initial.txt")
    s0, plant0, networkd = parse_show(shown, 0), parse_show(shown, 1), parse_show(shown, 2)
    vcan = (c.need("vcan0.txt") or "").split()
    vcan_ok = len(vcan) == 6 and vcan[1] == "280" and int(vcan[3], 16) & 0x1 == 1  # ARPHRD_CAN, IFF_UP
    c.check(vcan_ok and networkd.get("ActiveState") == "active", "systemd-networkd created vcan0 and set it up",
            f"/sys/class/net/vcan0: {' '.join(vcan) or 'missing'}; networkd {networkd.get('ActiveState')}")
    c.check(plant0.get("ActiveState") == "active", "tank-plant.service active at the checker's start",
            f"ActiveState={plant0.get('ActiveState')} Result={plant0.get('Result')}")

    # --- initial state -------------------------------------------------------
    c.check(s0.get("Id") == "tankd.service" and s0.get("ActiveState") == "active" and s0.get("SubState") == "running",
            "tankd.service active (running)", f"ActiveState={s0.get('ActiveState')} SubState={s0.get('SubState')}")
    # Type=notify: systemd makes the unit active only when READY=1 has come.
    started = re.search(r"systemd\[1\]: Started tankd\.service", journal)
    c.check(s0.get("Type") == "notify" and s0.get("ActiveState") == "active" and started is not None,
            "tankd reached READY (Type=notify unit active, 'Started' in the journal)",
            f"Type={s0.get('Type')}, Started line {'found' if started else 'missing'}")
    c.check(s0.get("NRestarts") == "0", "no restart before the tests", f"NRestarts={s0.get('NRestarts')}")
    c.check(s0.get("WatchdogUSec") not in (None, "", "0", "infinity"), "the unit has a watchdog",
            f"WatchdogUSec={s0.get('WatchdogUSec')}")
    passwd = parse_db(c.need("passwd.txt"))
    groups = parse_db(c.need("group.txt"))

    tasks = []
    for line in (c.need("tasks-initial.txt") or "").splitlines():
        tid = line.split(" ", 1)[0]
        rest = line[line.rfind(")") + 2:].split()
        # fields after comm: state is field 3, rt_priority 40, policy 41
        if len(rest) >= 39:
            comm = line[line.find("(") + 1:line.rfind(")")]
            tasks.append((tid, comm, int(rest[37]), int(rest[38])))
    fifo = [t for t in tasks if t[3] == SCHED_FIFO]
    c.check(len(fifo) >= 1 and all(t[2] == rt_priority for t in fifo),
            f"a tankd thread runs SCHED_FIFO at loop.rt_priority {rt_priority}",
            ", ".join(f"tid {t[0]} ({t[1]}) policy {t[3]} prio {t[2]}" for t in tasks) or "no tasks read")
    status = c.need("proc-status-initial.txt") or ""
    vm = {k: int(v) for k, v in re.findall(r"^(Vm\w+):\s+(\d+) kB", status, re.M)}
    c.check(vm.get("VmLck", 0) > 0 and vm.get("VmLck", 0) >= 0.9 * vm.get("VmRSS", 1),
            "tankd's memory is locked (VmLck >= 90 % of VmRSS)",
            f"VmLck {vm.get('VmLck')} kB, VmRSS {vm.get('VmRSS')} kB, VmSize {vm.get('VmSize')} kB")
    uid = re.search(r"^Uid:\s+(\d+)", status, re.M)
    want_uid = passwd.get("tankd", [None] * 3)[2]
    c.check(uid is not None and want_uid is not None and uid.group(1) == want_uid and want_uid != "0",
            "tankd runs as the tankd user (sysusers.d created it)",
            f"Uid {uid.group(1) if uid else '?'}; tankd in /etc/passwd: {want_uid}")
    st0 = c.need("status-initial.json") or ""
    try:
        stj = json.loads(st0)
    except json.JSONDecodeError:
        stj = {}
    stj = stj if isinstance(stj, dict) else {}  # tankctl status --json: the status object itself
    c.check(step_ok("status_root")[0] and stj.get("rt") is True and stj.get("driver") == "socketcan",
            "tankctl status --json (root): rt true, driver socketcan",
            f"rt {stj.get('rt')}, driver {stj.get('driver')}, rt_detail {stj.get('rt_detail')}")

    tel = parse_ndjson(c.need("telemetry-initial.ndjson"))
    errs = [abs(t["level_m"] - t["setpoint_m"]) for t in tel
            if isinstance(t.get("level_m"), (int, float)) and isinstance(t.get("setpoint_m"), (int, float))]
    flows = [t["flow_m3_s"] for t in tel if isinstance(t.get("flow_m3_s"), (int, float))]
    c.check(len(errs) >= 20 and max(errs) <= 0.005 and all(abs(t["setpoint_m"] - setpoint0) < 1e-9 for t in tel)
            and sum(flows) / max(len(flows), 1) > 0,
            f"tankd holds the plant at {setpoint0} m (telemetry via /run/tankd: |x - xref| <= 5 mm, mean pump flow > 0)",
            f"{len(tel)} lines, max |x - xref| {max(errs, default=float('nan')) * 1e3:.2f} mm, "
            f"flow {min(flows, default=float('nan')):.3g}..{max(flows, default=float('nan')):.3g} m3/s")

    # --- access ----------------------------------------------------------------
    members = groups.get("tankd", ["", "", "", ""])[3].split(",") if len(groups.get("tankd", [])) > 3 else []
    ctl_nobody = c.need("nobody-control.txt") or ""
    ok, d = step_ok("nobody_control", want_zero=False)
    c.check(ok and "nobody" not in members and re.search(r"refused|denied|not authorized", ctl_nobody, re.I) is not None,
            "a user outside group tankd (nobody) is refused on the control socket",
            f"{d}; members of tankd: {members}; {ctl_nobody.strip()[:160]}")
    ok, d = step_ok("tankd_group_control")
    c.check(ok and "tankop" in members and '"state"' in (c.text("tankd-group-control.txt") or ""),
            "a member of group tankd (tankop, from a sysusers.d drop-in) may send commands",
            f"{d}; members of tankd: {members}")
    teln = parse_ndjson(c.text("telemetry-nobody.ndjson"))
    ok, d = step_ok("nobody_telemetry")
    c.check(ok and len(teln) >= 10, "a user outside group tankd can read telemetry", f"{d}; {len(teln)} lines")

    # --- watchdog --------------------------------------------------------------
    stall = c.need("stall-response.json") or ""
    c.check(step_ok("stall_request")[0] and '"ok":true' in stall.replace(" ", ""),
            "stall_loop accepted (loop.test_hooks)", stall.strip()[:160])
    sw = parse_show(c.need("show-watchdog.txt"))
    pid0 = (c.text("pid-initial.txt") or "").strip()
    pid1 = (c.text("pid-watchdog.txt") or "").strip()
    wd_timeout = re.search(r"tankd\.service: Watchdog timeout", journal)
    wd_result = re.search(r"tankd\.service: Failed with result 'watchdog'", journal)
    c.check(step_ok("watchdog_restart")[0] and sw.get("NRestarts") == "1" and sw.get("ActiveState") == "active"
            and pid1 not in ("", "0", pid0) and wd_timeout is not None and wd_result is not None,
            "stalled RT loop: systemd's watchdog killed tankd and restarted it (NRestarts=1, Result=watchdog)",
            f"NRestarts={sw.get('NRestarts')} ActiveState={sw.get('ActiveState')} pid {pid0} -> {pid1}; "
            f"journal: 'Watchdog timeout' {'found' if wd_timeout else 'missing'}, "
            f"\"Failed with result 'watchdog'\" {'found' if wd_result else 'missing'}")

    cmds = pump_commands(c.need("bus.log"))
    plant = plant_rows(c.need("plant.csv"))
    pj = c.need("journal-all.txt") or ""
    start_rt = None
    for line in pj.splitlines():
        m = re.search(r'tank-plant\[\d+\]: \{.*"start_realtime_s":\s*([0-9.eE+]+)', line)
        if m:
            start_rt = float(m.group(1))
    c.check(start_rt is not None and len(plant) > 0 and len(cmds) > 0,
            "the plant's CSV, its summary and the bus log are there",
            f"{len(plant)} CSV rows, start_realtime_s {start_rt}, {len(cmds)} PumpCommand frames")
    gaps = [(a[0], b[0]) for a, b in zip(cmds, cmds[1:]) if b[0] - a[0] > 1.0]
    # The bound of the fault matrix (hil/tests/fault_matrix_check.py): the pump timeout, plus one
    # 10 ms frame period (the plant notices at its next step), one CSV row (10 ms), 20 ms of jitter.
    bound = pump_timeout_s + sensor_period_s + sensor_period_s + 0.020
    if start_rt is not None and gaps and plant:
        g0, g1 = gaps[0]
        # Rows up to 0.1 s before the next frame: a row's plant time can trail real time by a few
        # ms when the plant catches up after a late wake-up.
        during = [(r["t"] + start_rt, r) for r in plant if g0 < r["t"] + start_rt < g1 - 0.1]
        off = next((t for t, r in during if not r["pump_on"]), None)
        after = [r for t, r in during if off is not None and t > off]
        late = [r for r in after if r["pump_on"]]
        delay = None if off is None else off - g0
        # A row's q_delivered is the flow of the step before it: zero from the row after the pump stopped.
        c.check(off is not None and delay <= bound and not late and all(r["q"] == 0.0 for r in after),
                f"during the stall the plant saw flow 0 within its pump timeout ({pump_timeout_s * 1e3:.0f} ms; "
                f"bound {bound * 1e3:.0f} ms)",
                f"bus silent {g1 - g0:.2f} s; pump off {'never' if delay is None else f'{delay * 1e3:.0f} ms'} "
                f"after the last PumpCommand; pump on again or flow > 0 before the next: "
                f"{len(late)} / {sum(1 for r in after if r['q'] != 0.0)} rows")
    else:
        c.check(False, "during the stall the plant saw flow 0 within its pump timeout",
                f"no gap > 1 s in the PumpCommand frames ({len(gaps)} gaps) or no plant data")

    # --- sigkill -----------------------------------------------------------------
    sk = parse_show(c.need("show-sigkill.txt"))
    pid2 = (c.text("pid-sigkill.txt") or "").strip()
    killed = re.search(r"tankd\.service: Main process exited, code=killed, status=9/KILL", journal)
    c.check(step_ok("sigkill_restart")[0] and sk.get("NRestarts") == "2" and sk.get("ActiveState") == "active"
            and pid2 not in ("", "0", pid1) and killed is not None,
            "SIGKILL: restarted by Restart=on-failure (NRestarts=2)",
            f"NRestarts={sk.get('NRestarts')} ActiveState={sk.get('ActiveState')} pid {pid1} -> {pid2}; "
            f"'code=killed, status=9/KILL' {'found' if killed else 'missing'}")

    # --- reload ------------------------------------------------------------------
    telr = parse_ndjson(c.need("telemetry-reload.ndjson"))
    xr = [t.get("setpoint_m") for t in telr]
    applied = re.search(r"tankd\[\d+\]: .*reload applied: setpoint 0\.45 m", journal)
    c.check(step_ok("reload")[0] and len(xr) >= 20 and all(isinstance(v, (int, float)) and abs(v - setpoint1) < 1e-9 for v in xr)
            and applied is not None,
            f"systemctl reload applied the new setpoint {setpoint1} m",
            f"{len(xr)} telemetry lines, xref {sorted(set(xr))[:4]}; 'reload applied' {'found' if applied else 'missing'}")

    # --- stop ----------------------------------------------------------------------
    ss = parse_show(c.need("show-stop.txt"))
    c.check(step_ok("stop")[0] and ss.get("ActiveState") == "inactive" and ss.get("Result") == "success",
            "systemctl stop: tankd inactive, Result=success",
            f"ActiveState={ss.get('ActiveState')} Result={ss.get('Result')} ExecMainStatus={ss.get('ExecMainStatus')}")
    if cmds:
        t_last, flow_last, b4, crc_ok = cmds[-1]
        running_before = any(f > 0 and (b & 1) for _, f, b, _ in cmds[-200:-1])
        c.check(flow_last == 0 and crc_ok and running_before,
                "systemctl stop leaves flow 0 as the last PumpCommand on the bus",
                f"last frame flow {flow_last} uL/s, byte4 0x{b4:02x}, CRC {'ok' if crc_ok else 'bad'}; "
                f"pump commanded on before: {running_before}")
    else:
        c.check(False, "systemctl stop leaves flow 0 as the last PumpCommand on the bus", "no PumpCommand frames")
    if plant:
        last = plant[-1]
        c.check(last["cmd_flow"] == 0.0 and not last["pump_on"], "the plant's last record: commanded flow 0, pump off",
                f"t {last['t']:.2f} s cmd_flow {last['cmd_flow']} pump_on {last['pump_on']}")

    operating_checks(c, step_ok, steps, cfg_setpoint=setpoint1)

    # --- journal -------------------------------------------------------------------
    daemon_lines = re.findall(r"^.*tankd\[\d+\]: .*$", journal, re.M)
    sockets = [ln for ln in daemon_lines if "telemetry on /run/tankd/telemetry.sock" in ln]
    c.check(step_ok("journal_tankd")[0] and len(sockets) >= 3,
            "journalctl -u tankd holds the daemon's log lines (one start line per instance: 3)",
            f"{len(daemon_lines)} tankd lines, {len(sockets)} 'telemetry on' lines")

    # --- tank-monitor: begin ------------------------------------------------------
    def exposition(text):
        return parse_exposition(text, strict=False)
    sm = parse_show(c.need("show-monitor.txt"))
    c.check(sm.get("ActiveState") == "active" and sm.get("SubState") == "running" and sm.get("User") == "tank-monitor",
            "tank-monitor.service active beside tankd, as user tank-monitor",
            f"ActiveState={sm.get('ActiveState')} SubState={sm.get('SubState')} User={sm.get('User')}")
    m0 = exposition(c.need("monitor-metrics.txt"))
    level = m0.get("tank_level_meters")
    running = m0.get('tank_safety_state{state="running"}')
    c.check(step_ok("monitor_scrape")[0] and m0.get("tank_up") == 1 and running == 1
            and level is not None and abs(level - setpoint0) < 0.005,
            "a scrape of tank-monitor's /metrics: tank_up 1, running, the level at the setpoint",
            f"tank_up {m0.get('tank_up')}, running {running}, "
            f"level {level}, {len(m0)} samples")
    ctl_mon = c.text("monitor-control.txt") or ""
    c.check(steps.get("monitor_control") not in (None, 0) and re.search(r"denied|refused|not authorized", ctl_mon, re.I)
            is not None, "tank-monitor's user cannot use the control socket", ctl_mon.strip()[:160])
    m1 = exposition(c.need("monitor-metrics-end.txt"))
    c.check(step_ok("monitor_scrape_end")[0] and m1.get("tank_up") == 1
            and m1.get("tank_telemetry_connects_total", 0) >= 3,
            "tank-monitor reconnected by itself after tankd's watchdog kill and SIGKILL",
            f"tank_up {m1.get('tank_up')}, connects {m1.get('tank_telemetry_connects_total')}, "
            f"lines {m1.get('tank_telemetry_lines_total')}")
    jm = c.text("journal-monitor.txt") or ""
    c.check("serving http://127.0.0.1:9478/" in jm, "journalctl -u tank-monitor holds its 'serving' line",
            f"{len(jm.splitlines())} lines")
    # --- tank-monitor: end --------------------------------------------------------

    analyze = (c.text("analyze.txt") or "").strip().splitlines()
    print(f"boot: {analyze[0] if analyze else 'systemd-analyze gave nothing'}")
    print(f"{c.passed} checks passed, {len(c.failed)} failed")
    return 1 if c.failed else 0


if __name__ == "__main__":
    sys.exit(main())
