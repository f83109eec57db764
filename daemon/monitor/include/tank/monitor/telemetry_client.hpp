// tank-monitor's one reader of tankd's telemetry socket, on a thread of its
// own: connects like any other client (tankd cannot tell it from tankctl
// watch), reads and parses each line, feeds the MetricsStore, and pushes the
// dashboard's events to the EventHub at `events_hz`. When tankd is not there
// (no socket, refused, restarted) it tries again every `retry_ms`, and the
// dashboard gets a status event every second meanwhile.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

#include "tank/monitor/event_hub.hpp"
#include "tank/monitor/metrics.hpp"
#include "tank/sys/fd.hpp"

namespace tank::monitor {

struct TelemetryClientOptions {
  std::string socket_path;
  double events_hz{10.0};
  int retry_ms{500};
  std::size_t max_line_bytes{1U << 16};  // a longer line is invalid (tankd's are ~1 KiB)
};

// The dashboard's sample event for a frame (one SSE message), and its status
// event ("tankd not running" and why).
std::string sample_event(const Frame& f);
std::string status_event(bool up, const std::string& reason, double wall_s);

class TelemetryClient {
 public:
  TelemetryClient(TelemetryClientOptions options, MetricsStore& metrics, EventHub& events);
  ~TelemetryClient();
  TelemetryClient(const TelemetryClient&) = delete;
  TelemetryClient& operator=(const TelemetryClient&) = delete;

  void start();
  void stop();  // joins

 private:
  void run();

  TelemetryClientOptions opt_;
  MetricsStore& metrics_;
  EventHub& events_;
  sys::Fd stop_fd_;  // eventfd
  std::thread thread_;
};

}  // namespace tank::monitor
