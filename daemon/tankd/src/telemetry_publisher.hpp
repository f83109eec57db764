// The telemetry ring's samples, drained on the I/O thread: every sample is
// kept as the latest (for status and sd_notify), every Nth (telemetry.rate_hz)
// is encoded as an NDJSON line and published to the telemetry clients in
// batches.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "tank/config/config.hpp"
#include "tank/daemon/rt_loop.hpp"
#include "tank/daemon/spsc_ring.hpp"
#include "tank/daemon/telemetry_server.hpp"
#include "tank/daemon/rt_types.hpp"

namespace tank::daemon {

class TelemetryPublisher {
 public:
  // Telemetry lines per publish (5 per tick at 1 kHz).
  static constexpr std::size_t kPublishBatchLines = 32;

  // Publishes every `decimation_for(config)`th cycle's sample.
  TelemetryPublisher(SpscRing<TelemetrySample>& ring, const RtLoop& loop, TelemetryServer& server,
                     const config::Config& config);

  // The loop's rate over telemetry.rate_hz, rounded, at least 1.
  static std::uint64_t decimation_for(const config::Config& config);

  // Drains the ring and publishes what is due.
  void drain();
  // The newest sample drained (zero before the first).
  const TelemetrySample& latest() const noexcept { return latest_; }

 private:
  void publish_batch();

  SpscRing<TelemetrySample>& ring_;
  const RtLoop& loop_;
  TelemetryServer& server_;
  std::uint64_t decimation_;
  TelemetrySample latest_{};
  std::uint64_t seq_{0};
  std::string batch_;
  std::size_t batch_lines_{0};
};

}  // namespace tank::daemon
