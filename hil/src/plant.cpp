#include "tank/hil/plant.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace tank::hil {

namespace {
const PlantParams& validated(const PlantParams& p) {
  auto require = [](bool ok, const char* what, double v) {
    if (!ok) throw std::invalid_argument(std::string("plant: ") + what + ", got " + std::to_string(v));
  };
  require(std::isfinite(p.tank.tank_area_m2) && p.tank.tank_area_m2 > 0.0, "tank_area_m2 must be > 0",
          p.tank.tank_area_m2);
  require(std::isfinite(p.step_s) && p.step_s > 0.0, "step_s must be > 0", p.step_s);
  require(std::isfinite(p.x0_m) && p.x0_m >= 0.0, "x0_m must be >= 0", p.x0_m);
  require(std::isfinite(p.pump_max_m3_s) && p.pump_max_m3_s > 0.0, "pump_max_m3_s must be > 0", p.pump_max_m3_s);
  return p;
}
}  // namespace

PlantParams plant_params_from(const config::Config& c) {
  PlantParams p;
  p.tank = c.model.tank;
  p.delay_s = c.model.delay_s;
  p.input_delay_s = c.sim.input_delay_s;
  p.step_s = c.sim.step_s;
  p.x0_m = c.sim.x0_m;
  p.pump_max_m3_s = c.control.pump_max_m3_s;
  return p;
}

FaultState FaultSchedule::at(double t_s) const noexcept {
  FaultState s;
  for (const auto& f : faults_) {
    if (!f.active_at(t_s)) continue;
    s.active |= fault_bit(f.type);
    switch (f.type) {
      case config::FaultType::loss_of_effectiveness: s.alpha *= f.alpha; break;
      case config::FaultType::leak: s.leak_area_m2 += f.area_m2; break;
      case config::FaultType::additive:
        s.additive_m3_s += f.period_s > 0.0
                               ? f.amplitude_m3_s * std::sin(2.0 * std::numbers::pi * (t_s - f.start_s) / f.period_s)
                               : f.amplitude_m3_s;
        break;
    }
  }
  return s;
}

Plant::Plant(const PlantParams& p)
    : p_(validated(p)),
      model_(p.tank),
      level_storage_(control::DelayLine<1>::required_capacity(p.delay_s, p.step_s)),
      flow_storage_(control::DelayLine<1>::required_capacity(p.input_delay_s, p.step_s)),
      level_history_(level_storage_, p.delay_s, p.step_s),
      flow_history_(flow_storage_, p.input_delay_s, p.step_s),
      x_m_(p.x0_m),
      xd_m_(p.x0_m) {
  // phi: the level was x0 on [-d, 0], and the pump was off before t = 0.
  level_history_.push(control::Vec<1>{p.x0_m});
  flow_history_.push(control::Vec<1>{0.0});
}

double Plant::rate_m_s(double x_m, double xd_m, double q_m3_s, const FaultState& faults) const noexcept {
  const double inflow_m3_s = std::max(q_m3_s + faults.additive_m3_s, 0.0) * (1.0 + model_.inlet_gain(xd_m));
  const double leak_m3_s = faults.leak_area_m2 > 0.0 ? model_.orifice_flow_m3_s(faults.leak_area_m2, x_m) : 0.0;
  return model_.f(xd_m) + faults.alpha * (inflow_m3_s - leak_m3_s) / p_.tank.tank_area_m2;
}

void Plant::step(double u_m3_s, const FaultState& faults) noexcept {
  // A non-finite command is treated as the pump's safe state (off).
  const double q_cmd = std::isfinite(u_m3_s) ? std::clamp(u_m3_s, 0.0, p_.pump_max_m3_s) : 0.0;
  // The delay lines hold x(t_k) and q(t_k) with the newest pushed last;
  // x(t_k - d) was computed when x(t_k) was pushed.
  q_m3_s_ = flow_history_.push(control::Vec<1>{q_cmd})(0);
  xdot_m_s_ = rate_m_s(x_m_, xd_m_, q_m3_s_, faults);
  x_m_ = std::max(x_m_ + p_.step_s * xdot_m_s_, 0.0);
  ++steps_;
  t_s_ = static_cast<double>(steps_) * p_.step_s;
  xd_m_ = level_history_.push(control::Vec<1>{x_m_})(0);
}

}  // namespace tank::hil
