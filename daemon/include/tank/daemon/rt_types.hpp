// Plain values that cross between the RT thread and the I/O thread through
// SpscRings. Trivially copyable, fixed size: no strings, no heap.
#pragma once

#include <cstdint>

#include "tank/config/config.hpp"
#include "tank/control/controller.hpp"
#include "tank/control/safety.hpp"
#include "tank/drivers/driver.hpp"

namespace tank::daemon {

// One cycle of the loop, as published in telemetry (RT -> I/O).
struct TelemetrySample {
  std::uint64_t cycle{0};       // loop cycle number
  std::int64_t t_ns{0};         // CLOCK_MONOTONIC at the cycle's wake-up
  std::int64_t wall_ns{0};      // CLOCK_REALTIME at the cycle's wake-up
  control::SafetyState state{control::SafetyState::startup};
  control::ControlMode mode{control::ControlMode::nominal};
  control::ControlStatus law_status{control::ControlStatus::ok};
  bool rt{false};               // SCHED_FIFO granted
  double x_m{0.0};              // level sample used (NaN when none)
  double xd_m{0.0};
  double xref_m{0.0};
  double u_nom{0.0};
  double u_add{0.0};
  double u{0.0};                // law output, saturated
  double flow_m3_s{0.0};        // what was commanded to the pump (after safety)
  double v{0.0};
  double vdot{0.0};
  double sensor_age_ms{0.0};    // now - sample stamp
  drivers::FaultMask plant_faults{0};  // sim driver: plant faults active (ground truth)
  drivers::DriverStatus read_status{drivers::DriverStatus::ok};
  drivers::DriverStatus write_status{drivers::DriverStatus::ok};
  std::int64_t latency_ns{0};   // wake-up - deadline
  std::int64_t compute_ns{0};   // end of cycle work - wake-up
  std::uint64_t overruns{0};    // cycles missed so far
  drivers::DriverCounters driver{};
};

// A request from the I/O thread to the RT thread (I/O -> RT).
struct RtCommand {
  enum class Type : std::uint8_t {
    set_setpoint,
    set_mode,
    set_params,     // gains, limits, safety (SIGHUP reload)
    inject_fault,
    clear_faults,
    stall_loop,     // test hook: the RT thread sleeps `stall_ns` once
  };
  Type type{Type::set_setpoint};
  double setpoint_m{0.0};
  control::ControlMode mode{control::ControlMode::nominal};
  control::ControllerParams law{};
  control::SafetyParams safety{};
  config::FaultSpec fault{};
  std::int64_t stall_ns{0};
};

// Something the RT thread wants logged (RT -> I/O): it never logs itself.
struct LoopEvent {
  enum class Type : std::uint8_t {
    state_changed,     // safety state a -> b
    overrun,           // cycles were skipped (throttled by the I/O side)
    command_applied,   // an RtCommand took effect
    command_rejected,  // e.g. fault table full
    telemetry_dropped, // the telemetry ring was full
  };
  Type type{Type::state_changed};
  std::uint64_t cycle{0};
  control::SafetyState from{control::SafetyState::startup};
  control::SafetyState to{control::SafetyState::startup};
  RtCommand::Type command{RtCommand::Type::set_setpoint};
  std::uint64_t count{0};
};

}  // namespace tank::daemon
