// One telemetry line as tank-monitor reads it (config/telemetry.schema.json,
// docs/protocols.md). Every field is optional: tankd versions add fields
// (a schema version "v", the active FTC's estimate and detector, more CAN
// counters) and the monitor exports what a line has, ignoring what it does
// not know. Parsing happens on the monitor's telemetry thread, never in tankd.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace tank::monitor {

struct Frame {
  std::optional<std::uint64_t> schema_version;  // "v"
  std::optional<std::uint64_t> seq;
  std::optional<std::uint64_t> cycle;
  std::optional<double> t_s;
  std::optional<double> wall_s;
  // Names (state, mode, law, driver statuses, faults) are kept only when they
  // look like names ([a-z0-9_], 1..32 characters): they become label values.
  std::string state;
  std::string mode;
  std::string law;
  std::optional<double> x_m;
  std::optional<double> xd_m;
  std::optional<double> xref_m;
  std::optional<double> u_nom_m3_s;
  std::optional<double> u_add_m3_s;
  std::optional<double> u_m3_s;
  std::optional<double> flow_m3_s;
  std::optional<double> v_m2;
  std::optional<double> vdot_m2_s;
  std::optional<double> sensor_age_ms;
  std::vector<std::string> faults;  // at most kMaxNames
  std::optional<bool> rt;

  // driver
  std::string read_status;
  std::string write_status;
  std::string bus_state;
  std::optional<std::uint64_t> samples;
  std::optional<std::uint64_t> commands;
  std::optional<std::uint64_t> tx_dropped;
  std::optional<std::uint64_t> rx_discarded;
  std::optional<std::uint64_t> io_errors;
  std::optional<std::uint64_t> reattaches;
  std::optional<std::uint64_t> error_frames;
  std::optional<std::uint64_t> rx_bound_hits;
  std::optional<std::uint64_t> rx_overflows;
  std::optional<bool> babbling;
  std::optional<std::uint64_t> babble_events;
  std::optional<double> sensor_frames_hz;
  // Every integer counter of driver.e2e by name (crc, dlc, ..., and any a
  // newer tankd adds), at most kMaxNames.
  std::vector<std::pair<std::string, std::uint64_t>> e2e;

  // timing
  std::optional<double> latency_us;
  std::optional<double> compute_us;
  std::optional<std::uint64_t> overruns;
  std::optional<double> latency_p50_us;
  std::optional<double> latency_p99_us;
  std::optional<double> latency_max_us;
  std::optional<double> compute_p99_us;

  // The active FTC, when tankd has it: the fault estimate delta_hat (a level
  // rate), the predicted level P, and the detector's `fault` object.
  std::optional<double> delta_hat_m_s;
  std::optional<double> prediction_m;
  std::optional<bool> fault_detected;
  std::optional<double> fault_since_s;
  std::optional<double> fault_lost_flow_m3_s;
  std::optional<double> fault_alpha_apparent;
};

inline constexpr std::size_t kMaxNames = 32;

// A line is a Frame, a refusal from tankd ({"error": "..."}, e.g. too many
// telemetry clients), or invalid (not a JSON object); `error` says why.
struct ParsedLine {
  enum class Kind : std::uint8_t { frame, refused, invalid };
  Kind kind{Kind::invalid};
  Frame frame;
  std::string error;
};
ParsedLine parse_line(std::string_view line);

// True for [a-z0-9_]{1,32}.
bool is_label_name(std::string_view s) noexcept;

}  // namespace tank::monitor
