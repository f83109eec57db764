// Runs side by side (tankctl experiment compare RUN...): the metrics of run
// folders (run_folder.hpp) per setpoint step and fault window, a column per
// run, and their mean and spread over the runs (a repeat's N runs). Read
// after the runs, never from a real-time loop.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tank::experiment {

// One run folder as written: its manifest and its metrics.
struct RunFolder {
  std::filesystem::path dir;
  nlohmann::json manifest;
  nlohmann::json metrics;
  // How the run is named in a column: experiment, law, runner and driver.
  std::string label() const;
};

// Reads DIR/manifest.json and DIR/metrics.json; throws std::runtime_error
// naming the file and what is wrong with it.
RunFolder read_run_folder(const std::filesystem::path& dir);

// The runs' metrics side by side, one row per window and metric, a column
// per run, then (with two runs or more) the mean, the standard deviation
// and the range over the runs. Throws std::invalid_argument when the runs'
// windows differ (the same experiment's steps and faults, possibly on other
// rigs or laws, compare; other experiments do not), naming the run and the
// window.
std::string compare_runs(const std::vector<RunFolder>& runs);

}  // namespace tank::experiment
