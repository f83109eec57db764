#include "tank/config/supervision.hpp"

#include <cmath>
#include <cstdint>

namespace tank::config {

control::SafetyParams safety_params_from(const Config& c) {
  control::SafetyParams p;
  p.pump_max_m3_s = c.control.pump_max_m3_s;
  p.level_high_high_m = c.safety.level_high_high_m;
  p.sensor_timeout_ns = static_cast<std::int64_t>(std::llround(c.safety.sensor_timeout_ms * 1e6));
  p.recovery_samples = c.safety.recovery_samples;
  return p;
}

control::DiagnosisParams diagnosis_params_from(const Config& c, double step_s, control::PumpStatusMode pump_status) {
  control::DiagnosisParams p;
  p.rig = c.diagnosis;
  p.rig.pump_status = pump_status;
  p.design_noise_m = c.control.active.sensor_noise_m;
  p.step_s = step_s;
  p.delay_s = c.model.delay_s;
  p.input_delay_s = c.control.input_delay_s;
  p.pump_max_m3_s = c.control.pump_max_m3_s;
  p.level_high_high_m = c.safety.level_high_high_m;
  p.resync_gap_s = c.safety.sensor_timeout_ms * 1e-3;
  return p;
}

}  // namespace tank::config
