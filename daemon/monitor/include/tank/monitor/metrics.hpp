// What tank-monitor knows, and its Prometheus text exposition (format 0.0.4).
// The telemetry thread feeds it; the HTTP thread renders it. One mutex, held
// for a line's update or a render (microseconds), never by tankd.
//
// Two kinds of metric (docs/monitoring.md lists them all):
//  - tankd's values (level, state sets, tankd's own counters), each from the
//    Prometheus mapping of its row in the telemetry field table
//    (ipc::telemetry_fields(), telemetry_fields.hpp says how a row maps): only
//    while tank_up is 1, so that a dead tankd's last values never look
//    current (Prometheus marks the series stale);
//  - the monitor's own (tank_up, tank_telemetry_*, tank_monitor_*, the
//    sampled latency histogram), written here: always, counting from the
//    monitor's start.
#pragma once

#include <array>
#include <cstdint>
#include <mutex>
#include <string>

#include "tank/monitor/telemetry_frame.hpp"

namespace tank::monitor {

// The HTTP side's counters, passed in at render time.
struct HttpStats {
  std::uint64_t sse_clients{0};
  std::uint64_t sse_clients_refused{0};
  std::uint64_t sse_clients_dropped{0};
  std::uint64_t requests{0};
  std::uint64_t requests_rejected{0};  // 4xx/5xx answers (bad method, unknown path, too many clients)
};

// Upper bounds of tank_loop_latency_seconds' buckets.
inline constexpr std::array<double, 12> kLatencyBuckets_s{10e-6, 25e-6, 50e-6, 100e-6, 200e-6, 500e-6,
                                                          1e-3,  2e-3,  5e-3,  10e-3,  20e-3,  50e-3};

class MetricsStore {
 public:
  explicit MetricsStore(std::int64_t start_ns) : start_ns_(start_ns) {}

  void on_connected(std::int64_t now_ns);
  void on_disconnected(std::int64_t now_ns);
  void on_frame(const Frame& f, std::int64_t now_ns);
  void on_invalid_line();
  void on_refused();

  // The text exposition at `now_ns` (CLOCK_MONOTONIC).
  std::string render(std::int64_t now_ns, const HttpStats& http) const;

  bool up() const;
  std::uint64_t lines() const;

 private:
  mutable std::mutex mu_;
  std::int64_t start_ns_;
  bool connected_{false};
  bool have_frame_{false};  // a line arrived on this connection
  std::int64_t last_line_ns_{0};
  Frame last_;
  std::uint64_t connects_{0};
  std::uint64_t lines_{0};
  std::uint64_t lines_lost_{0};
  std::uint64_t invalid_lines_{0};
  std::uint64_t refusals_{0};
  std::array<std::uint64_t, kLatencyBuckets_s.size()> latency_buckets_{};
  std::uint64_t latency_count_{0};
  double latency_sum_s_{0.0};
};

// A sample value as the exposition format writes it (shortest round trip;
// NaN, +Inf, -Inf).
std::string format_value(double v);

}  // namespace tank::monitor
