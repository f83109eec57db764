// Faster-than-real-time closed loop: the plant (hil/plant.hpp) under the
// control core's controller, at the plant's fixed step, in simulated time.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "tank/config/config.hpp"
#include "tank/config/supervision.hpp"
#include "tank/control/controller.hpp"
#include "tank/control/diagnosis.hpp"
#include "tank/control/safety.hpp"
#include "tank/control/supervisor.hpp"
#include "tank/experiment/schedule_player.hpp"
#include "tank/hil/plant.hpp"
#include "tank/hil/pump_model.hpp"
#include "tank/hil/sensor_model.hpp"

namespace tank::hil {

// One step of the closed loop, at time t (before the plant advances).
struct SimSample {
  double t_s{0.0};
  double x_m{0.0};       // true level
  double xd_m{0.0};      // true x(t - d)
  double xref_m{0.0};
  double measured_m{0.0};  // what the controller saw (x + noise)
  control::ControlOutput control{};
  control::SafetyDecision decision{};     // the safety layer's: decision.flow_m3_s is what the pump was told
  control::DiagnosisOutput diagnosis{};
  double q_m3_s{0.0};    // delivered by the pump, q(t - tau)
  double alpha{1.0};
  double xdot_m_s{0.0};  // true rate of change over this step
  FaultMask faults{0};
  // The pump's report of this step (PumpModel): its delivered flow as it
  // reports it (bias, noise), NaN when the pump does not report
  // (plant.pump_reports_flow false), and its own fault bits.
  bool pump_reports{true};
  double pump_reported_m3_s{std::numeric_limits<double>::quiet_NaN()};
  std::uint8_t pump_fault_bits{0};
};

struct Metrics {
  double iae{0.0};  // integral of |e| dt [m s]
  double ise{0.0};  // integral of e^2 dt [m^2 s]
  // max |e| and the integral of |e| dt from the first fault's start to 30 s
  // after the last fault's end (the fault window); NaN when the scenario has
  // no faults.
  double max_abs_error_fault_m{std::numeric_limits<double>::quiet_NaN()};
  double iae_fault_m_s{std::numeric_limits<double>::quiet_NaN()};
  // max(x - x_ref, 0) before the first fault (the whole run without faults):
  // the rise's overshoot
  double overshoot_m{0.0};
  // first time the controller's fault detector reports a fault; NaN when never
  double fault_detected_s{std::numeric_limits<double>::quiet_NaN()};
  double steady_state_error_m{0.0};  // mean |e| over the last 10 s (or last 10 % if shorter)
  // first time x reaches x0 + 0.9 (x_ref - x0); NaN when it never does
  double rise_time_90_s{std::numeric_limits<double>::quiet_NaN()};
  std::uint64_t steps{0};
  std::uint64_t saturated_steps{0};
  std::uint64_t non_finite_steps{0};
  // The supervision (safety layer and diagnosis), as tankd's loop runs it.
  // The first class the diagnosis isolated at or after the first fault's
  // start, and when (NaN: none); the true level's maximum and the first
  // time the safety layer forced flow 0, both from the first fault's start.
  control::FaultClass fault_class{control::FaultClass::none};
  double fault_isolated_s{std::numeric_limits<double>::quiet_NaN()};
  double max_level_after_fault_m{std::numeric_limits<double>::quiet_NaN()};
  double safe_after_fault_s{std::numeric_limits<double>::quiet_NaN()};
  // Every fault state the safety layer entered and every class the diagnosis
  // isolated, at any time (a fault-free run: none of either), one bit per value.
  std::uint32_t fault_states_seen{0};
  std::uint32_t classes_seen{0};
};

// Accumulates Metrics sample by sample; no allocation.
class MetricsAccumulator {
 public:
  MetricsAccumulator(const config::Scenario& scenario, double x0_m, double step_s);
  void add(double t_s, double x_m, double xref_m, const control::ControlOutput& out) noexcept {
    const double e = xref_m - x_m;
    const double abs_e = std::fabs(e);
    m_.iae += abs_e * step_s_;
    m_.ise += e * e * step_s_;
    if (t_s >= fault_from_s_ && t_s <= fault_to_s_) {
      m_.max_abs_error_fault_m = std::max(m_.max_abs_error_fault_m, abs_e);
      m_.iae_fault_m_s += abs_e * step_s_;
    }
    if (t_s < fault_from_s_) m_.overshoot_m = std::max(m_.overshoot_m, x_m - xref_m);
    if (out.fault_detected && std::isnan(m_.fault_detected_s)) m_.fault_detected_s = t_s;
    if (t_s >= steady_from_s_) {
      steady_sum_ += abs_e;
      ++steady_n_;
    }
    if (!rise_seen_) {
      const double target = x0_m_ + 0.9 * (xref_m - x0_m_);
      const bool reached = xref_m >= x0_m_ ? x_m >= target : x_m <= target;
      if (reached) {
        rise_seen_ = true;
        m_.rise_time_90_s = t_s;
      }
    }
    ++m_.steps;
    if (out.saturated()) ++m_.saturated_steps;
    if (out.status == control::ControlStatus::non_finite_input || out.status == control::ControlStatus::non_finite_output) {
      ++m_.non_finite_steps;
    }
  }
  // The supervision's part of the same step.
  void add_supervision(double t_s, double x_m, const control::SafetyDecision& d,
                       const control::DiagnosisOutput& diag) noexcept {
    if (control::is_fault(d.state)) m_.fault_states_seen |= 1U << static_cast<unsigned>(d.state);
    if (diag.fault_class != control::FaultClass::none) m_.classes_seen |= 1U << static_cast<unsigned>(diag.fault_class);
    if (t_s < fault_from_s_) return;
    m_.max_level_after_fault_m = std::isnan(m_.max_level_after_fault_m) ? x_m : std::max(m_.max_level_after_fault_m, x_m);
    if (d.safe && std::isnan(m_.safe_after_fault_s)) m_.safe_after_fault_s = t_s;
    if (diag.fault_class != control::FaultClass::none && m_.fault_class == control::FaultClass::none) {
      m_.fault_class = diag.fault_class;
      m_.fault_isolated_s = t_s;
    }
  }
  Metrics result() const noexcept;

 private:
  double step_s_;
  double x0_m_;
  double fault_from_s_;
  double fault_to_s_;
  double steady_from_s_;
  bool rise_seen_{false};
  double steady_sum_{0.0};
  std::uint64_t steady_n_{0};
  Metrics m_{};
};

class Simulator {
 public:
  // Throws std::invalid_argument for parameters the plant or controller reject.
  // An experiment's schedule (setpoint profile, law switches) is played on
  // the simulated clock, as tankd's loop plays it on the monotonic one; an
  // empty one leaves the config's setpoint and law in effect throughout.
  Simulator(const config::Config& config, const config::Scenario& scenario,
            const config::Experiment& experiment = config::Experiment{});

  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  std::uint64_t total_steps() const noexcept { return total_steps_; }

  // Advances the closed loop by one step and returns what happened in it.
  SimSample step() noexcept {
    SimSample s;
    s.t_s = static_cast<double>(k_) * step_s_;
    s.x_m = plant_.level_m();
    s.xd_m = plant_.delayed_level_m();
    const FaultState faults = schedule_.at(s.t_s);
    // The supervised cycle of tankd's loop: a missing, invalid or NaN sample
    // reaches the law as NaN (its guard commands 0), and the safety layer
    // decides what the pump is told.
    const SensorReading reading = sensor_.sample(s.x_m, faults);
    const std::int64_t now_ns = static_cast<std::int64_t>(k_) * step_ns_;
    if (!experiment_.empty()) {
      const experiment::SchedulePlayer::Now due = player_.at(s.t_s);
      if (due.setpoint_m != controller_.params().setpoint_m) controller_.set_setpoint(due.setpoint_m);
      if (due.mode != controller_.params().mode) controller_.set_mode(due.mode);
    }
    control::SupervisorInput in;
    in.now_ns = now_ns;
    if (reading.present) {
      have_sample_ = true;
      sample_stamp_ns_ = now_ns;
      sample_valid_ = reading.valid;
      sample_m_ = reading.value_m();
    }
    in.have_sample = have_sample_;
    in.new_sample = reading.present;
    in.level_m = sample_m_;
    in.sample_stamp_ns = sample_stamp_ns_;
    in.sample_valid = sample_valid_;
    // The pump's report of the previous step's command (the one it executed).
    in.pump_status_seen = pump_.reports() && k_ > 0;
    in.pump_flow_m3_s = last_report_.reported_m3_s;
    in.pump_stamp_ns = now_ns;
    in.pump_fault_bits = last_report_.fault_bits;
    const control::SupervisorOutput sup = supervisor_.step(in);
    s.measured_m = reading.usable() ? reading.level_m : std::numeric_limits<double>::quiet_NaN();
    s.control = sup.law;
    s.decision = sup.decision;
    s.diagnosis = sup.diagnosis;
    s.xref_m = s.control.xref_m;
    plant_.step(sup.decision.flow_m3_s, faults);
    supervisor_.sent(sup.decision.flow_m3_s, true);
    s.q_m3_s = plant_.delivered_flow_m3_s();
    s.alpha = faults.alpha;
    s.xdot_m_s = plant_.last_rate_m_s();
    s.faults = faults.active;
    s.pump_reports = pump_.reports();
    if (s.pump_reports) {
      last_report_ = pump_.report(plant_.pump_flow_m3_s(), faults);
      s.pump_reported_m3_s = last_report_.reported_m3_s;
      s.pump_fault_bits = last_report_.fault_bits;
    }
    metrics_.add(s.t_s, s.x_m, s.xref_m, s.control);
    metrics_.add_supervision(s.t_s, s.x_m, s.decision, s.diagnosis);
    ++k_;
    return s;
  }

  bool done() const noexcept { return k_ >= total_steps_; }
  Metrics metrics() const noexcept { return metrics_.result(); }

  // Runs the rest of the scenario, calling observer(const SimSample&) every step.
  template <class Observer>
  Metrics run(Observer&& observer) {
    while (!done()) observer(static_cast<const SimSample&>(step()));
    return metrics();
  }

  // flatten: the whole step inlines into this loop, so the state stays in
  // registers across steps (150 s scenario: 3.97 ms without, 2.49 ms with).
  [[gnu::flatten]] Metrics run() {
    while (!done()) step();
    return metrics();
  }

  control::TankController& controller() noexcept { return controller_; }
  control::Supervisor& supervisor() noexcept { return supervisor_; }
  const control::Diagnoser& diagnoser() const noexcept { return diagnoser_; }
  const Plant& plant() const noexcept { return plant_; }

 private:
  config::Config config_;
  config::Scenario scenario_;
  config::Experiment experiment_;
  experiment::SchedulePlayer player_;
  Plant plant_;
  FaultSchedule schedule_;
  std::vector<control::Vec<1>> history_storage_;
  control::TankController controller_;
  control::SafetyLayer safety_;
  control::DiagnosisParams diagnosis_params_;
  std::vector<control::Vec<1>> diagnosis_flow_;
  std::vector<control::Vec<1>> diagnosis_twin_;
  control::Diagnoser diagnoser_;
  control::Supervisor supervisor_;
  SensorModel sensor_;
  PumpModel pump_;
  std::uint64_t total_steps_;
  double step_s_;
  std::int64_t step_ns_;
  bool have_sample_{false};
  bool sample_valid_{false};
  double sample_m_{0.0};
  std::int64_t sample_stamp_ns_{0};
  PumpReport last_report_{};
  std::uint64_t k_{0};
  MetricsAccumulator metrics_;
};

}  // namespace tank::hil
