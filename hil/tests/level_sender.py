#!/usr/bin/python3
"""Sends LevelSensor frames (0x110, the E2E CRC with its data ID, rolling counter) on a CAN
interface at a fixed rate: a stand-in sensor for driver tests.

    level_sender.py IFACE LEVEL_M SECONDS [RATE_HZ]
"""
import os
import socket
import struct
import sys
import time

# os.path, not pathlib: this starts in a loaded guest against a clock, and pathlib's imports cost time there.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "support"))
from tankpy.can import LEVEL_SENSOR_ID, crc8_j1850, level_frame  # noqa: E402


def main():
    iface, level, seconds = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    rate = float(sys.argv[4]) if len(sys.argv) > 4 else 100.0
    assert crc8_j1850(b"123456789") == 0x4B
    s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    s.bind((iface,))
    period = 1.0 / rate
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < seconds:
        s.send(struct.pack("=IB3x8s", LEVEL_SENSOR_ID, 8, level_frame(level, k)))
        k += 1
        time.sleep(max(0.0, t0 + k * period - time.monotonic()))
    print(f"level_sender: sent {k} frames")


if __name__ == "__main__":
    main()
