// What `watch` and `record` share about the telemetry stream: the stop
// signals, the server's own error line, seq gaps and tankd's stopped line.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>

#include <nlohmann/json.hpp>

namespace tank::tankctl {

// SIGINT/SIGTERM end `watch` and `record` cleanly instead of killing them:
// stop_requested() turns true (and a blocked read returns to check it).
void install_stop_handlers();
bool stop_requested() noexcept;
// stop_requested, for Client::read_line's `interrupted`.
const std::function<bool()>& stop_check();

// A telemetry line of the server's own ("too many clients") is a Failure.
void check_server_error(const nlohmann::json& j);

// tankd's last line after SIGTERM/SIGINT says "stopped": a clean stop.
bool is_stopped_line(const nlohmann::json& j);

// Tracks seq across lines.
struct SeqTracker {
  std::optional<std::uint64_t> last;
  std::uint64_t gaps{0};
  std::uint64_t missing{0};
  std::optional<std::uint64_t> first_gap_after;

  // Returns how many lines were skipped before this one.
  std::uint64_t see(const nlohmann::json& j);
};

}  // namespace tank::tankctl
