"""The Python helpers of tankd's tests, benches and HIL checkers (standard library only; /usr/bin/python3).

One module a job:
  errors      Failed: an expectation not met, with a message that says what and where the logs are
  paths       the source tree, the shipped config with a patch merged in, work directories
  process     child processes: a clean environment, logs, SIGTERM with a deadline, killed at exit
  wait        wait_until: a condition polled until a deadline
  control     one request on tankd's control socket, its reply
  telemetry   NDJSON: files, a socket's lines, a recorder thread
  tankd       tankd as a child process: start (its sockets), stop, wait, commands
  monitor     tank-monitor as a child process; the Prometheus text exposition; an /events reader
  procfs      RSS, CPU time and the RT thread's page faults of a process, from /proc
  can         the E2E CRC, LevelSensor frames, candump -L logs
  hil         the files the HIL scripts leave: their event times, tank-plant's summary
  runner      a test script's log lines, checks, work directories kept on failure, PASS/FAIL

A script finds the package through its own path, from any working directory:
    sys.path.insert(0, str(Path(__file__).resolve().parents[N] / "tests" / "support"))
"""
from .errors import Failed

__all__ = ["Failed"]
