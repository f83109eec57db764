#include "status.hpp"

#include <fstream>
#include <utility>

#include <spdlog/spdlog.h>

#include "tank/ipc/telemetry_json.hpp"
#include "tank/sys/clock.hpp"

namespace tank::daemon {

namespace {

nlohmann::json histogram_json(const LatencyHistogram& h) {
  nlohmann::json bins = nlohmann::json::array();
  std::uint64_t total = 0;
  for (std::size_t b = 0; b < LatencyHistogram::kBins; ++b) {
    const std::uint64_t n = h.bin_count(b);
    if (n == 0) continue;
    bins.push_back({b, n});
    total += n;
  }
  return {{"bin_us", 1},
          {"overflow_from_us", LatencyHistogram::kBins - 1},
          {"count", total},
          {"max_ns", h.max_ns()},
          {"bins", std::move(bins)}};
}

double uptime_s(const StatusSources& s) { return static_cast<double>(sys::monotonic_ns() - s.started_ns) * 1e-9; }

}  // namespace

nlohmann::json status_json(const StatusSources& s) {
  const TelemetrySample& latest = s.latest;
  // The fields status shares with telemetry (v, mode, level_m, setpoint_m,
  // flow_m3_s, prediction_m, delta_hat_m_s, fault.*): from the field table's
  // rows, so that they have telemetry's names and values.
  nlohmann::json j = nlohmann::json::object();
  ipc::put_status_fields(j, latest);
  const auto lat = s.loop.latency().summary();
  const auto comp = s.loop.compute().summary();
  // Status's own: the safety state now (telemetry's is the last sample's).
  j["state"] = control::to_string(s.loop.state());
  j["rt"] = s.loop.rt_outcome().fifo;
  j["rt_detail"] = s.loop.rt_outcome().describe();
  j["driver"] = std::string(s.driver.name());
  j["cycles"] = s.loop.cycles();
  j["overruns"] = s.loop.overruns();
  j["period_ms"] = s.config.loop.period_ms;
  j["uptime_s"] = uptime_s(s);
  const TelemetryServerStats t = s.telemetry.stats();
  j["telemetry"] = {{"clients", t.clients},
                    {"lines_published", t.lines_published},
                    {"lines_lost", t.lines_lost},
                    {"clients_dropped", t.clients_dropped},
                    {"ring_dropped", s.loop.telemetry_dropped()}};
  j["latency_us"] = {{"p50", lat.p50_us}, {"p99", lat.p99_us}, {"p999", lat.p999_us}, {"max", lat.max_us}};
  j["compute_us"] = {{"p50", comp.p50_us}, {"p99", comp.p99_us}, {"max", comp.max_us}};
  const drivers::BusLimits limits = s.driver.bus_limits();
  j["bus"] = {{"babbling", latest.bus.babbling},
              {"babble_events", latest.bus.babble_events},
              {"sensor_frames_hz", latest.bus.sensor_frames_hz},
              {"rx_bound_hits", latest.bus.rx_bound_hits},
              {"rx_overflows", latest.bus.rx_overflows},
              {"max_rx_per_cycle", limits.max_rx_per_cycle},
              {"rcvbuf_bytes", limits.rcvbuf_bytes}};
  j["config"] = s.config_path;
  return j;
}

bool write_stats(const std::string& path, const StatusSources& s) {
  const TelemetryServerStats t = s.telemetry.stats();
  nlohmann::json j;
  j["period_ms"] = s.config.loop.period_ms;
  j["rt"] = s.loop.rt_outcome().fifo;
  j["rt_detail"] = s.loop.rt_outcome().describe();
  j["cycles"] = s.loop.cycles();
  j["overruns"] = s.loop.overruns();
  j["uptime_s"] = uptime_s(s);
  j["latency"] = histogram_json(s.loop.latency());
  j["compute"] = histogram_json(s.loop.compute());
  j["telemetry"] = {{"clients_accepted", t.clients_accepted},
                    {"clients_refused", t.clients_refused},
                    {"clients_dropped", t.clients_dropped},
                    {"clients_closed", t.clients_closed},
                    {"lines_published", t.lines_published},
                    {"bytes_sent", t.bytes_sent},
                    {"lines_lost", t.lines_lost},
                    {"max_client_pending_bytes", t.max_client_pending_bytes},
                    {"ring_dropped", s.loop.telemetry_dropped()}};
  std::ofstream out(path);
  out << j.dump() << '\n';
  out.close();
  if (!out) {
    spdlog::error("--stats-out {}: write failed", path);
    return false;
  }
  spdlog::info("loop statistics written to {}", path);
  return true;
}

}  // namespace tank::daemon
