#include "telemetry_publisher.hpp"

#include <algorithm>
#include <cmath>

#include "tank/ipc/telemetry_json.hpp"

namespace tank::daemon {

TelemetryPublisher::TelemetryPublisher(SpscRing<TelemetrySample>& ring, const RtLoop& loop, TelemetryServer& server,
                                       const config::Config& config)
    : ring_(ring), loop_(loop), server_(server), decimation_(decimation_for(config)) {}

std::uint64_t TelemetryPublisher::decimation_for(const config::Config& config) {
  const double loop_hz = 1000.0 / config.loop.period_ms;
  return std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(loop_hz / config.telemetry.rate_hz)));
}

void TelemetryPublisher::drain() {
  // One summary per drain (every 5 ms), not per line: each walks both
  // 20001-bin histograms, and the figures are "since start" anyway.
  bool have_timing = false;
  ipc::TimingSummary timing;
  TelemetrySample s;
  while (ring_.pop(s)) {
    latest_ = s;
    if (s.cycle % decimation_ != 0) continue;
    if (!have_timing) {
      const LatencySummary lat = loop_.latency().summary();
      const LatencySummary comp = loop_.compute().summary();
      timing = ipc::TimingSummary{lat.p50_us, lat.p99_us, lat.max_us, comp.p99_us};
      have_timing = true;
    }
    // Published in batches: one send per client per batch instead of per
    // line (at 1 kHz and 256 clients, 256k sends/s otherwise).
    batch_ += ipc::encode_telemetry_line(s, seq_++, timing);
    if (++batch_lines_ == kPublishBatchLines) publish_batch();
  }
  publish_batch();
}

void TelemetryPublisher::publish_batch() {
  if (batch_lines_ == 0) return;
  server_.publish(batch_);
  batch_.clear();
  batch_lines_ = 0;
}

}  // namespace tank::daemon
