// One supervised cycle: the law, the diagnosis beside it and the safety layer
// after both, wired once for every loop that runs them (tankd's RT loop and
// tank-sim's closed loop), so the offline figures are those of the daemon.
//
// Order within a cycle: the law steps on the sample (a held one does not
// teach its observer); the diagnosis judges the sample and the pump's report
// against the flow the pump was told last cycle (the report describes that
// command); the safety layer decides the flow from the sample, the driver's
// state and the diagnosis's verdicts. The caller sends the decided flow and
// reports with sent() what reached the pump, which every estimator then uses.
// Pure: no clock of its own, no I/O, no allocation.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include "tank/control/controller.hpp"
#include "tank/control/diagnosis.hpp"
#include "tank/control/safety.hpp"

namespace tank::control {

struct SupervisorInput {
  std::int64_t now_ns{0};
  std::uint32_t elapsed_cycles{1};  // grid cycles since the last step (TankController::step)
  // The level sample (the driver's newest).
  bool have_sample{false};
  bool new_sample{false};
  double level_m{0.0};
  std::int64_t sample_stamp_ns{0};
  bool sample_valid{false};
  // The pump's report (PumpStatus), if the rig has one.
  bool pump_status_seen{false};
  double pump_flow_m3_s{0.0};
  std::int64_t pump_stamp_ns{0};
  std::uint8_t pump_fault_bits{0};
  bool pump_reports_timeout{false};     // the report carries the pump's command timeout (checked)
  std::uint32_t pump_command_timeout_ms{0};  // it (0: none)
  // The driver.
  bool driver_available{true};
  bool bus_babbling{false};
  bool foreign_commander{false};
};

struct SupervisorOutput {
  ControlOutput law{};
  DiagnosisOutput diagnosis{};
  SafetyDecision decision{};
  bool pump_status_fresh{false};  // seen, and no older than the sensor timeout
};

class Supervisor {
 public:
  // `pump_timeout_ns`: how long the pump holds its last command when no
  // other arrives (plant.pump_timeout_ms; the pump's own fail-safe).
  Supervisor(TankController& controller, Diagnoser& diagnoser, SafetyLayer& safety, PumpStatusMode pump_status,
             std::int64_t pump_timeout_ns = std::numeric_limits<std::int64_t>::max()) noexcept
      : controller_(controller),
        diagnoser_(diagnoser),
        safety_(safety),
        pump_status_(pump_status),
        pump_timeout_ns_(pump_timeout_ns) {}

  PumpStatusMode pump_status_mode() const noexcept { return pump_status_; }

  SupervisorOutput step(const SupervisorInput& in) noexcept {
    SupervisorOutput o;
    now_ns_ = in.now_ns;
    const std::int64_t timeout_ns = safety_.params().sensor_timeout_ns;
    // The law sees a level only when the sensor vouches for it; otherwise NaN,
    // which its guard turns into u = 0 (the safety layer forces 0 anyway).
    const bool usable = in.have_sample && in.sample_valid && std::isfinite(in.level_m);
    const bool fresh = usable && in.new_sample && in.now_ns - in.sample_stamp_ns <= timeout_ns;
    o.law = controller_.step(usable ? in.level_m : std::numeric_limits<double>::quiet_NaN(), in.elapsed_cycles,
                             fresh);

    const bool status_fresh = pump_status_ != PumpStatusMode::absent && in.pump_status_seen &&
                              in.now_ns - in.pump_stamp_ns <= timeout_ns;
    o.pump_status_fresh = status_fresh;
    DiagnosisInput d;
    d.t_s = static_cast<double>(in.now_ns) * 1e-9;
    d.fresh_level = fresh;
    d.level_m = usable ? in.level_m : std::numeric_limits<double>::quiet_NaN();
    d.level_delayed_m = o.law.xd_m;
    d.commanded_flow_m3_s = applied_flow_m3_s_;
    d.flow_fresh = status_fresh;
    d.reported_flow_m3_s = in.pump_flow_m3_s;
    d.lumped_fault = o.law.fault_detected;
    d.lumped_lost_flow_m3_s = o.law.fault_flow_m3_s;
    d.setpoint_m = o.law.xref_m;
    o.diagnosis = diagnoser_.step(d);

    SafetyInput s;
    s.now_ns = in.now_ns;
    s.level_m = in.level_m;
    s.sample_stamp_ns = in.sample_stamp_ns;
    s.sample_valid = in.sample_valid;
    s.have_sample = in.have_sample;
    s.new_sample = in.new_sample;
    s.driver_available = in.driver_available;
    s.bus_babbling = in.bus_babbling;
    s.foreign_commander = in.foreign_commander;
    s.requested_flow_m3_s = o.law.u;
    s.sensor_verdict = o.diagnosis.sensor;
    s.pump_reported_fault = status_fresh && in.pump_fault_bits != 0U;
    s.pump_status_missing = pump_status_ == PumpStatusMode::required && !status_fresh;
    // Judged on every fresh report, so a pump whose timeout changes is judged anew.
    s.pump_timeout_too_long = status_fresh && in.pump_reports_timeout &&
                              (in.pump_command_timeout_ms == 0 || in.pump_command_timeout_ms > kMaxPumpCommandTimeoutMs);
    s.fault_stop = o.diagnosis.stop_requested;
    s.accommodation_limit = o.diagnosis.accommodation_limit;
    s.accommodation_impossible = o.diagnosis.accommodation_impossible;
    o.decision = safety_.step(s);
    return o;
  }

  // What reached the pump for the latest step's decision: `sent` false when
  // the command could not be sent (the interface is down, the queue full).
  // Then the pump holds the last one that was sent, until its own timeout
  // after it: from then on it delivers 0, and so the law and the diagnosis
  // are told, or an outage longer than the timeout would look like a lost
  // flow once the bus is back.
  void sent(double flow_m3_s, bool sent) noexcept {
    if (sent) {
      applied_flow_m3_s_ = std::isfinite(flow_m3_s) ? flow_m3_s : 0.0;
      last_sent_ns_ = now_ns_;
    } else if (now_ns_ - last_sent_ns_ > pump_timeout_ns_) {
      applied_flow_m3_s_ = 0.0;
    }
    controller_.record_applied(applied_flow_m3_s_);
  }
  double applied_flow_m3_s() const noexcept { return applied_flow_m3_s_; }

  // The operator's acknowledgement: the safety layer's latch and the
  // diagnosis's verdicts are released. False when nothing was latched.
  bool acknowledge() noexcept {
    const bool released = safety_.acknowledge();
    diagnoser_.acknowledge();
    return released;
  }

 private:
  TankController& controller_;
  Diagnoser& diagnoser_;
  SafetyLayer& safety_;
  PumpStatusMode pump_status_;
  std::int64_t pump_timeout_ns_;
  double applied_flow_m3_s_{0.0};
  std::int64_t now_ns_{0};       // the latest step's time
  std::int64_t last_sent_ns_{0}; // when the last command was sent (before any: the flow is 0 anyway)
};

}  // namespace tank::control
