#include "tank/hil/plant.hpp"
#include "tank/hil/pump_model.hpp"
#include "tank/hil/sensor_model.hpp"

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
  // The plant's own model: model.* unless sim.plant_model says otherwise.
  const config::ModelConfig m = config::plant_model(c);
  PlantParams p;
  p.tank = m.tank;
  p.delay_s = m.delay_s;
  p.input_delay_s = c.sim.input_delay_s;
  p.step_s = c.sim.step_s;
  p.x0_m = c.sim.x0_m;
  p.pump_max_m3_s = c.control.pump_max_m3_s;
  return p;
}

SensorParams sensor_params_from(const config::Config& c) { return SensorParams{c.sim.sensor_noise_m, c.sim.seed}; }

PumpParams pump_params_from(const config::Config& c) {
  return PumpParams{c.sim.flow_noise_m3_s, c.sim.seed, c.plant.pump_reports_flow};
}

Plant::Plant(const PlantParams& p)
    : p_(validated(p)),
      model_(p.tank),
      level_storage_(control::DelayLine<1>::required_capacity(p.delay_s, p.step_s)),
      flow_storage_(control::DelayLine<2>::required_capacity(p.input_delay_s, p.step_s)),
      level_history_(level_storage_, p.delay_s, p.step_s),
      flow_history_(flow_storage_, p.input_delay_s, p.step_s),
      inv_area_m2_(1.0 / p.tank.tank_area_m2),
      x_m_(p.x0_m),
      xd_m_(p.x0_m) {
  // phi: the level was x0 on [-d, 0], and the pump was off before t = 0.
  level_history_.push(control::Vec<1>{p.x0_m});
  flow_history_.push(control::Vec<2>{0.0, 0.0});
}


PlantState Plant::state() const {
  PlantState s;
  const std::size_t n_level = level_history_.whole_steps() + 2U;
  const std::size_t n_pipe = flow_history_.whole_steps() + 2U;
  s.level_history_m.reserve(n_level);
  s.pipe_history_m3_s.reserve(n_pipe);
  for (std::size_t age = n_level; age-- > 0;) s.level_history_m.push_back(level_history_.at(age)(0));
  for (std::size_t age = n_pipe; age-- > 0;) {
    const control::Vec<2>& v = flow_history_.at(age);
    s.pipe_history_m3_s.push_back({v(0), v(1)});
  }
  return s;
}

void Plant::resume(const PlantState& s) {
  const std::size_t n_level = level_history_.whole_steps() + 2U;
  const std::size_t n_pipe = flow_history_.whole_steps() + 2U;
  auto require_size = [](std::size_t got, std::size_t want, const char* what, const char* why) {
    if (got != want) {
      throw std::invalid_argument(std::string("plant: ") + what + " has " + std::to_string(got) + " entries, this plant's " +
                                  why + " needs " + std::to_string(want));
    }
  };
  require_size(s.level_history_m.size(), n_level, "level_history_m", "delay_s / step_s");
  require_size(s.pipe_history_m3_s.size(), n_pipe, "pipe_history_m3_s", "input_delay_s / step_s");
  for (std::size_t i = 0; i < s.level_history_m.size(); ++i) {
    const double x = s.level_history_m[i];
    if (!std::isfinite(x) || x < 0.0) {
      throw std::invalid_argument("plant: level_history_m[" + std::to_string(i) + "] must be a level >= 0, got " +
                                  std::to_string(x));
    }
  }
  for (std::size_t i = 0; i < s.pipe_history_m3_s.size(); ++i) {
    for (const double q : s.pipe_history_m3_s[i]) {
      if (!std::isfinite(q) || q < 0.0) {
        throw std::invalid_argument("plant: pipe_history_m3_s[" + std::to_string(i) + "] must be flows >= 0, got " +
                                    std::to_string(q));
      }
    }
  }
  // Oldest first: the first push fills the line (phi), the rest take their own slots.
  level_history_.reset();
  for (const double x : s.level_history_m) level_history_.push(control::Vec<1>{x});
  flow_history_.reset();
  for (const auto& q : s.pipe_history_m3_s) flow_history_.push(control::Vec<2>{q[0], q[1]});
  x_m_ = s.level_history_m.back();
  xd_m_ = level_history_.delayed()(0);
  q_m3_s_ = flow_history_.delayed()(0);
  pump_m3_s_ = s.pipe_history_m3_s.back()[0];
  xdot_m_s_ = 0.0;
}

void Plant::coast(double duration_s) noexcept {
  if (!(duration_s > 0.0) || !std::isfinite(duration_s)) return;
  const auto n = static_cast<std::uint64_t>(std::llround(duration_s / p_.step_s));
  const std::uint64_t steps = steps_;
  const double t_s = t_s_;
  const FaultState none{};
  for (std::uint64_t i = 0; i < n; ++i) step(0.0, none);
  steps_ = steps;
  t_s_ = t_s;
}

}  // namespace tank::hil
