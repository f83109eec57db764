// tankd's process: the I/O thread (epoll over signals, a timer, the telemetry
// and command sockets) around the RT loop. The daemon only adapts: the law is
// in control/, time is owned by RtLoop, the rig is behind drivers::Driver.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "tank/config/config.hpp"

namespace tank::daemon {

// run_daemon's exit codes are tank::sys::ExitCode values: 0, 69 (driver
// unavailable), 70 (internal error), 73 (a socket or --stats-out cannot be
// created), 78 (configuration).

struct DaemonOptions {
  std::filesystem::path config_path;
  std::optional<double> duration_s;         // run this long, then stop cleanly
  std::optional<std::string> runtime_dir;   // sockets go here instead of the configured paths
  // At the clean stop, the loop's full latency and compute histograms and
  // counters go to this file as JSON (benchmarks, soak).
  std::optional<std::string> stats_out;
};

// Runs until SIGTERM/SIGINT (or the duration); returns the exit code.
int run_daemon(const config::Config& config, const DaemonOptions& options);

}  // namespace tank::daemon
