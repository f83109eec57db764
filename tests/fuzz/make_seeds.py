#!/usr/bin/python3
"""Writes the seed corpora of the fuzz targets into tests/fuzz/corpus/<target>/.

The seeds are committed; this script says how they were made (rerun it after
changing a format). Config and scenario seeds are the shipped files plus
variants that each break one rule, so that fuzzing starts past JSON syntax,
inside validation. Usage: tests/fuzz/make_seeds.py
"""
import json
import pathlib
import struct
import sys

# The E2E CRC of the CAN protocol, as the HIL tests compute it.
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "support"))
from tankpy.can import e2e_crc  # noqa: E402

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent
CORPUS = HERE / "corpus"


def write(target, name, data):
    d = CORPUS / target
    d.mkdir(parents=True, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    (d / name).write_bytes(data)


def config_seeds():
    base = json.loads((ROOT / "config/tankd.json").read_text())
    write("config", "tankd.json", (ROOT / "config/tankd.json").read_text())
    write("config", "tankd-demo.json", (ROOT / "config/tankd-demo.json").read_text())
    full = {
        "$schema": "x",
        "model": base["model"],
        "control": dict(base["control"], mode_blend_s=1.0, socket="/run/tankd/control.sock",
                        setpoint_min_m=0.05, setpoint_max_m=0.55, allowed_uids=[0, 1000], allowed_gids=[100]),
        "sim": dict(base["sim"], scenario="scenarios/demo-live.json"),
        "loop": {"period_ms": 1, "rt_priority": 80, "cpu": 1, "lock_memory": True, "test_hooks": True},
        "safety": {"level_high_high_m": 0.6, "sensor_timeout_ms": 100, "recovery_samples": 10},
        "driver": {"type": "socketcan", "socketcan": {"interface": "vcan0", "level_sensor_id": 272,
                                                      "pump_command_id": 528, "pump_status_id": 529,
                                                      "rcvbuf_bytes": 262144, "sndbuf_bytes": 65536,
                                                      "reattach_interval_ms": 500}},
        "telemetry": {"socket": "/run/tankd/telemetry.sock", "rate_hz": 100, "max_clients": 64,
                      "client_buffer_bytes": 262144},
        "plant": {"sensor_rate_hz": 100, "pump_timeout_ms": 250},
    }
    write("config", "full.json", json.dumps(full, indent=1))
    write("config", "empty-object.json", "{}")
    variants = {
        "negative-area": ("model", "tank_area_m2", -1),
        "huge-number": ("model", "gravity_m_s2", "HUGE"),
        "string-for-number": ("control", "gain_k", "0.2"),
        "typo-key": ("sim", "step", 0.001),
        "setpoint-outside-limits": ("control", "setpoint_m", 0.6),
        "coeffs-wrong-length": ("model", "inlet_gain_coeffs", [1, 2]),
        "coeffs-nonpositive": ("model", "inlet_gain_coeffs", [-2, 0, 0]),
        "telemetry-faster-than-loop": ("telemetry", "rate_hz", 1000),
        "priority-out-of-range": ("loop", "rt_priority", 100),
        "cpu-float": ("loop", "cpu", 1.5),
        "uid-negative": ("control", "allowed_uids", [-1]),
        "mode-unknown": ("control", "mode", "adaptive"),
    }
    for name, (section, key, value) in variants.items():
        doc = json.loads(json.dumps(full))
        doc[section][key] = value
        text = json.dumps(doc, indent=1)
        if value == "HUGE":
            text = text.replace('"HUGE"', "1e400")
        write("config", name + ".json", text)
    doc = json.loads(json.dumps(full))
    doc["driver"]["socketcan"]["pump_status_id"] = 272
    doc["driver"]["socketcan"]["interface"] = "an-interface-name-too-long"
    write("config", "can-ids-equal.json", json.dumps(doc))
    write("config", "duplicate-key.json", '{"model": {"delay_s": 1, "delay_s": 2}}')
    write("config", "not-an-object.json", "[1, 2, 3]")
    write("config", "syntax-error.json", '{"model": {"delay_s": }')
    write("config", "unknown-section.json", '{"modle": {}}')
    # Edit lists (fuzz_config.cpp, apply_edit): a NUL byte, then 10-byte
    # records [key index][kind][8 value bytes] applied to a complete config.
    write("config", "edits-none", b"\0")
    for kind in range(9):
        records = b"".join(bytes([key, kind, (key * 7) % 29, key % 5]) + struct.pack("<d", key * 0.37 + 0.01)[:6]
                           for key in range(kind, 64, 9))
        write("config", "edits-kind-%d" % kind, b"\0" + records)


def scenario_seeds():
    for p in sorted((ROOT / "config/scenarios").glob("*.json")):
        write("scenario", p.name, p.read_text())
    write("scenario", "fault-loe.json", '{"type": "loss_of_effectiveness", "alpha": 0.7, "start_s": 80, "end_s": 90}')
    write("scenario", "fault-additive.json", '{"type": "additive", "amplitude_m3_s": -2e-5, "period_s": 10}')
    write("scenario", "fault-no-type.json", '{"alpha": 0.7, "area_m2": 1, "name": "x"}')
    write("scenario", "fault-end-before-start.json", '{"type": "sensor_nan", "start_s": 5, "end_s": 4}')
    write("scenario", "overrides-bad.json",
          json.dumps({"duration_s": 10, "overrides": {"model": {"tank_area_m2": 0}, "sim": {"x": 1}},
                      "faults": [{"type": "leak", "area_m2": -1}]}))
    write("scenario", "too-many-faults.json",
          json.dumps({"duration_s": 10, "faults": [{"type": "sensor_silence"}] * 33}))
    write("scenario", "bus-fault-parameter.json",
          json.dumps({"duration_s": 10, "bus_faults": [{"type": "drop", "flow_m3_s": 1e-3}, {"type": "jam"}]}))
    write("scenario", "no-duration.json", '{"name": "x", "faults": {}}')


def command_seed(name, requests, flags=0x03, busy=0x00, sizes=()):
    header = bytes([flags, busy, len(sizes)]) + bytes(s - 1 for s in sizes)
    write("command", name, header + requests)


def command_seeds():
    all_cmds = "\n".join([
        '{"cmd":"status"}',
        '{"cmd":"set_setpoint","value":0.35}',
        '{"cmd":"set_setpoint","value":9}',
        '{"cmd":"set_mode","value":"ftc"}',
        '{"cmd":"set_mode","value":"nominal"}',
        '{"cmd":"inject_fault","fault":{"type":"leak","area_m2":1e-5,"start_s":0,"end_s":10}}',
        '{"cmd":"inject_fault","fault":{"type":"loss_of_effectiveness","alpha":0.5}}',
        '{"cmd":"inject_fault","fault":{"type":"additive","amplitude_m3_s":1e-5,"period_s":2}}',
        '{"cmd":"clear_faults"}',
        '{"cmd":"stall_loop","seconds":0.5}',
        '{"cmd":"bogus"}',
        '{"cmd":"set_setpoint","value":0.3,"extra":1}',
    ]).encode() + b"\n"
    command_seed("all-commands-one-read", all_cmds)
    command_seed("all-commands-small-reads", all_cmds, sizes=(1, 3, 17, 64))
    command_seed("all-commands-busy", all_cmds, busy=0x55, sizes=(7,))
    command_seed("no-sim-no-hooks-status-throws", all_cmds, flags=0x04, sizes=(5, 250))
    command_seed("slow-reader", b'{"cmd":"status"}\n' * 40, flags=0x03 | (1 << 3), sizes=(100,))
    command_seed("blank-lines-and-cr", b'\n\n  \t\r\n{"cmd":"status"}\r\n\n', sizes=(2,))
    command_seed("garbage", b'not json\n[1,2]\n"str"\n{"cmd":5}\n{}\n{"cmd":"set_mode","value":"ftc"', sizes=(9,))
    command_seed("invalid-utf8", b'{"cmd":"\xff\xfe"}\n{"cmd":"set_mode","value":"\xc3"}\n')
    command_seed("line-4096", b'{"cmd":"status","x":"' + b"a" * 4074 + b'"}\n{"cmd":"status"}\n', sizes=(200, 13))
    command_seed("line-too-long", b"{" + b" " * 5000 + b'}\n{"cmd":"status"}\n', sizes=(255,))
    command_seed("final-line-without-newline", b'{"cmd":"clear_faults"}\n{"cmd":"status"}', sizes=(4,))
    command_seed("many-errors-backpressure", b"{}\n" * 2000, flags=0x03 | (2 << 3), sizes=(256,))


def can_record(op, can_id, length, data, dt=0, shift=0):
    data = bytes(data) + bytes(8 - len(data))
    return bytes([op | (shift << 4)]) + struct.pack("<I", can_id) + bytes([length]) + data + bytes([dt])




def level_frame(level_um, counter, valid=1):
    d = list(struct.pack("<I", level_um)) + [valid, 0, counter & 0x0F]
    return d + [e2e_crc("level_sensor", d)]


def can_seeds():
    ms = 1_000_000
    # dt byte << (2 * shift) ns: shift 10 -> dt * 1048576 ns (about 1 ms per unit).
    seq = b"".join(can_record(0, 0x110, 8, level_frame(400000 + i, i), dt=10, shift=10) for i in range(20))
    write("can", "level-in-sequence", seq)
    write("can", "level-repeat-skip",
          b"".join(can_record(0, 0x110, 8, level_frame(1, c), dt=10, shift=10) for c in (0, 1, 1, 3, 9, 10, 10)))
    write("can", "level-timeout-resync",
          can_record(0, 0x110, 8, level_frame(5, 0), dt=1, shift=10) +
          can_record(2, 0, 0, [], dt=200, shift=10) +
          can_record(0, 0x110, 8, level_frame(5, 7), dt=1, shift=10) +
          can_record(0, 0x110, 8, level_frame(5, 7), dt=1, shift=10) +
          can_record(3, 0, 0, [], dt=1, shift=10) +
          can_record(0, 0x110, 8, level_frame(5, 7), dt=1, shift=10))
    bad = level_frame(7, 1)
    bad[7] ^= 1
    write("can", "level-corrupt",
          can_record(0, 0x110, 8, bad) + can_record(0, 0x110, 7, level_frame(7, 2)) +
          can_record(0x08, 0x110, 8, [0, 0, 0, 0, 2, 1, 0x13, 0]) +
          can_record(0, 0x110 | 0x80000000, 8, level_frame(7, 3)) +
          can_record(0, 0x110 | 0x40000000, 8, level_frame(7, 4)) +
          can_record(0x04, 0x110, 8, level_frame(7, 5)) +
          can_record(0, 0x120, 8, level_frame(7, 6)) +
          can_record(0, 0x110, 15, level_frame(7, 7)))
    write("can", "error-frames",
          can_record(0, 0x20000000 | 0x040, 8, []) +
          can_record(0, 0x20000000 | 0x004 | 0x200, 8, [0, 0x30, 0, 0, 0, 0, 130, 140]) +
          can_record(0, 0x20000000 | 0x100, 8, []) +
          can_record(0, 0x20000000 | 0x008, 8, [0, 0, 0x10, 0x03]))
    status = [0x10, 0x27, 0, 0, 0x02, 0, 1]
    write("can", "pump-status-and-command",
          can_record(0, 0x211, 8, status + [e2e_crc("pump_status", status)], dt=5, shift=10) +
          can_record(0x09, 0x210, 8, [0xE8, 0x03, 0, 0, 0x03, 0, 0], dt=5, shift=10) +
          can_record(0x09, 0x210, 8, [0xE8, 0x03, 0, 0, 0x07, 0, 1], dt=5, shift=10) +
          can_record(0x09, 0x210, 8, [0xE8, 0x03, 0, 0, 0x09, 0, 2], dt=5, shift=10) +
          can_record(2, 0, 0, [], dt=255, shift=12))
    nan = struct.pack("<d", float("nan"))
    write("can", "physical-values",
          can_record(2, 0xFFFFFFFF, 0xFF, nan) + can_record(2, 0, 0, struct.pack("<d", -1.0)) +
          can_record(2, 0, 0, struct.pack("<d", 4295.0)) + can_record(2, 0, 0, struct.pack("<d", 0.4000005)))


if __name__ == "__main__":
    config_seeds()
    scenario_seeds()
    command_seeds()
    can_seeds()
