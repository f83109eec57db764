// What tankctl experiment run makes of an experiment's telemetry: the run
// folder of docs/experiments.md, judged by the same code as the twin's
// (tank::experiment::RunMetrics, write_run_folder), from the lines tankd
// publishes while the experiment plays.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tank/config/config.hpp"
#include "tank/experiment/run_metrics.hpp"

namespace tank::tankctl {

class ExperimentRecord {
 public:
  // `reply`: tankd's experiment_start reply (its `config` is the running
  // configuration, `config_source` where it was read from); `experiment_path`
  // and `experiment_text`: the file sent. Throws config::ConfigError when the
  // two do not make an experiment here (they did in tankd).
  ExperimentRecord(const nlohmann::json& reply, const std::string& experiment_path, std::string experiment_text,
                   std::int64_t started_wall_ns);

  // One telemetry line of the experiment while it plays (experiment.active).
  void add(const nlohmann::json& line);

  // Writes the folder into `dir` beside its telemetry.ndjson; `ended` is
  // experiment.ended of the last line, `ended_how` the sentence tankctl
  // printed for an end other than completed. Returns why the run failed
  // (empty: it passed).
  std::vector<std::string> write(const std::string& dir, const std::string& ended, const std::string& ended_how,
                                 std::int64_t ended_wall_ns) const;

 private:
  std::string config_source_;
  std::string config_text_;
  std::string experiment_path_;
  std::string experiment_text_;
  config::ExperimentRun run_;
  std::string driver_;
  std::int64_t started_wall_ns_;
  std::optional<experiment::RunMetrics> metrics_;
  std::optional<std::uint64_t> first_cycle_;  // the loop's cycle of the first line: the run's cycle 0
};

}  // namespace tank::tankctl
