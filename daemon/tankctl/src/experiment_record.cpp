#include "experiment_record.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string_view>
#include <utility>

#include "tank/control/control_mode.hpp"
#include "tank/experiment/run_folder.hpp"

namespace tank::tankctl {

namespace {

using nlohmann::json;

double number_or_nan(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : std::numeric_limits<double>::quiet_NaN();
}

// The fault types named in a telemetry list (`faults`, `experiment.emulated`);
// other names (a safety state's) are not fault types and add nothing.
config::FaultMask fault_types_named(const json& names) {
  config::FaultMask mask = 0;
  if (!names.is_array()) return mask;
  for (const json& n : names) {
    if (!n.is_string()) continue;
    const std::string& name = n.get_ref<const std::string&>();
    for (std::size_t i = 0; i < config::kFaultTypeCount; ++i) {
      const auto t = static_cast<config::FaultType>(i);
      if (name == config::to_string(t)) mask |= config::fault_bit(t);
    }
  }
  return mask;
}

}  // namespace

ExperimentRecord::ExperimentRecord(const json& reply, const std::string& experiment_path, std::string experiment_text,
                                   std::int64_t started_wall_ns)
    : experiment_path_(experiment_path), experiment_text_(std::move(experiment_text)), started_wall_ns_(started_wall_ns) {
  const auto cfg = reply.find("config");
  if (cfg == reply.end() || !cfg->is_object()) {
    throw config::ConfigError({"tankd's experiment_start reply has no config object (is tankd older than tankctl?)"});
  }
  config_source_ = reply.value("config_source", std::string("tankd.json"));
  config_text_ = cfg->dump(2) + "\n";
  run_ = config::parse_experiment(config_text_, config_source_, experiment_text_, experiment_path_);
  if (run_.scenario.name.empty()) run_.scenario.name = reply.value("name", std::string("experiment"));
  driver_ = (*cfg)["driver"].value("type", std::string("unknown"));
  // The lines come at telemetry.rate_hz at most, one per loop cycle at least
  // apart: the first line's weight in the integrals.
  const double loop_s = run_.config.loop.period_ms * 1e-3;
  const double line_s = run_.config.telemetry.rate_hz > 0.0 ? 1.0 / run_.config.telemetry.rate_hz : loop_s;
  metrics_.emplace(run_.scenario, run_.experiment, run_.config.control.setpoint_m, std::max(loop_s, line_s));
}

void ExperimentRecord::add(const json& line) {
  const json& e = line["experiment"];
  const double t_s = number_or_nan(e, "t_s");
  if (!std::isfinite(t_s)) return;
  const std::uint64_t cycle = line.value("cycle", std::uint64_t{0});
  if (!first_cycle_) first_cycle_ = cycle;
  experiment::RunSample s;
  s.cycle = cycle - *first_cycle_;
  s.t_s = t_s;
  // The reading the law used (an emulated sensor fault's offset in it), as
  // the twin's metrics take the controller's reading.
  s.level_m = number_or_nan(line, "level_m");
  s.setpoint_m = number_or_nan(line, "setpoint_m");
  const std::string law = line.value("law", std::string());
  for (const control::ControlStatusInfo& st : control::kControlStatuses) s.saturated |= st.saturated && st.name == law;
  // Took effect: emulated by tankd this cycle, or played by the sim plant
  // (its faults as ground truth in `faults`).
  const config::FaultMask active = fault_types_named(e.value("emulated", json::array())) |
                                   fault_types_named(line.value("faults", json::array()));
  s.faults = experiment::effective_faults(run_.scenario.faults, t_s, active);
  metrics_->add(s);
}

std::vector<std::string> ExperimentRecord::write(const std::string& dir, const std::string& ended,
                                                 const std::string& ended_how, std::int64_t ended_wall_ns) const {
  experiment::RunInfo info;
  info.runner = "tankd";
  info.driver = driver_;
  info.config_path = config_source_;
  info.config_text = config_text_;
  info.experiment_path = experiment_path_;
  info.experiment_text = experiment_text_;
  info.law = control::to_string(run_.config.control.mode);
  info.tau_hat_s = run_.config.control.input_delay_s;
  info.period_s = run_.config.loop.period_ms * 1e-3;
  info.started_wall_ns = started_wall_ns_;
  info.ended_wall_ns = ended_wall_ns;
  const experiment::RunCopies copies = experiment::run_copies(config_source_, experiment_path_);
  info.rerun = {"tankctl", "experiment", "run", copies.experiment.string()};
  if (ended != "completed") info.failures.push_back("the experiment did not complete: " + ended_how);
  return experiment::write_run_folder(dir, run_.scenario, metrics_->result(), info);
}

}  // namespace tank::tankctl
