"""The rig's CAN frames as the tests see them: the E2E CRC, LevelSensor payloads, candump -L logs
(docs/protocols.md, CAN frames)."""
import struct

LEVEL_SENSOR_ID = 0x110  # driver.socketcan.level_sensor_id (default)
PUMP_COMMAND_ID = 0x210  # driver.socketcan.pump_command_id (default)


def crc8_j1850(data):
    """CRC-8/SAE-J1850: poly 0x1D, init 0xFF, xorout 0xFF (check value 0x4B for b"123456789")."""
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def level_frame(level_m, counter, valid=True):
    """A LevelSensor payload: level in um (u32 LE), status (bit 0 valid), reserved, counter, CRC."""
    body = struct.pack("<IBBB", round(level_m * 1e6), 1 if valid else 0, 0, counter & 0x0F)
    return body + bytes([crc8_j1850(body)])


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
