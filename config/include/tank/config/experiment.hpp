// An experiment's schedule (config/experiments/*.json): the setpoint profile
// and the law switches an experiment file adds to a scenario, as plain data.
// Fixed capacity and no allocation, so that whoever plays it in a real-time
// loop can hold it by value; light on purpose (no JSON, no config), like
// faults.hpp.
//
// Its keys, their entries' fields, ranges and meanings are rows of the
// scenario key table (tank/config/keys.hpp, scenario_keys()), which the
// reader (parse_experiment) walks and the docs and experiment.schema.json are
// generated from.
#pragma once

#include <array>
#include <cstddef>
#include <span>

#include "tank/control/control_mode.hpp"

namespace tank::config {

// Entries of `setpoint` and of `mode` an experiment holds at most; a file
// with more is refused (naming the limit), never cut short.
constexpr std::size_t kMaxSetpointSteps = 64;
constexpr std::size_t kMaxModeSwitches = 16;

// One entry of `setpoint`: from at_s the setpoint moves to m, linearly over
// ramp_s from the setpoint in effect at at_s (ramp_s = 0: a step), then
// holds m until the next entry. Before the first entry the config's
// control.setpoint_m holds.
struct SetpointStep {
  double at_s{0.0};
  double m{0.0};
  double ramp_s{0.0};
};

// One entry of `mode`: from at_s the law is `law` (until the next entry).
// Before the first entry the config's control.mode holds.
struct ModeSwitch {
  double at_s{0.0};
  control::ControlMode law{control::ControlMode::nominal};
};

// The reader guarantees, for the config the run uses: at_s strictly
// increasing and < duration_s in each list; every m in
// [control.setpoint_min_m, control.setpoint_max_m]; each ramp ends (at_s +
// ramp_s) no later than the next entry's at_s and than duration_s.
struct Experiment {
  std::array<SetpointStep, kMaxSetpointSteps> setpoint{};
  std::size_t setpoint_count{0};
  std::array<ModeSwitch, kMaxModeSwitches> mode{};
  std::size_t mode_count{0};

  std::span<const SetpointStep> setpoints() const noexcept { return {setpoint.data(), setpoint_count}; }
  std::span<const ModeSwitch> mode_switches() const noexcept { return {mode.data(), mode_count}; }
  bool empty() const noexcept { return setpoint_count == 0 && mode_count == 0; }
};

}  // namespace tank::config
