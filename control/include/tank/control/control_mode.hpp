// The control laws and the law's per-cycle status, each as a table of names
// (tank/control/name_table.hpp): the one source of their names for the config
// (control.mode), the commands (set_mode), telemetry (`mode`, `law`), the CAN
// mode bits' mapping, and every generated artifact (tank-names). Light on
// purpose: no Eigen, so the drivers' protocol header can include it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <iterator>
#include <optional>
#include <string_view>

#include "tank/control/name_table.hpp"

namespace tank::control {

enum class ControlMode : std::uint8_t { nominal, ftc, active_ftc };

// The table of the control laws (control.mode, set_mode, tank-sim --mode,
// telemetry's `mode`): one row per law, in the enum's order. `meaning` is
// what control.mode's reference says of the law; the labels and the colour
// are how make demo's figures draw it (presentation).
struct ControlModeInfo {
  ControlMode value;
  std::string_view name;
  std::string_view meaning;
  std::string_view label;        // a figure's legend
  std::string_view short_label;  // a figure's compact legend and the printed tables
  std::string_view plot_colour;  // matplotlib colour of the law's lines
};

inline constexpr ControlModeInfo kControlModes[] = {
    {ControlMode::nominal, "nominal", "eq. 37", "nominal", "nominal", "tab:blue"},
    {ControlMode::ftc, "ftc", "plus the additive term of eq. 9", "FTC (Lyapunov redesign)", "FTC", "tab:red"},
    {ControlMode::active_ftc, "active_ftc", "the dead-time predictor with the observer's fault estimate, docs/control.md",
     "active FTC (predictor + observer)", "active FTC", "tab:green"},
};
static_assert(valid_name_table(kControlModes), "one row per ControlMode, in its order, with unique names");
inline constexpr std::size_t kControlModeCount = std::size(kControlModes);
inline constexpr auto kControlModeNames = names_of(kControlModes);

constexpr const ControlModeInfo& control_mode_info(ControlMode m) noexcept { return row_of(kControlModes, m); }
constexpr const char* to_string(ControlMode m) noexcept { return name_of(kControlModes, m); }
constexpr std::optional<ControlMode> control_mode_from(std::string_view name) noexcept {
  return value_named(kControlModes, name);
}

enum class ControlStatus : std::uint8_t {
  ok,
  saturated_low,
  saturated_high,
  non_finite_input,
  non_finite_output,
};

// The table of the law's statuses (telemetry's `law`), in the enum's order.
struct ControlStatusInfo {
  ControlStatus value;
  std::string_view name;
  bool saturated;  // the output was clamped to the pump's range
  std::string_view meaning;
};

inline constexpr ControlStatusInfo kControlStatuses[] = {
    {ControlStatus::ok, "ok", false, "unsaturated"},
    {ControlStatus::saturated_low, "saturated_low", true, "the law asked for less than 0: clamped to 0"},
    {ControlStatus::saturated_high, "saturated_high", true, "the law asked for more than q_max: clamped to q_max"},
    {ControlStatus::non_finite_input, "non_finite_input", false,
     "the measurement was NaN or infinite: u = 0, the observer's level enters the history"},
    {ControlStatus::non_finite_output, "non_finite_output", false,
     "the law produced NaN or infinity (e.g. g = 0): u = 0"},
};
static_assert(valid_name_table(kControlStatuses), "one row per ControlStatus, in its order, with unique names");
inline constexpr auto kControlStatusNames = names_of(kControlStatuses);

constexpr const char* to_string(ControlStatus s) noexcept { return name_of(kControlStatuses, s); }
constexpr std::optional<ControlStatus> control_status_from(std::string_view name) noexcept {
  return value_named(kControlStatuses, name);
}

}  // namespace tank::control
