#include "tank/hil/twin_run.hpp"

#include "tank/control/tank_model.hpp"
#include "tank/experiment/run_figure.hpp"
#include "tank/hil/csv.hpp"
#include "tank/sys/clock.hpp"

namespace tank::hil {

TwinRunResult run_twin(const config::ExperimentRun& run, const TwinRunInputs& inputs,
                       const std::optional<std::filesystem::path>& out_dir) {
  const std::int64_t started_wall_ns = sys::realtime_ns();
  Simulator sim(run.config, run.scenario, run.experiment);
  experiment::RunMetrics metrics(run.scenario, run.experiment, run.config.control.setpoint_m, run.config.sim.step_s);
  std::optional<CsvWriter> csv;
  if (out_dir) {
    std::error_code ec;
    std::filesystem::create_directories(*out_dir, ec);
    if (ec) throw std::runtime_error(out_dir->string() + ": cannot create: " + ec.message());
    csv.emplace((*out_dir / "samples.csv").string(), control::TankModel(run.config.model.tank));
  }
  if (inputs.samples_every == 0) throw std::invalid_argument("samples.csv: every 0th step");
  std::uint64_t cycle = 0;
  TwinRunResult result;
  result.metrics = sim.run([&](const SimSample& s) {
    experiment::RunSample r;
    r.cycle = cycle++;
    r.t_s = s.t_s;
    // The reading, as tankd's telemetry reports it on the rig (NaN when the
    // controller saw none): both runners judge the same quantity.
    r.level_m = s.measured_m;
    r.setpoint_m = s.xref_m;
    r.saturated = s.control.saturated();
    // The plant's faults active in this step (ground truth) that are the
    // experiment's: what took effect.
    r.faults = experiment::effective_faults(run.scenario.faults, s.t_s, s.faults);
    metrics.add(r);
    if (csv && r.cycle % inputs.samples_every == 0) csv->write(s);
  });
  if (csv) csv->close();
  result.run = metrics.result();

  experiment::RunInfo info;
  info.runner = "tank-sim";
  info.driver = "twin";
  info.config_path = inputs.config_path;
  info.config_text = inputs.config_text;
  info.experiment_path = inputs.experiment_path;
  info.experiment_text = inputs.experiment_text;
  info.law = control::to_string(run.config.control.mode);
  info.tau_hat_s = run.config.control.input_delay_s;
  info.period_s = run.config.sim.step_s;
  info.started_wall_ns = started_wall_ns;
  info.ended_wall_ns = sys::realtime_ns();
  if (out_dir) {
    const experiment::RunCopies copies = experiment::run_copies(inputs.config_path, inputs.experiment_path);
    info.rerun = {"tank-sim", "--config", copies.config.string(), "--experiment", copies.experiment.string()};
    if (inputs.mode_option) {
      info.rerun.push_back("--mode");
      info.rerun.push_back(*inputs.mode_option);
    }
    if (inputs.seed_option) {
      info.rerun.push_back("--seed");
      info.rerun.push_back(std::to_string(*inputs.seed_option));
    }
    info.rerun.push_back("--out-every");
    info.rerun.push_back(std::to_string(inputs.samples_every));
    result.failures = experiment::write_run_folder(*out_dir, run.scenario, result.run, info);
    experiment::write_folder_figure(*out_dir, run.scenario.name);
  } else {
    result.failures = experiment::run_failures(run.scenario, result.run, info);
  }
  return result;
}

}  // namespace tank::hil
