"""The rig's CAN frames as the tests see them: the E2E CRC (with each message's data ID), LevelSensor and
PumpCommand payloads, candump -L logs (docs/protocols.md, CAN frames). The default IDs and the data IDs come
from hil/scripts/tank_names.py (generated from can_protocol.hpp's kMessages), never from a copy here."""
import os
import struct
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "hil", "scripts"))
from tank_names import CAN_MESSAGES_INFO  # noqa: E402

# LEVEL_SENSOR_ID, PUMP_COMMAND_ID, PUMP_STATUS_ID: each message's default CAN ID (driver.socketcan.<name>_id),
# one per row of the generated table.
for _name, _m in CAN_MESSAGES_INFO.items():
    globals()[_name.upper() + "_ID"] = _m["default_id"]
DATA_IDS = {name: m["data_id"] for name, m in CAN_MESSAGES_INFO.items()}


def crc8_j1850(data):
    """CRC-8/SAE-J1850: poly 0x1D, init 0xFF, xorout 0xFF (check value 0x4B for b"123456789")."""
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def e2e_crc(message, body):
    """The CRC byte 7 of a `message` (a CAN_MESSAGES name, e.g. "level_sensor") frame must carry: CRC-8/SAE-J1850
    over the message's 16-bit data ID (low byte, high byte) and then bytes 0-6 (`body`)."""
    d = DATA_IDS[message]
    return crc8_j1850(bytes([d & 0xFF, d >> 8]) + bytes(body[:7]))


def crc_ok(message, payload):
    """True when the 8-byte `payload` carries the right CRC for `message`."""
    return len(payload) == 8 and e2e_crc(message, payload) == payload[7]


def level_frame(level_m, counter, valid=True):
    """A LevelSensor payload: level in um (u32 LE), status (bit 0 valid), reserved, counter, CRC."""
    body = struct.pack("<IBBB", round(level_m * 1e6), 1 if valid else 0, 0, counter & 0x0F)
    return body + bytes([e2e_crc("level_sensor", body)])


def pump_command_frame(flow_ul_s, counter, enable=True, mode=0, safe_state=False):
    """A PumpCommand payload: flow in uL/s (u32 LE), flags (bit 0 enable, bits 1-2 mode, bit 3 safe state),
    reserved, counter, CRC."""
    flags = (1 if enable else 0) | (mode & 0x03) << 1 | (0x08 if safe_state else 0)
    body = struct.pack("<IBBB", flow_ul_s, flags, 0, counter & 0x0F)
    return body + bytes([e2e_crc("pump_command", body)])


def parse_candump(text):
    """(time s, CAN id, data) of each frame of a `candump -L` log ("(1699999999.123456) vcan0 110#0011..."); data
    is None where it is not hex (a remote frame); lines that are no frame are skipped."""
    out = []
    for line in (text or "").splitlines():
        parts = line.split()
        if len(parts) < 3 or not parts[0].startswith("(") or "#" not in parts[2]:
            continue
        ident, _, data = parts[2].partition("#")
        try:
            t, can_id = float(parts[0].strip("()")), int(ident, 16)
        except ValueError:
            continue
        try:
            payload = bytes.fromhex(data)
        except ValueError:
            payload = None
        out.append((t, can_id, payload))
    return out


def read_candump(path):
    with open(path, encoding="utf-8", errors="replace") as f:
        return parse_candump(f.read())
