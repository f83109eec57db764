// Plain values that cross between the RT thread and the I/O thread through
// SpscRings. Trivially copyable, fixed size: no strings, no heap.
#pragma once

#include <cstdint>

#include "tank/config/config.hpp"
#include "tank/control/controller.hpp"
#include "tank/control/diagnosis.hpp"
#include "tank/control/diagnosis_types.hpp"
#include "tank/control/safety.hpp"
#include "tank/drivers/babble_detector.hpp"
#include "tank/experiment/outcome.hpp"
#include "tank/ipc/telemetry_sample.hpp"

namespace tank::daemon {

using ipc::TelemetrySample;  // RT -> I/O: one cycle of the loop

// A request from the I/O thread to the RT thread (I/O -> RT).
struct RtCommand {
  enum class Type : std::uint8_t {
    set_setpoint,
    set_mode,
    set_params,     // gains, limits, safety (SIGHUP reload)
    inject_fault,
    clear_faults,
    stall_loop,     // test hook: the RT thread sleeps `stall_ns` once
    acknowledge,    // the operator releases a latched safety state (and the diagnosis's held verdicts);
                    // command_rejected when nothing was latched
  };
  Type type{Type::set_setpoint};
  double setpoint_m{0.0};
  control::ControlMode mode{control::ControlMode::nominal};
  control::ControllerParams law{};
  control::SafetyParams safety{};
  control::DiagnosisParams diagnosis{};  // set_params: the diagnosis's, from the same configuration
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
    fault_detected,    // the law's fault detector reports a fault (value_a: lost flow, value_b: 1 - alpha)
    fault_cleared,     // ... and no longer
    babbling_started,  // the driver detected a node babbling on the sensor's ID (count = episode number)
    babbling_ended,    // the babbling stopped (the safety layer then recovers as from a sensor fault)
    fault_isolated,    // the diagnosis isolated a fault: fault_class, sensor_verdict; value_a: the class's
                       // magnitude (pump: alpha; leak, pump_or_leak: the lost flow in m^3/s; sensor: the
                       // offset in m; NaN for unknown); value_b: seconds from the onset to the isolation
    acknowledged,      // the operator released a latched state: from (the state released), fault_class (the
                       // class the diagnosis held until then)
    experiment_started,  // count: the experiment's number; value_a: its duration_s; value_b: its faults
                         // (1 emulated by tankd, 0 injected into the simulated plant or none)
    experiment_ended,    // count: its number; experiment_end: why; value_a: seconds since its start;
                         // to: the safety state (aborted_safety: the fault state that ended it)
  };
  Type type{Type::state_changed};
  std::uint64_t cycle{0};
  control::SafetyState from{control::SafetyState::startup};
  control::SafetyState to{control::SafetyState::startup};
  RtCommand::Type command{RtCommand::Type::set_setpoint};
  std::uint64_t count{0};
  double value_a{0.0};
  double value_b{0.0};
  drivers::BabbleCause babble_cause{drivers::BabbleCause::none};  // babbling_*: which test tripped
  double sensor_frames_hz{0.0};  // babbling_*: frames/s on the sensor's ID over the detector's last window
  control::FaultClass fault_class{control::FaultClass::none};         // fault_isolated, acknowledged
  control::SensorVerdict sensor_verdict{control::SensorVerdict::ok};  // fault_isolated
  experiment::ExperimentEnd experiment_end{experiment::ExperimentEnd::none};  // experiment_ended
};

}  // namespace tank::daemon
