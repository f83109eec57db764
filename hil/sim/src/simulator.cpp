#include "tank/hil/simulator.hpp"

#include <algorithm>
#include <cmath>

namespace tank::hil {

MetricsAccumulator::MetricsAccumulator(const config::Scenario& scenario, double x0_m, double step_s)
    : step_s_(step_s), x0_m_(x0_m) {
  fault_from_s_ = std::numeric_limits<double>::infinity();
  fault_to_s_ = -std::numeric_limits<double>::infinity();
  for (const auto& f : scenario.faults) {
    fault_from_s_ = std::min(fault_from_s_, f.start_s);
    fault_to_s_ = std::max(fault_to_s_, f.end_s + 30.0);
  }
  if (!scenario.faults.empty()) {
    m_.max_abs_error_fault_m = 0.0;
    m_.iae_fault_m_s = 0.0;
  }
  const double window_s = std::min(10.0, 0.1 * scenario.duration_s);
  steady_from_s_ = scenario.duration_s - window_s;
}

Metrics MetricsAccumulator::result() const noexcept {
  Metrics m = m_;
  m.steady_state_error_m = steady_n_ > 0 ? steady_sum_ / static_cast<double>(steady_n_) : 0.0;
  return m;
}

Simulator::Simulator(const config::Config& config, const config::Scenario& scenario,
                     const config::Experiment& experiment)
    : config_(config),
      scenario_(scenario),
      experiment_(experiment),
      player_(experiment_, config.control.setpoint_m, config.control.mode),
      plant_(plant_params_from(config)),
      schedule_(scenario.faults),
      history_storage_(
          control::TankController::storage_capacity(config.control, config.model.delay_s, config.sim.step_s)),
      controller_(control::TankModel(config.model.tank), config.control, history_storage_, config.model.delay_s,
                  config.sim.step_s),
      safety_(config::safety_params_from(config)),
      // The pump reports its flow exactly when plant.pump_reports_flow says, as the sim driver's.
      diagnosis_params_(config::diagnosis_params_from(config, config.sim.step_s,
                                                      config.plant.pump_reports_flow ? control::PumpStatusMode::required
                                                                                     : control::PumpStatusMode::absent)),
      diagnosis_flow_(control::Diagnoser::flow_storage(diagnosis_params_)),
      diagnosis_twin_(control::Diagnoser::twin_storage(diagnosis_params_)),
      diagnoser_(control::TankModel(config.model.tank), diagnosis_params_, diagnosis_flow_, diagnosis_twin_),
      supervisor_(controller_, diagnoser_, safety_, diagnosis_params_.rig.pump_status),
      sensor_(sensor_params_from(config)),
      pump_(pump_params_from(config)),
      total_steps_(static_cast<std::uint64_t>(std::llround(scenario.duration_s / config.sim.step_s))),
      step_s_(config.sim.step_s),
      step_ns_(std::llround(config.sim.step_s * 1e9)),
      metrics_(scenario, config.sim.x0_m, config.sim.step_s) {}

}  // namespace tank::hil
