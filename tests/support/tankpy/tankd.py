"""tankd as a child process, with its sockets in a runtime directory of the test's own."""
from pathlib import Path

from . import control, process
from .errors import Failed
from .wait import wait_until


class Tankd:
    """tankd --config CONFIG --runtime-dir RUN_DIR [ARGS] (e.g. --duration, --stats-out), its output in a log
    (RUN_DIR/tankd.log unless log_path); `env` is added to a clean environment. start() may be called again after
    stop() or wait(): the log is appended to."""

    def __init__(self, binary, config, run_dir, args=(), env=None, log_path=None):
        self.binary, self.config, self.run_dir = binary, config, Path(run_dir)
        self.args, self.env = [str(a) for a in args], env
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = Path(log_path) if log_path else self.run_dir / "tankd.log"
        self.proc = None

    @property
    def telemetry_socket(self):
        return self.run_dir / "telemetry.sock"

    @property
    def control_socket(self):
        return self.run_dir / "control.sock"

    @property
    def pid(self):
        return self.proc.pid

    def _log(self):
        return f"its log {self.log_path}:\n{process.log_tail(self.log_path)}"

    def start(self, timeout_s=15.0):
        """Starts it and waits until both its sockets are there; Failed if it exits first or takes longer."""
        self.proc = process.spawn([self.binary, "--config", self.config, "--runtime-dir", self.run_dir, *self.args],
                                  self.log_path, self.env)

        def ready():
            if self.proc.poll() is not None:
                raise Failed(f"tankd exited {self.proc.returncode} before it made its sockets; {self._log()}")
            return self.telemetry_socket.exists() and self.control_socket.exists()

        try:
            wait_until(ready, timeout_s, f"tankd's sockets in {self.run_dir}", interval_s=0.01)
        except Failed as e:
            if self.proc.poll() is None:
                raise Failed(f"{e}; {self._log()}") from None
            raise
        return self

    def stop(self, timeout_s=10.0):
        """SIGTERM, its normal stop; Failed unless it exits 0 in time."""
        self._ended(lambda: process.stop(self.proc, timeout_s))

    def wait(self, timeout_s):
        """Until it ends by itself (--duration); Failed unless it exits 0 within timeout_s."""
        self._ended(lambda: process.wait_exit(self.proc, timeout_s))

    def _ended(self, how):
        try:
            rc = how()
        except Failed as e:
            raise Failed(f"{e}; {self._log()}") from None
        if rc != 0:
            raise Failed(f"tankd exited {rc}; {self._log()}")

    def command(self, req, timeout_s=5.0):
        """The reply to a control request; Failed when tankd refuses it."""
        return control.command(self.control_socket, req, timeout_s)
