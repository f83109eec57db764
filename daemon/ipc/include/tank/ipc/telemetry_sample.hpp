// One cycle of tankd's loop as it is published in telemetry: what the RT
// thread pushes through its ring and the encoder turns into a line (each
// member is read by a row of the telemetry field table, telemetry_json.hpp).
// Trivially copyable, fixed size: no strings, no heap.
#pragma once

#include <cstdint>
#include <limits>

#include "tank/control/controller.hpp"
#include "tank/control/diagnosis_types.hpp"
#include "tank/control/safety.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/drivers/fault_injector.hpp"
#include "tank/experiment/outcome.hpp"

namespace tank::ipc {

// One cycle of the loop, as published in telemetry (RT -> I/O).
struct TelemetrySample {
  std::uint64_t cycle{0};   // loop cycle number
  std::int64_t t_ns{0};     // CLOCK_MONOTONIC at the cycle's wake-up
  std::int64_t wall_ns{0};  // CLOCK_REALTIME at the cycle's wake-up
  control::SafetyState state{control::SafetyState::startup};
  control::ControlMode mode{control::ControlMode::nominal};
  control::ControlStatus law_status{control::ControlStatus::ok};
  bool rt{false};         // SCHED_FIFO granted
  double level_m{0.0};    // level sample used (NaN when none)
  double level_delayed_m{0.0};  // x(t - d) from the controller's history
  double setpoint_m{0.0};
  double u_nom_m3_s{0.0};
  double u_add_m3_s{0.0};
  double u_m3_s{0.0};     // law output, saturated
  double flow_m3_s{0.0};  // what was commanded to the pump (after safety)
  double v_m2{0.0};
  double vdot_m2_s{0.0};
  double u_active_m3_s{0.0};     // the active FTC law's output before blending and saturation
  double prediction_m{0.0};      // P: the level one tau_hat ahead
  double delta_hat_m_s{0.0};     // deltahat: the observer's lumped fault, as a level rate
  double innovation_m{0.0};      // eps_k = y_k - xhat_k: the observer's output error (0 without a sample)
  bool fault_detected{false};    // the fault detector's verdict
  std::int64_t fault_since_ns{0};  // CLOCK_MONOTONIC of the detected fault's onset (when detected)
  double fault_lost_flow_m3_s{0.0};  // the detected fault as a lost pump flow (when detected)
  double fault_alpha_apparent{1.0};  // the detected fault as an apparent pump effectiveness alpha (when detected)
  double sensor_age_ms{0.0};           // now - sample stamp
  // The pump's report (PumpStatus), when the driver delivers one.
  bool pump_status_seen{false};  // a PumpStatus arrived at least once
  double pump_flow_m3_s{std::numeric_limits<double>::quiet_NaN()};  // its delivered flow
  double pump_age_ms{std::numeric_limits<double>::quiet_NaN()};     // the cycle's time minus its stamp
  std::uint8_t pump_fault_bits{0};  // the pump's own fault bits
  // The diagnosis (control::DiagnosisOutput), every cycle.
  control::DiagnosisOutput diagnosis{};
  std::int64_t diagnosis_onset_ns{0};     // CLOCK_MONOTONIC of diagnosis.onset_s (0 when none)
  std::int64_t diagnosis_isolated_ns{0};  // CLOCK_MONOTONIC of diagnosis.isolated_s (0 when none)
  drivers::FaultMask plant_faults{0};  // simulated plants: plant faults active (ground truth)
  // The experiment the loop plays (tankctl experiment run), every cycle.
  bool experiment_active{false};
  std::uint64_t experiment_run{0};  // the running experiment's number, else the last one's (0: none yet)
  double experiment_t_s{std::numeric_limits<double>::quiet_NaN()};  // seconds since its start (NaN: none runs)
  std::int32_t experiment_setpoint_entry{-1};  // the setpoint entry in effect (-1: before the first, or none runs)
  drivers::FaultMask experiment_emulated{0};   // the faults tankd emulates this cycle
  double experiment_sent_flow_m3_s{0.0};  // the flow the driver was sent (flow_m3_s scaled or offset by emulation)
  double experiment_true_level_m{std::numeric_limits<double>::quiet_NaN()};  // the reading before an emulated offset
  experiment::ExperimentEnd experiment_ended{experiment::ExperimentEnd::none};  // how the last one ended
  drivers::DriverStatus read_status{drivers::DriverStatus::ok};
  drivers::DriverStatus write_status{drivers::DriverStatus::ok};
  std::int64_t latency_ns{0};  // wake-up - deadline
  std::int64_t compute_ns{0};  // end of cycle work - wake-up
  std::uint64_t overruns{0};   // cycles missed so far
  drivers::DriverCounters driver{};
  drivers::BusCounters bus{};
};

}  // namespace tank::ipc
