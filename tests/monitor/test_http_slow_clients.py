#!/usr/bin/env python3
"""tank-monitor against clients that hold connections cheaply (loopback only;
every loop bounded in count and time):
  - one client address holds at most monitor.max_connections_per_ip
    connections: one more is closed at accept without an answer, while a
    client from another address (127.0.0.2) is served; a slot freed is
    usable again;
  - a client trickling its request headers a byte at a time, each byte well
    within monitor.idle_timeout_s, is closed at monitor.header_timeout_s
    (a total deadline), long before its headers would have been complete;
    a prompt request meanwhile is served.
Usage: test_http_slow_clients.py BUILD_DIR
"""
import socket
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from tankpy.monitor import Monitor  # noqa: E402
from tankpy.paths import write_config  # noqa: E402
from tankpy.runner import check, log, main, workdir  # noqa: E402
from tankpy.tankd import Tankd  # noqa: E402
from tankpy.wait import wait_until  # noqa: E402

BUILD = Path(sys.argv[1]).resolve()
PER_IP = 6
HEADER_TIMEOUT_S = 2
IDLE_TIMEOUT_S = 6
TRICKLE_INTERVAL_S = 0.5   # one byte per interval: the idle timeout never fires
TRICKLE_BYTES = 80         # 40 s of headers if nobody stopped it


def status_line(sock, timeout_s=5.0):
    """The first line the server sends, or '' when it closes without one."""
    sock.settimeout(timeout_s)
    buf = b""
    try:
        while b"\r\n" not in buf:
            chunk = sock.recv(4096)
            if not chunk:
                break
            buf += chunk
    except (ConnectionResetError, socket.timeout):
        pass
    return buf.split(b"\r\n", 1)[0].decode(errors="replace")


def get_metrics_from(source, port):
    s = socket.socket()
    s.bind((source, 0))
    s.connect(("127.0.0.1", port))
    s.sendall(b"GET /metrics HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
    line = status_line(s)
    s.close()
    return line


def test():
    wd = workdir("tank-mon-slow.")
    log(f"workdir {wd}")
    cfg = write_config(wd / "tankd.json", {
        "loop": {"lock_memory": False},
        "monitor": {"max_connections_per_ip": PER_IP, "header_timeout_s": HEADER_TIMEOUT_S,
                    "idle_timeout_s": IDLE_TIMEOUT_S, "window_s": 10, "events_hz": 10}})
    tankd = Tankd(BUILD / "daemon" / "tankd", cfg, wd / "run").start()
    mon = Monitor(BUILD / "daemon" / "tank-monitor", cfg, wd / "run", wd / "monitor.log").start()
    wait_until(lambda: mon.metrics().get("tank_up") == 1, 10, "tank_up 1")

    # 1. Per client address: PER_IP event streams from 127.0.0.1 (headers complete, kept open).
    streams = []
    for _ in range(PER_IP):
        s = socket.create_connection(("127.0.0.1", mon.port), timeout=5)
        s.sendall(b"GET /events HTTP/1.1\r\nHost: x\r\n\r\n")
        check(status_line(s) == "HTTP/1.1 200 OK", "an event stream within the per-address limit")
        streams.append(s)
    one_more = socket.create_connection(("127.0.0.1", mon.port), timeout=5)
    try:
        one_more.sendall(b"GET /metrics HTTP/1.1\r\nHost: x\r\n\r\n")
    except (BrokenPipeError, ConnectionResetError):
        pass
    line = status_line(one_more)
    check(line == "", f"connection {PER_IP + 1} from 127.0.0.1 was answered: {line!r}")
    one_more.close()
    line = get_metrics_from("127.0.0.2", mon.port)
    check(line == "HTTP/1.1 200 OK", f"/metrics from 127.0.0.2 while 127.0.0.1 is at its limit: {line!r}")
    log(f"127.0.0.1 holds {PER_IP} connections: one more closed at accept; 127.0.0.2 served")
    streams.pop().close()
    wait_until(lambda: get_metrics_from("127.0.0.1", mon.port) == "HTTP/1.1 200 OK", 10,
               "a freed slot of 127.0.0.1 usable again")
    for s in streams:
        s.close()

    # 2. Headers trickled a byte at a time: closed at the header deadline.
    slow = socket.create_connection(("127.0.0.1", mon.port), timeout=5)
    request = b"GET /metrics HTTP/1.1\r\nHost: x\r\nX-Slow: " + b"s" * TRICKLE_BYTES + b"\r\n\r\n"
    t0 = time.monotonic()
    sent = 0
    closed = False
    while sent < len(request):
        try:
            slow.sendall(request[sent:sent + 1])
        except (BrokenPipeError, ConnectionResetError):
            closed = True
            break
        sent += 1
        slow.settimeout(TRICKLE_INTERVAL_S)
        try:
            if slow.recv(4096) == b"":
                closed = True
                break
        except socket.timeout:
            pass
        except ConnectionResetError:
            closed = True
            break
        if sent == 5:
            # Meanwhile a prompt client is served.
            check(mon.get("/metrics")[0] == 200, "/metrics while a client trickles its headers")
    took = time.monotonic() - t0
    slow.close()
    check(closed, f"the trickling client sent all {len(request)} bytes in {took:.1f} s without being closed")
    check(sent < len(request), "closed only after its headers were complete")
    log(f"a client trickling one header byte per {TRICKLE_INTERVAL_S} s was closed after {took:.1f} s "
        f"({sent} of {len(request)} bytes; header timeout {HEADER_TIMEOUT_S} s, idle timeout {IDLE_TIMEOUT_S} s)")
    check(mon.get("/metrics")[0] == 200, "/metrics at the end")
    mon.stop()
    tankd.stop()


if __name__ == "__main__":
    main(test)
