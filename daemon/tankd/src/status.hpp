// What the daemon reports about itself: the status object ({"cmd":"status"})
// and, at a clean stop, the loop's statistics file (--stats-out).
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "tank/config/config.hpp"
#include "tank/daemon/rt_loop.hpp"
#include "tank/daemon/telemetry_server.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/daemon/rt_types.hpp"

namespace tank::daemon {

// Where the figures come from.
struct StatusSources {
  const config::Config& config;  // the running configuration
  const std::string& config_path;
  const RtLoop& loop;
  const drivers::Driver& driver;
  const TelemetryServer& telemetry;
  const TelemetrySample& latest;  // the newest sample drained
  std::int64_t started_ns;        // when the RT loop started (monotonic)
};

nlohmann::json status_json(const StatusSources& s);

// The full latency and compute histograms and the counters, as JSON in
// `path`; false (logged) when the file cannot be written. After the RT thread
// has ended, so that the histograms are final.
bool write_stats(const std::string& path, const StatusSources& s);

}  // namespace tank::daemon
