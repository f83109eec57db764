#!/usr/bin/python3
"""Sends valid frames of one message type, on any CAN ID, at a fixed rate: a stand-in level sensor (the driver
smoke and syscall tests), a second commander or a masquerading node (the fault matrix). The frames come from tankpy.can (the E2E CRC with the data ID of the type named, from
the generated tank_names.py), with a rolling counter.

    frame_sender.py IFACE TYPE CAN_ID VALUE SECONDS [RATE_HZ]

TYPE level_sensor: VALUE is the level in m (flagged valid); pump_command: VALUE is the flow in uL/s (enabled).
CAN_ID in hex (e.g. 210). Prints how many frames it sent.
"""
import os
import socket
import struct
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "support"))
from tankpy.can import level_frame, pump_command_frame  # noqa: E402


def main():
    iface, kind, can_id, value, seconds = sys.argv[1], sys.argv[2], int(sys.argv[3], 16), float(sys.argv[4]), \
        float(sys.argv[5])
    rate = float(sys.argv[6]) if len(sys.argv) > 6 else 100.0
    make = {"level_sensor": lambda k: level_frame(value, k),
            "pump_command": lambda k: pump_command_frame(round(value), k)}[kind]
    s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    s.bind((iface,))
    period = 1.0 / rate
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < seconds:
        try:
            s.send(struct.pack("=IB3x8s", can_id, 8, make(k)))
        except OSError:  # ENOBUFS on a full queue: that frame is lost, as on a busy bus
            pass
        k += 1
        time.sleep(max(0.0, t0 + k * period - time.monotonic()))
    print(f"frame_sender: {kind} on 0x{can_id:03X}: sent {k} frames")


if __name__ == "__main__":
    main()
