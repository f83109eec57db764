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

}  // namespace tank::hil
