// tank-monitor as a library call: the executable parses its command line and
// calls run_monitor(); tests drive the same code.
#pragma once

#include <optional>
#include <string>

#include "tank/config/config.hpp"

namespace tank::monitor {

struct MonitorOptions {
  std::string config_path;
  std::optional<std::string> runtime_dir;       // DIR/telemetry.sock instead of telemetry.socket
  std::optional<config::ListenAddress> listen;  // instead of monitor.listen
};

// The telemetry socket the monitor reads: DIR/telemetry.sock with a runtime
// dir, else telemetry.socket.
std::string telemetry_socket_path(const config::Config& c, const std::optional<std::string>& runtime_dir);

// Runs until SIGTERM or SIGINT (blocked here and read with sigwait, before
// any thread starts). Returns the exit code: 0 clean stop, 73 the address
// cannot be bound, 70 internal error.
int run_monitor(const config::Config& config, const MonitorOptions& options);

}  // namespace tank::monitor
