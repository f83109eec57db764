// tankctl experiment run's record: tankd's telemetry lines of an experiment
// become the same run folder as the twin's, judged by the same code; a fault
// counts as having taken effect only when a line shows it (the sim plant's
// `faults`, or tankd's `experiment.emulated`), and a run that did not
// complete fails, saying how it ended.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "slurp.hpp"
#include "experiment_record.hpp"
// The implementation itself: tankctl is a program, and a source belongs to one target.
#include "experiment_record.cpp"  // NOLINT(bugprone-suspicious-include)
#include "tank/config/keys.hpp"
#include "temp_dir.hpp"

namespace {

using tank::test::slurp;

using nlohmann::json;
using tank::tankctl::ExperimentRecord;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

// tankd's experiment_start reply for a running configuration.
json reply_for(const tank::config::Config& running) {
  return {{"ok", true}, {"run", 1}, {"name", "loe"}, {"config_source", "/etc/tankd/tankd.json"},
          {"config", tank::config::config_document(running)}};
}

const std::string kExperiment = R"({"duration_s": 4,
  "setpoint": [{"at_s": 0, "m": 0.3}, {"at_s": 2, "m": 0.35}],
  "faults": [{"type": "loss_of_effectiveness", "alpha": 0.6, "start_s": 1, "end_s": 3}]})";

// A line of tankd's telemetry during the experiment, every 0.1 s.
json line(std::uint64_t k, double level_m, const json& faults, const json& emulated = json::array()) {
  const double t = static_cast<double>(k) * 0.1;
  return {{"cycle", 5000 + 10 * k}, {"level_m", level_m}, {"setpoint_m", t < 2.0 ? 0.3 : 0.35},
          {"law", k == 3 ? "saturated_high" : "ok"}, {"state", "running"}, {"faults", faults},
          {"experiment", {{"active", true}, {"run", 1}, {"t_s", t}, {"emulated", emulated}}}};
}

TEST(ExperimentRecord, ALiveRunWhoseFaultShowsWritesThePassingFolderOfTheTwinsFormat) {
  tank::test::TempDir dir;
  tank::config::Config running;
  running.telemetry.rate_hz = 10.0;
  ExperimentRecord record(reply_for(running), "/home/op/loe.json", kExperiment, 0);
  for (std::uint64_t k = 0; k < 40; ++k) {
    const double t = static_cast<double>(k) * 0.1;
    record.add(line(k, 0.3, t >= 1.0 && t < 3.0 ? json::array({"loss_of_effectiveness"}) : json::array()));
  }
  const auto failures = record.write(dir.path().string(), "completed", "completed", 4'000'000'000);
  EXPECT_THAT(failures, IsEmpty());
  const json manifest = json::parse(slurp(dir.path() / "manifest.json"));
  EXPECT_EQ(manifest["result"], "passed");
  EXPECT_EQ(manifest["runner"], "tankd");
  EXPECT_EQ(manifest["driver"], "sim");
  EXPECT_EQ(manifest["config"]["copy"], "config/tankd.json");
  EXPECT_EQ(manifest["config"]["source"], "/etc/tankd/tankd.json");
  EXPECT_THAT(manifest["rerun"], ElementsAre("tankctl", "experiment", "run", "experiment/loe.json"));
  EXPECT_EQ(manifest["period_s"], running.loop.period_ms * 1e-3);
  // The run's cycles count from its first line, not from tankd's start.
  EXPECT_EQ(manifest["faults"][0]["first_cycle"], 100);
  EXPECT_NEAR(manifest["faults"][0]["first_t_s"].get<double>(), 1.0, 1e-9);
  // The copy of the running configuration reads back to it, every key.
  const tank::config::Config copy = tank::config::parse_config(slurp(dir.path() / "config/tankd.json"));
  EXPECT_THAT(tank::config::changed_keys(running, copy), IsEmpty());
  EXPECT_EQ(slurp(dir.path() / "experiment/loe.json"), kExperiment);
  const json metrics = json::parse(slurp(dir.path() / "metrics.json"));
  ASSERT_EQ(metrics["setpoint_steps"].size(), 2U);
  EXPECT_NEAR(metrics["setpoint_steps"][1]["max_abs_error_m"].get<double>(), 0.05, 1e-9);
  EXPECT_NEAR(metrics["whole"]["saturated_s"].get<double>(), 0.1, 1e-9);
}

TEST(ExperimentRecord, AFaultNoLineShowsFailsTheRunByNameAndAnEmulatedOneCounts) {
  tank::test::TempDir dir;
  {
    // The plant never reports it; a safety state named in `faults` is not it.
    ExperimentRecord record(reply_for(tank::config::Config{}), "loe.json", kExperiment, 0);
    for (std::uint64_t k = 0; k < 40; ++k) record.add(line(k, 0.3, json::array({"high_high"})));
    const auto failures = record.write((dir.path() / "a").string(), "completed", "completed", 0);
    ASSERT_EQ(failures.size(), 1U);
    EXPECT_THAT(failures[0], HasSubstr("faults[0] (loss_of_effectiveness)"));
    EXPECT_THAT(failures[0], HasSubstr("never took effect"));
    EXPECT_EQ(json::parse(slurp(dir.path() / "a/manifest.json"))["result"], "failed");
  }
  {
    // tankd emulates it (a driver without a simulated plant).
    tank::config::Config rig;
    rig.driver.type = tank::config::DriverType::socketcan;
    ExperimentRecord record(reply_for(rig), "loe.json", kExperiment, 0);
    for (std::uint64_t k = 0; k < 40; ++k) {
      const double t = static_cast<double>(k) * 0.1;
      record.add(line(k, 0.3, json::array(),
                      t >= 1.0 && t < 3.0 ? json::array({"loss_of_effectiveness"}) : json::array()));
    }
    EXPECT_THAT(record.write((dir.path() / "b").string(), "completed", "completed", 0), IsEmpty());
    EXPECT_EQ(json::parse(slurp(dir.path() / "b/manifest.json"))["driver"], "socketcan");
  }
}

TEST(ExperimentRecord, ARunThatDidNotCompleteFailsSayingHowItEnded) {
  tank::test::TempDir dir;
  ExperimentRecord record(reply_for(tank::config::Config{}), "loe.json", kExperiment, 0);
  for (std::uint64_t k = 0; k < 15; ++k) {
    record.add(line(k, 0.3, k >= 10 ? json::array({"loss_of_effectiveness"}) : json::array()));
  }
  const auto failures =
      record.write(dir.path().string(), "aborted_safety", "aborted by the safety state high_high", 0);
  ASSERT_EQ(failures.size(), 1U);
  EXPECT_EQ(failures[0], "the experiment did not complete: aborted by the safety state high_high");
}

TEST(ExperimentRecord, AReplyWithoutTheRunningConfigurationIsRefused) {
  json reply = reply_for(tank::config::Config{});
  reply.erase("config");
  EXPECT_THROW(ExperimentRecord(reply, "loe.json", kExperiment, 0), tank::config::ConfigError);
}

}  // namespace
