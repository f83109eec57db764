// An experiment run's folder (--out-dir DIR of tank-sim and tankctl
// experiment run): copies of the config and the experiment, manifest.json
// (what produced the run and when each fault took effect: the evidence) and
// metrics.json (per setpoint step and per fault window). Written after the
// run, never from a real-time loop. Its files and keys: docs/experiments.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "tank/config/config.hpp"
#include "tank/experiment/run_metrics.hpp"

namespace tank::experiment {

// What the runner knows of its run beyond the metrics.
struct RunInfo {
  std::string runner;  // "tank-sim" (the twin) or "tankd" (a live rig)
  std::string driver;  // the twin: "twin"; tankd: driver.type
  std::filesystem::path config_path;
  std::string config_text;  // the bytes the run's config was read from
  std::filesystem::path experiment_path;
  std::string experiment_text;
  std::string law;          // the law in effect at the start (control.mode, or tank-sim --mode)
  double tau_hat_s{0.0};    // control.input_delay_s
  double period_s{0.0};     // the loop's (tank-sim: sim.step_s; tankd: loop.period_ms)
  std::int64_t started_wall_ns{0};  // CLOCK_REALTIME
  std::int64_t ended_wall_ns{0};
  // How to run it again from the folder's copies (paths relative to the
  // folder, without an --out-dir).
  std::vector<std::string> rerun;
  // What else went wrong that fails the run (e.g. "aborted by a safety state").
  std::vector<std::string> failures;
};

// Where the folder keeps its copies of the inputs, relative to it: each
// under its original file name (the experiment's name defaults to its stem),
// config/NAME and experiment/NAME.
struct RunCopies {
  std::filesystem::path config;
  std::filesystem::path experiment;
};
RunCopies run_copies(const std::filesystem::path& config_path, const std::filesystem::path& experiment_path);

// The lowercase hex SHA-256 of bytes (OpenSSL's libcrypto).
std::string sha256_hex(const std::string& bytes);

// Why the run fails (empty: it passed): the runner's failures, then each
// fault that never took effect, named by its index and type.
std::vector<std::string> run_failures(const config::Scenario& scenario, const RunMetricsResult& metrics,
                                      const RunInfo& info);

// Writes the copies (run_copies), metrics.json and manifest.json into
// dir (created if missing). Throws std::runtime_error naming the file on a
// write error. Returns run_failures().
std::vector<std::string> write_run_folder(const std::filesystem::path& dir, const config::Scenario& scenario,
                                          const RunMetricsResult& metrics, const RunInfo& info);

}  // namespace tank::experiment
