// The simulated rig: the tank of the paper with its faults (eq. 40, extended
// with the additive actuator fault F and an optional input transport delay).
//
//   x' = f(xd) + alpha ((q_tau + F)(1 + A(xd)) - S_o2 sqrt(2 g0 x)) / S
//
// q = clamp(u, 0, q_max) is what the pump is told; the pump faults replace it
// before the pipe (pump_output_m3_s, faults.hpp: pump_dead, pump_stuck,
// pump_alarm), and q_tau = q(t - tau) is that flow after the pipe. The
// pump's own faults (alpha on its flow, F) act at the pump, where its flow
// report sees them: the pipe carries alpha (q + F) and the tank gets it tau
// later. Without a pipe this is eq. 40 exactly; with one, a loss of
// effectiveness starts and ends at the tank tau after it does at the pump. The
// level never goes below 0, and the inflow (q + F) never below 0 (a fault can
// starve the pump, not reverse it). Explicit Euler at a fixed step; a step
// allocates nothing.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "tank/config/config.hpp"
#include "tank/control/delay_line.hpp"
#include "tank/control/tank_model.hpp"
#include "tank/hil/faults.hpp"

namespace tank::hil {

struct PlantParams {
  control::TankModelParams tank{};
  double delay_s{2.0};          // d
  double input_delay_s{0.0};    // tau
  double step_s{1.0e-3};        // h
  double x0_m{0.0};             // x(0), and x on [-d, 0]
  double pump_max_m3_s{2.0e-4}; // q_max
};

PlantParams plant_params_from(const config::Config& c);

// The water's state at an instant, for a plant that goes on where another
// stopped (a restarted rig node): the level over [t - d, t] and the pipe's
// contents over [t - tau, t], one entry per step, oldest first.
struct PlantState {
  std::vector<double> level_history_m;                  // the last is x(t)
  std::vector<std::array<double, 2>> pipe_history_m3_s;  // [what the pump was to pump, its output]
};

class Plant {
 public:
  // Throws std::invalid_argument for an invalid parameter.
  explicit Plant(const PlantParams& p);

  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;
  Plant(Plant&&) = default;
  Plant& operator=(Plant&&) = default;

  // Advances by one step with pump command `u_m3_s` under `faults`. Inline:
  // it is the inner loop of tank-sim.
  void step(double u_m3_s, const FaultState& faults) noexcept {
    // A non-finite command is treated as the pump's safe state (off).
    const double q_cmd = std::isfinite(u_m3_s) ? std::clamp(u_m3_s, 0.0, p_.pump_max_m3_s) : 0.0;
    pump_m3_s_ = pump_output_m3_s(q_cmd, faults);
    const double output_m3_s = faults.alpha * std::max(pump_m3_s_ + faults.additive_m3_s, 0.0);
    const control::Vec<2> arriving = flow_history_.push(control::Vec<2>{pump_m3_s_, output_m3_s});
    q_m3_s_ = arriving(0);
    xdot_m_s_ = rate_from_output_m3_s(x_m_, xd_m_, arriving(1), faults);
    x_m_ = std::max(x_m_ + p_.step_s * xdot_m_s_, 0.0);
    ++steps_;
    t_s_ = static_cast<double>(steps_) * p_.step_s;
    // x(t - d) for the next step, computed as x(t) enters the history.
    xd_m_ = level_history_.push(control::Vec<1>{x_m_})(0);
  }

  // The water's state now (allocates: not for the step loop).
  PlantState state() const;
  // Takes up the water's state of another plant with the same d, tau and h
  // (throws std::invalid_argument naming the history whose size differs, or
  // a level that is negative or not finite). Plant time is not changed.
  void resume(const PlantState& s);
  // The water goes on for `duration_s` with the pump off and no fault, as a
  // tank does while its node is down: the level drains (eq. 40 with q = 0)
  // and what was in the pipe still arrives. Plant time does not advance (it
  // is the node's time). A duration <= 0 or not finite does nothing.
  void coast(double duration_s) noexcept;

  double level_m() const noexcept { return x_m_; }
  double delayed_level_m() const noexcept { return xd_m_; }  // x(t - d) used by the last step
  double delivered_flow_m3_s() const noexcept { return q_m3_s_; }  // q(t - tau) of the last step
  // What the pump put into the pipe in the last step (the command after the
  // pump faults; PumpModel::report's input).
  double pump_flow_m3_s() const noexcept { return pump_m3_s_; }
  double last_rate_m_s() const noexcept { return xdot_m_s_; }       // x' of the last step
  double time_s() const noexcept { return t_s_; }
  const PlantParams& params() const noexcept { return p_; }
  const control::TankModel& model() const noexcept { return model_; }

  // Rate of change for a given state with the flow `q_m3_s` arriving under
  // `faults` at the same instant, exposed for tests (eq. 40 with F).
  double rate_m_s(double x_m, double xd_m, double q_m3_s, const FaultState& faults) const noexcept {
    return rate_from_output_m3_s(x_m, xd_m, faults.alpha * std::max(q_m3_s + faults.additive_m3_s, 0.0), faults);
  }
  // The same with the pump's output (alpha (q + F), the pump's faults
  // applied where it pumped) arriving now.
  double rate_from_output_m3_s(double x_m, double xd_m, double output_m3_s, const FaultState& faults) const noexcept {
    const double leak_m3_s = faults.leak_area_m2 > 0.0 ? model_.orifice_flow_m3_s(faults.leak_area_m2, x_m) : 0.0;
    return model_.f(xd_m) + inv_area_m2_ * (output_m3_s * (1.0 + model_.inlet_gain(xd_m)) - faults.alpha * leak_m3_s);
  }

 private:
  PlantParams p_;
  control::TankModel model_;
  std::vector<control::Vec<1>> level_storage_;
  std::vector<control::Vec<2>> flow_storage_;  // [what the pump was to pump, its output] per step
  control::DelayLine<1> level_history_;
  control::DelayLine<2> flow_history_;
  double inv_area_m2_;  // 1/S: a multiply instead of a divide on the step's critical path
  double x_m_{0.0};
  double xd_m_{0.0};
  double q_m3_s_{0.0};
  double pump_m3_s_{0.0};
  double xdot_m_s_{0.0};
  double t_s_{0.0};
  std::uint64_t steps_{0};
};

}  // namespace tank::hil
