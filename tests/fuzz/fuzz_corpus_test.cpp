// The fuzz targets in the normal suite: every committed seed
// (tests/fuzz/corpus/<target>/), every input that once broke something
// (tests/fuzz/regressions/<target>/) and the shipped config and scenario
// files go through the same entry functions as under libFuzzer. A broken
// invariant aborts the test with the file's name.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "config_checks.hpp"
#include "fuzz_targets.hpp"

namespace fs = std::filesystem;

namespace {

using Entry = int (*)(const std::uint8_t*, std::size_t);

std::vector<fs::path> files_in(const fs::path& dir, const std::string& extension = "") {
  std::vector<fs::path> files;
  if (!fs::is_directory(dir)) return files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.is_regular_file() && (extension.empty() || e.path().extension() == extension)) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::size_t replay(Entry entry, const std::vector<fs::path>& files) {
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    tank::fuzz::set_current_input(f.string());
    entry(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  }
  tank::fuzz::set_current_input("");
  return files.size();
}

std::vector<fs::path> corpus(const std::string& target) {
  const fs::path root = fs::path(TANK_SOURCE_DIR) / "tests" / "fuzz";
  std::vector<fs::path> files = files_in(root / "corpus" / target);
  const std::vector<fs::path> regressions = files_in(root / "regressions" / target);
  files.insert(files.end(), regressions.begin(), regressions.end());
  return files;
}

// Seeds enough that a replay means something (each target's seed corpus has more).
constexpr std::size_t kMinSeeds = 5;

TEST(FuzzCorpus, ConfigTargetHoldsOnEverySeedRegressionAndShippedConfig) {
  EXPECT_GE(replay(tank::fuzz::config_one_input, corpus("config")), kMinSeeds);
  EXPECT_GE(replay(tank::fuzz::config_one_input, files_in(fs::path(TANK_SOURCE_DIR) / "config", ".json")), 2U);
}

TEST(FuzzCorpus, ScenarioTargetHoldsOnEverySeedRegressionShippedScenarioAndExperiment) {
  EXPECT_GE(replay(tank::fuzz::scenario_one_input, corpus("scenario")), kMinSeeds);
  EXPECT_GE(replay(tank::fuzz::scenario_one_input, files_in(fs::path(TANK_SOURCE_DIR) / "config" / "scenarios")), 5U);
  EXPECT_GE(replay(tank::fuzz::scenario_one_input, files_in(fs::path(TANK_SOURCE_DIR) / "config" / "experiments")), 1U);
}

TEST(FuzzCorpus, CommandTargetHoldsOnEverySeedAndRegression) {
  EXPECT_GE(replay(tank::fuzz::command_one_input, corpus("command")), kMinSeeds);
}

TEST(FuzzCorpus, CanTargetHoldsOnEverySeedAndRegression) {
  EXPECT_GE(replay(tank::fuzz::can_one_input, corpus("can")), kMinSeeds);
}

// The checks can fail: fed what a broken loader would produce, they abort.
TEST(FuzzInvariantsDeathTest, RejectionNamingNoKeyPathIsCaught) {
  const tank::config::ConfigError e({"something is wrong"});
  EXPECT_DEATH(tank::fuzz::check_rejection(e, {"model", "tankd.json"}), "names no key path");
}

TEST(FuzzInvariantsDeathTest, MultiLineProblemIsCaught) {
  const tank::config::ConfigError e({"model.x is not a known key\nforged line"});
  EXPECT_DEATH(tank::fuzz::check_rejection(e, {"model"}), "several lines");
}

TEST(FuzzInvariantsDeathTest, AcceptedNanIsCaught) {
  tank::config::Config c;
  c.control.gain_k = std::numeric_limits<double>::quiet_NaN();
  EXPECT_DEATH(tank::fuzz::check_accepted_config(c), "control.gain_k");
}

TEST(FuzzInvariantsDeathTest, InletGainDippingBelowZeroBetweenGridPointsIsCaught) {
  tank::config::Config c;
  // 1 + A(x) = 1e5 (x - 0.005)^2 - 1: positive at every 1 cm, -1 at x = 5 mm.
  c.model.tank.inlet_gain_coeffs = {0.5, -1000.0, 1.0e5};
  EXPECT_DEATH(tank::fuzz::check_accepted_config(c), "inlet_gain_coeffs");
}

TEST(FuzzInvariantsDeathTest, ScheduleOutOfOrderIsCaught) {
  tank::config::ExperimentRun run;
  run.scenario.duration_s = 100.0;
  run.experiment.setpoint[0] = {.at_s = 50.0, .m = 0.3, .ramp_s = 0.0};
  run.experiment.setpoint[1] = {.at_s = 50.0, .m = 0.4, .ramp_s = 0.0};
  run.experiment.setpoint_count = 2;
  EXPECT_DEATH(tank::fuzz::check_accepted_experiment(run), "not after the previous entry");
}

TEST(FuzzInvariantsDeathTest, RampOutlastingItsEntryIsCaught) {
  tank::config::ExperimentRun run;
  run.scenario.duration_s = 100.0;
  run.experiment.setpoint[0] = {.at_s = 90.0, .m = 0.3, .ramp_s = 20.0};
  run.experiment.setpoint_count = 1;
  EXPECT_DEATH(tank::fuzz::check_accepted_experiment(run), "outlasts the entry");
}

TEST(FuzzInvariants, DefaultConfigPassesTheAcceptedConfigChecks) {
  tank::fuzz::check_accepted_config(tank::config::Config{});
  SUCCEED();
}

}  // namespace
