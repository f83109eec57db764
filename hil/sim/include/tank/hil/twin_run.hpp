// An experiment on the twin (tank-sim --experiment): the closed loop in
// simulated time with the schedule played, the run's metrics and fault
// evidence as tankd's runner computes them (tank::experiment), and, with an
// output folder, the run folder: samples.csv (every step) beside the
// manifest, the metrics and the copies of the inputs.
#pragma once

#include <filesystem>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "tank/config/config.hpp"
#include "tank/experiment/run_folder.hpp"
#include "tank/experiment/run_metrics.hpp"
#include "tank/hil/simulator.hpp"

namespace tank::hil {

struct TwinRunInputs {
  std::filesystem::path config_path;
  std::string config_text;
  std::filesystem::path experiment_path;
  std::string experiment_text;
  // The law given on the command line (tank-sim --mode), already applied to
  // the run's config; the manifest's re-run repeats it.
  std::optional<std::string> mode_option;
  // The noise seed given on the command line (tank-sim --seed, --repeat),
  // already applied to the run's config (sim.seed); the re-run repeats it.
  std::optional<std::uint64_t> seed_option;
  // samples.csv keeps every N-th step (the first included); the metrics
  // are computed on every step.
  unsigned samples_every{1};
};

struct TwinRunResult {
  Metrics metrics;                       // tank-sim's whole-run metrics (its JSON line)
  experiment::RunMetricsResult run;      // per setpoint step and fault window
  std::vector<std::string> failures;     // empty: the run passed (every fault took effect)
};

// Runs `run` to its end. With out_dir, writes the run folder there (its
// figure.svg last, run_figure.hpp): throws
// std::runtime_error naming the file on a write error. Throws
// std::invalid_argument for parameters the plant or the controller reject.
TwinRunResult run_twin(const config::ExperimentRun& run, const TwinRunInputs& inputs,
                       const std::optional<std::filesystem::path>& out_dir);

}  // namespace tank::hil
