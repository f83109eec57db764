// tank-sim: runs one scenario or experiment on the simulated plant faster
// than real time and prints its metrics as one JSON object; an experiment can
// leave a run folder (twin_run.hpp).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <filesystem>
#include <optional>
#include <vector>
#include <string>

#include <CLI/CLI.hpp>

#include "tank/cli/conventions.hpp"
#include <nlohmann/json.hpp>

#include "tank/config/config.hpp"
#include "tank/control/controller.hpp"
#include "tank/hil/csv.hpp"
#include "tank/hil/simulator.hpp"
#include "tank/hil/twin_run.hpp"
#include "tank/experiment/run_compare.hpp"
#include "tank/sys/exit_codes.hpp"

namespace {
using namespace tank::sys;

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }
// Runs `body` (a run of the simulated loop), timing it into wall_s; an
// error of the run is printed and becomes its exit status (nothing: it ran).
template <class Body>
std::optional<int> timed_run(Body&& body, double& wall_s) {
  try {
    const auto t0 = std::chrono::steady_clock::now();
    body();
    wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return std::nullopt;
  } catch (const std::invalid_argument& e) {
    std::cerr << "tank-sim: " << e.what() << "\n";
    return kExitConfig;  // parameters the plant or the controller reject
  } catch (const std::runtime_error& e) {
    std::cerr << "tank-sim: " << e.what() << "\n";
    return kExitIo;  // an output file
  }
}

nlohmann::json metrics_json(const tank::config::Run& run, const tank::hil::Metrics& metrics, double wall_s) {
  nlohmann::json j;
  j["scenario"] = run.scenario.name;
  j["mode"] = tank::control::to_string(run.config.control.mode);
  j["iae"] = metrics.iae;
  j["ise"] = metrics.ise;
  j["max_abs_error_fault_m"] = number_or_null(metrics.max_abs_error_fault_m);
  j["iae_fault"] = number_or_null(metrics.iae_fault_m_s);
  j["overshoot_m"] = metrics.overshoot_m;
  j["steady_state_error_m"] = metrics.steady_state_error_m;
  j["rise_time_90_s"] = number_or_null(metrics.rise_time_90_s);
  j["steps"] = metrics.steps;
  j["saturated_steps"] = metrics.saturated_steps;
  j["saturated_s"] = static_cast<double>(metrics.saturated_steps) * run.config.sim.step_s;
  j["fault_detected_s"] = number_or_null(metrics.fault_detected_s);
  j["non_finite_steps"] = metrics.non_finite_steps;
  // The supervision: the first class isolated after the first fault's start.
  j["fault_class"] = tank::control::to_string(metrics.fault_class);
  j["fault_isolated_s"] = number_or_null(metrics.fault_isolated_s);
  j["max_level_after_fault_m"] = number_or_null(metrics.max_level_after_fault_m);
  j["safe_after_fault_s"] = number_or_null(metrics.safe_after_fault_s);
  nlohmann::json states = nlohmann::json::array();
  for (const auto& row : tank::control::kSafetyStates) {
    if ((metrics.fault_states_seen >> static_cast<unsigned>(row.value)) & 1U) states.push_back(row.name);
  }
  j["fault_states"] = states;
  nlohmann::json classes = nlohmann::json::array();
  for (const auto& row : tank::control::kFaultClasses) {
    if ((metrics.classes_seen >> static_cast<unsigned>(row.value)) & 1U) classes.push_back(row.name);
  }
  j["classes_seen"] = classes;
  j["wall_s"] = wall_s;
  return j;
}

// --experiment: the twin's run of an experiment file, its run folder with --out-dir.
struct ExperimentOptions {
  std::string config_path;
  std::string experiment_path;
  std::string mode;
  std::string out_dir;
  std::optional<unsigned> out_every;
  std::optional<std::uint64_t> seed;
  unsigned repeat{1};
};

// One run of the twin: its metrics line on stdout, its failures on stderr;
// true when it passed, nothing on an error (exit status in rc).
std::optional<bool> run_once(const tank::config::ExperimentRun& run, const tank::hil::TwinRunInputs& inputs,
                             const std::string& out_dir, int& rc) {
  tank::hil::TwinRunResult result;
  double wall_s = 0.0;
  if (const auto error = timed_run(
          [&] {
            result = tank::hil::run_twin(
                run, inputs, out_dir.empty() ? std::nullopt : std::optional<std::filesystem::path>(out_dir));
          },
          wall_s)) {
    rc = *error;
    return std::nullopt;
  }
  nlohmann::json j = metrics_json(run, result.metrics, wall_s);
  j["seed"] = run.config.sim.seed;
  j["result"] = result.failures.empty() ? "passed" : "failed";
  j["failures"] = result.failures;
  if (!out_dir.empty()) j["run_dir"] = out_dir;
  std::cout << j.dump() << "\n";
  for (const auto& f : result.failures) std::cerr << "tank-sim: " << f << "\n";
  return result.failures.empty();
}

int run_experiment(const ExperimentOptions& o) {
  const std::string& config_path = o.config_path;
  const std::string& experiment_path = o.experiment_path;
  const std::string& mode = o.mode;
  if (o.repeat > 1 && o.out_dir.empty()) {
    std::cerr << "tank-sim: --repeat " << o.repeat << " needs --out-dir (each run leaves its folder there)\n";
    return kExitUsage;
  }
  auto loaded = tank::config::load_experiment_reporting("tank-sim", config_path, experiment_path);
  if (!loaded) return kExitConfig;
  tank::config::ExperimentRun run = std::move(*loaded);
  if (!mode.empty()) {
    if (run.experiment.mode_count > 0) {
      std::cerr << "tank-sim: --mode " << mode << " and " << experiment_path
                << "'s mode schedule both set the law: drop one\n";
      return kExitUsage;
    }
    run.config.control.mode = *tank::control::control_mode_from(mode);
  }
  tank::hil::TwinRunInputs inputs;
  inputs.config_path = config_path;
  inputs.config_text = run.config_text;
  inputs.experiment_path = experiment_path;
  inputs.experiment_text = run.experiment_text;
  if (!mode.empty()) inputs.mode_option = mode;
  // samples.csv: by default at the loop's period, row for row with what
  // tankd's telemetry records of the same experiment on the rig.
  inputs.samples_every = o.out_every.value_or(static_cast<unsigned>(
      std::max(1L, std::lround(run.config.loop.period_ms * 1e-3 / run.config.sim.step_s))));
  // --repeat N: N runs whose noise differs (sim.seed, then seed + 1, ...),
  // each in OUT_DIR/run-K, then their metrics side by side with the mean and
  // the spread (OUT_DIR/repeat.md).
  const std::uint64_t first_seed = o.seed.value_or(run.config.sim.seed);
  std::vector<tank::experiment::RunFolder> folders;
  bool all_passed = true;
  for (unsigned k = 0; k < o.repeat; ++k) {
    tank::config::ExperimentRun this_run = run;
    tank::hil::TwinRunInputs this_inputs = inputs;
    std::string dir = o.out_dir;
    if (o.seed || o.repeat > 1) {
      this_run.config.sim.seed = first_seed + k;
      this_inputs.seed_option = this_run.config.sim.seed;
    }
    if (o.repeat > 1) dir = (std::filesystem::path(o.out_dir) / ("run-" + std::to_string(k + 1))).string();
    int rc = 0;
    const auto passed = run_once(this_run, this_inputs, dir, rc);
    if (!passed) return rc;
    all_passed = all_passed && *passed;
    if (o.repeat > 1) folders.push_back(tank::experiment::read_run_folder(dir));
  }
  if (o.repeat > 1) {
    const auto table_path = std::filesystem::path(o.out_dir) / "repeat.md";
    std::ofstream table(table_path);
    table << tank::experiment::compare_runs(folders);
    table.close();
    if (!table) {
      std::cerr << "tank-sim: " << table_path.string() << ": cannot write\n";
      return kExitIo;
    }
    std::cerr << "tank-sim: " << o.repeat << " runs (seeds " << first_seed << ".." << first_seed + o.repeat - 1
              << "), side by side with their mean and spread: " << table_path.string() << "\n";
  }
  return all_passed ? 0 : kExitRunFailed;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tank-sim: run a tank scenario on the simulated plant, faster than real time"};
  tank::cli::apply_conventions(app, "tank-sim");
  app.footer(
      "Prints the run's metrics as one JSON object on stdout.\n"
      "Exit codes: 0 done, 1 an experiment's fault never took effect, 2 usage, 74 the --out file or the run\n"
      "folder cannot be written, 78 configuration, scenario or experiment error.\n"
      "See tank-sim(1).\n");
  std::string config_path;
  std::string scenario_path;
  std::string mode;
  std::string out_path;
  unsigned out_every = 1;
  app.add_option("--config", config_path, "config file (config/tankd.json)")->required();
  std::string experiment_path;
  std::string out_dir;
  auto* scenario_opt =
      app.add_option("--scenario", scenario_path, "scenario file (config/scenarios/NAME.json); none: 150 s, no faults");
  auto* experiment_opt = app.add_option(
      "--experiment", experiment_path, "experiment file (config/experiments/NAME.json): a scenario with a schedule");
  experiment_opt->excludes(scenario_opt);
  app.add_option("--out-dir", out_dir, "with --experiment: write the run folder here (samples, manifest, metrics)")
      ->needs(experiment_opt);
  std::uint64_t seed = 0;
  unsigned repeat = 1;
  auto* seed_opt = app.add_option("--seed", seed, "with --experiment: the noise seed, overrides sim.seed")
                       ->needs(experiment_opt);
  app.add_option("--repeat", repeat,
                 "with --experiment and --out-dir: N runs, seeds sim.seed (or --seed) and on, in DIR/run-K, "
                 "their metrics side by side in DIR/repeat.md")
      ->check(CLI::Range(1U, 1000U))
      ->needs(experiment_opt);
  const std::vector<std::string> modes(tank::control::kControlModeNames.begin(),
                                       tank::control::kControlModeNames.end());
  app.add_option("--mode", mode, "control law, overrides control.mode")->check(CLI::IsMember(modes));
  app.add_option("--out", out_path, "write every step to this CSV file")->excludes(experiment_opt);
  auto* out_every_opt = app.add_option(
      "--out-every", out_every,
      "with --out or --out-dir: write every N-th step only (the first one included); --out-dir's default: the "
      "step nearest loop.period_ms")
      ->check(CLI::Range(1U, 1000000U))
      ->capture_default_str();
  if (const auto rc = tank::cli::parse(app, argc, argv)) return *rc;
  if (!experiment_path.empty()) {
    ExperimentOptions o{config_path, experiment_path, mode, out_dir,
                        out_every_opt->count() > 0 ? std::optional<unsigned>(out_every) : std::nullopt,
                        seed_opt->count() > 0 ? std::optional<std::uint64_t>(seed) : std::nullopt, repeat};
    return run_experiment(o);
  }

  auto loaded = tank::config::load_run_reporting("tank-sim", config_path, scenario_path);
  if (!loaded) return kExitConfig;
  tank::config::Run run = std::move(*loaded);
  if (!mode.empty()) {
    run.config.control.mode = *tank::control::control_mode_from(mode);
  }

  tank::hil::Metrics metrics;
  double wall_s = 0.0;
  const auto rc = timed_run(
      [&] {
        tank::hil::Simulator sim(run.config, run.scenario);
        if (out_path.empty()) {
          metrics = sim.run();
          return;
        }
        // delta, the CSV's true lumped fault, is measured against the controller's model (model.*).
        tank::hil::CsvWriter csv(out_path, tank::control::TankModel(run.config.model.tank));
        // Only the CSV is decimated: the metrics are computed on every step.
        std::uint64_t step = 0;
        metrics = sim.run([&](const tank::hil::SimSample& s) {
          if (step++ % out_every == 0) csv.write(s);
        });
        csv.close();
      },
      wall_s);
  if (rc) return *rc;

  std::cout << metrics_json(run, metrics, wall_s).dump() << "\n";
  return 0;
}
