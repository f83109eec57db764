// The parameters of the supervised cycle (tank/control/supervisor.hpp) from a
// configuration: the safety layer's and the diagnosis's. tankd's loop and
// tank-sim's closed loop both take them from here, so they judge alike.
#pragma once

#include "tank/config/config.hpp"
#include "tank/control/diagnosis.hpp"
#include "tank/control/safety.hpp"

namespace tank::config {

control::SafetyParams safety_params_from(const Config& c);

// `step_s`: the cycle's period (loop.period_ms, or sim.step_s offline);
// `pump_status`: whether the rig's pump reports its flow (the driver says).
control::DiagnosisParams diagnosis_params_from(const Config& c, double step_s, control::PumpStatusMode pump_status);

}  // namespace tank::config
