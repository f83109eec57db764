#!/usr/bin/env python3
"""tank-monitor under what a browser, a scraper or anything else on the network
can do to it (loopback only; every loop bounded in count and time):
  - malformed, oversized and non-GET requests get an error answer or a close;
  - 500 idle connections: the monitor keeps serving /metrics and /events while
    they are open, and closes them after monitor.idle_timeout_s;
  - GET /events clients beyond monitor.max_clients get 503;
  - an event client that never reads is closed, and the others keep streaming;
  - tank-monitor's RSS stays bounded throughout, and it never talks to tankd
    beyond its telemetry socket (tankd's control socket sees no client).
Usage: test_http_limits.py BUILD_DIR [--sanitized]
  --sanitized: the binaries run under ASan/TSan, whose runtime owns most of the RSS:
               the RSS is reported, not held to the bound (the output says so).
"""
import socket
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "support"))
from tankpy.monitor import EventReader, Monitor  # noqa: E402
from tankpy.paths import write_config  # noqa: E402
from tankpy.procfs import rss_kib  # noqa: E402
from tankpy.runner import check, log, main, workdir  # noqa: E402
from tankpy.tankd import Tankd  # noqa: E402
from tankpy.wait import wait_until  # noqa: E402

BUILD = Path(sys.argv[1]).resolve()
SANITIZED = "--sanitized" in sys.argv[2:]
IDLE_TIMEOUT_S = 3
MAX_CLIENTS = 8
RSS_BOUND_KIB = 48 * 1024


def raw(port, data, timeout_s=IDLE_TIMEOUT_S + 5):
    """Sends data, returns (status line or '', seconds until an answer or close)."""
    t0 = time.monotonic()
    with socket.create_connection(("127.0.0.1", port), timeout=timeout_s) as s:
        try:
            s.sendall(data)
        except (BrokenPipeError, ConnectionResetError):
            return "", time.monotonic() - t0
        buf = b""
        try:
            while b"\r\n" not in buf:
                chunk = s.recv(4096)
                if not chunk:
                    break
                buf += chunk
        except ConnectionResetError:
            pass
        return buf.split(b"\r\n", 1)[0].decode(errors="replace"), time.monotonic() - t0


def test():
    wd = workdir("tank-mon-limits.")
    log(f"workdir {wd}")
    cfg = write_config(wd / "tankd.json", {
        "loop": {"lock_memory": False},
        # Every connection here comes from 127.0.0.1: the per-address limit (test_http_slow_clients.py) is
        # lifted to the total, which this test is about.
        "monitor": {"max_clients": MAX_CLIENTS, "idle_timeout_s": IDLE_TIMEOUT_S, "window_s": 60, "events_hz": 10,
                    "max_connections_per_ip": 1024}})
    tankd = Tankd(BUILD / "daemon" / "tankd", cfg, wd / "run").start()
    mon = Monitor(BUILD / "daemon" / "tank-monitor", cfg, wd / "run", wd / "monitor.log").start()
    pid = mon.proc.pid
    wait_until(lambda: mon.metrics().get("tank_up") == 1, 10, "tank_up 1")
    time.sleep(2)
    rss = {"start": rss_kib(pid)}

    # 1. Malformed and oversized requests.
    cases = {
        "garbage": b"GARBAGE\r\n\r\n",
        "binary": bytes(range(256)) * 4,
        "bad version": b"GET /metrics HTTP/9.9\r\n\r\n",
        "no host (HTTP/1.1)": b"GET /metrics HTTP/1.1\r\n\r\n",
        "20 KiB URI": b"GET /" + b"a" * 20000 + b" HTTP/1.1\r\nHost: x\r\n\r\n",
        "20 KiB header": b"GET / HTTP/1.1\r\nHost: x\r\nX-Big: " + b"b" * 20000 + b"\r\n\r\n",
        "1000 headers": b"GET / HTTP/1.1\r\nHost: x\r\n" + b"".join(b"X-%d: y\r\n" % i for i in range(1000)) + b"\r\n",
        "POST with a 10 MB body announced": b"POST /metrics HTTP/1.1\r\nHost: x\r\nContent-Length: 10000000\r\n\r\n"
                                            + b"z" * 65536,
        "DELETE": b"DELETE / HTTP/1.1\r\nHost: x\r\n\r\n",
        "unknown path": b"GET /control HTTP/1.1\r\nHost: x\r\n\r\n",
        "half a request line, then silence": b"GET /metr",
    }
    for name, data in cases.items():
        status, took = raw(mon.port, data)
        code = int(status.split()[1]) if status.startswith("HTTP/1.") and len(status.split()) > 1 else None
        check(code is None or code >= 400, f"{name}: answered {status!r}")
        check(took <= IDLE_TIMEOUT_S + 3, f"{name}: {took:.1f} s to answer or close")
        check(mon.get("/metrics")[0] == 200, f"/metrics not served after {name}")
        log(f"  {name}: {status or 'closed'} in {took:.2f} s")
    rss["after malformed"] = rss_kib(pid)

    # 2. Event clients: max_clients served, one more refused.
    readers = [EventReader(mon.port) for _ in range(MAX_CLIENTS)]
    for r in readers:
        r.start()
    wait_until(lambda: all(r.status for r in readers), 10, "8 event streams open")
    check(all(r.status == "HTTP/1.1 200 OK" for r in readers), [r.status for r in readers])
    status, _ = raw(mon.port, b"GET /events HTTP/1.1\r\nHost: x\r\n\r\n")
    check(status.startswith("HTTP/1.1 503"), f"event client beyond max_clients: {status!r}")
    log(f"{MAX_CLIENTS} event clients served, the next one: {status}")
    for r in readers[MAX_CLIENTS // 2:]:
        r.stopping = True
    wait_until(lambda: mon.metrics()["tank_monitor_sse_clients"] <= MAX_CLIENTS // 2 + 1, 10,
               "closed event clients freed")

    # 3. An event client that never reads (and a tiny receive buffer): closed.
    stuck = socket.socket()
    stuck.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    stuck.connect(("127.0.0.1", mon.port))
    stuck.sendall(b"GET /events HTTP/1.1\r\nHost: x\r\n\r\n")
    t0 = time.monotonic()

    # 4. 500 idle connections (half of them with half a request), while serving.
    idle = []
    for i in range(500):
        s = socket.create_connection(("127.0.0.1", mon.port), timeout=5)
        if i % 2:
            s.sendall(b"GET /metrics HTTP/1.1\r\nHo")
        idle.append(s)
    t_idle = time.monotonic()
    # Served, not starved: a server with a thread per connection would leave these waiting for the idle
    # connections' timeouts. How fast is reported, not asserted (a performance figure, not a test).
    took = []
    for _ in range(5):
        t = time.monotonic()
        check(mon.get("/metrics", timeout_s=5)[0] == 200, "/metrics with 500 idle connections")
        took.append(time.monotonic() - t)
        time.sleep(0.2)
    events_before = [r.events for r in readers[:MAX_CLIENTS // 2]]
    time.sleep(1.5)
    check(all(r.events > e for r, e in zip(readers, events_before)),
          "event clients stalled while 500 connections idle")
    rss["500 idle + 4 streams"] = rss_kib(pid)
    log(f"500 idle connections: /metrics served (in {max(took) * 1000:.0f} ms at most), "
        f"{MAX_CLIENTS // 2} event streams kept flowing")

    def all_closed():
        n = 0
        for s in idle:
            s.settimeout(0.01)
            try:
                if s.recv(4096) == b"":
                    n += 1
            except socket.timeout:
                pass
            except ConnectionResetError:
                n += 1
        return n == len(idle)
    wait_until(all_closed, IDLE_TIMEOUT_S + 10, "the 500 idle connections closed by the monitor", interval_s=0.5)
    log(f"500 idle connections closed by the monitor {time.monotonic() - t_idle:.1f} s after they opened "
        f"(idle timeout {IDLE_TIMEOUT_S} s)")
    for s in idle:
        s.close()

    # The monitor's own count: the stuck client's stream is freed when its connection is closed.
    def stuck_closed():
        return mon.metrics()["tank_monitor_sse_clients"] <= MAX_CLIENTS // 2
    # It fills the 32 KiB send buffer (64 KiB as the kernel counts it) and its own at about 5 KB/s of events,
    # then the idle timeout closes it.
    wait_until(stuck_closed, IDLE_TIMEOUT_S + 40, "the never-reading event client closed", interval_s=0.5)
    log(f"the event client that never read was closed after {time.monotonic() - t0:.1f} s; "
        f"the others still stream: {[r.events for r in readers[:MAX_CLIENTS // 2]]}")
    stuck.close()
    check(all(not r.closed for r in readers[:MAX_CLIENTS // 2]), "a reading event client was closed")

    rss["end"] = rss_kib(pid)
    log("RSS (KiB): " + ", ".join(f"{k} {v}" for k, v in rss.items()))
    if SANITIZED:
        log(f"RSS NOT CHECKED against {RSS_BOUND_KIB} KiB: a sanitized build (the runtime's shadow and quarantine)")
    else:
        check(max(rss.values()) < RSS_BOUND_KIB, f"RSS above {RSS_BOUND_KIB} KiB: {rss}")
    check(mon.get("/metrics")[0] == 200, "/metrics at the end")
    status = tankd.command({"cmd": "status"})["status"]
    check(status["telemetry"]["clients"] == 1, f"tankd sees {status['telemetry']['clients']} telemetry clients")
    for r in readers:
        r.stopping = True
    mon.stop()
    tankd.stop()


if __name__ == "__main__":
    main(test)
