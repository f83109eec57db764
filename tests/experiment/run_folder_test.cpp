// write_run_folder: the copies of the inputs, the manifest's evidence and
// the metrics, and the run's failures.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "slurp.hpp"
#include "temp_dir.hpp"
#include "tank/experiment/run_folder.hpp"

namespace tank::experiment {
namespace {

using tank::test::slurp;

using config::FaultSpec;
using config::FaultType;

struct Fixture {
  config::Scenario scenario;
  RunMetricsResult metrics;
  RunInfo info;
};

// A 10 s run at 0.1 s whose first fault took effect and whose second was
// scheduled after the end.
Fixture two_faults() {
  Fixture f;
  f.scenario.name = "loe-then-late-bias";
  f.scenario.duration_s = 10.0;
  f.scenario.faults = {{.type = FaultType::loss_of_effectiveness, .start_s = 2.0, .end_s = 4.0, .alpha = 0.7},
                       {.type = FaultType::sensor_bias, .start_s = 20.0, .end_s = 30.0, .offset_m = 0.01}};
  RunMetrics m(f.scenario, config::Experiment{}, 0.4, 0.1);
  for (std::uint64_t k = 0; k < 100; ++k) {
    const double t = static_cast<double>(k) * 0.1;
    const config::FaultMask active = t >= 2.0 && t < 4.0 ? config::fault_bit(FaultType::loss_of_effectiveness) : 0;
    m.add({.cycle = k, .t_s = t, .level_m = 0.39, .setpoint_m = 0.4,
           .faults = effective_faults(f.scenario.faults, t, active)});
  }
  f.metrics = m.result();
  f.info.runner = "tank-sim";
  f.info.driver = "twin";
  f.info.config_path = "/somewhere/tankd.json";
  f.info.config_text = "{\"loop\": {}}\n";
  f.info.experiment_path = "/elsewhere/loe.json";
  f.info.experiment_text = "{\"duration_s\": 10}\n";
  f.info.law = "active_ftc";
  f.info.period_s = 0.1;
  f.info.rerun = {"tank-sim", "--config", "config/tankd.json", "--experiment", "experiment/loe.json"};
  return f;
}

TEST(RunFolder, Sha256IsTheStandardDigest) {
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(RunFolder, AFaultThatNeverTookEffectFailsTheRunByName) {
  const Fixture f = two_faults();
  const auto failures = run_failures(f.scenario, f.metrics, f.info);
  ASSERT_EQ(failures.size(), 1U);
  EXPECT_NE(failures[0].find("faults[1] (sensor_bias)"), std::string::npos) << failures[0];
  EXPECT_NE(failures[0].find("never took effect"), std::string::npos) << failures[0];
}

TEST(RunFolder, TheRunnersOwnFailuresComeFirst) {
  Fixture f = two_faults();
  f.info.failures = {"aborted by a safety state (sensor_fault)"};
  const auto failures = run_failures(f.scenario, f.metrics, f.info);
  ASSERT_EQ(failures.size(), 2U);
  EXPECT_EQ(failures[0], "aborted by a safety state (sensor_fault)");
}

TEST(RunFolder, TheFolderHoldsTheInputsBytesTheirHashesAndTheEvidence) {
  const Fixture f = two_faults();
  const tank::test::TempDir dir("run-folder");
  const auto failures = write_run_folder(dir.path() / "run", f.scenario, f.metrics, f.info);
  EXPECT_EQ(failures.size(), 1U);
  const auto run = dir.path() / "run";
  EXPECT_EQ(slurp(run / "config" / "tankd.json"), f.info.config_text);
  EXPECT_EQ(slurp(run / "experiment" / "loe.json"), f.info.experiment_text);

  const auto manifest = nlohmann::json::parse(slurp(run / "manifest.json"));
  EXPECT_EQ(manifest["result"], "failed");
  EXPECT_EQ(manifest["config"]["copy"], "config/tankd.json");
  EXPECT_EQ(manifest["config"]["sha256"], sha256_hex(f.info.config_text));
  EXPECT_EQ(manifest["experiment_file"]["sha256"], sha256_hex(f.info.experiment_text));
  EXPECT_EQ(manifest["experiment_file"]["source"], "/elsewhere/loe.json");
  EXPECT_EQ(manifest["version"], TANK_VERSION);
  EXPECT_FALSE(manifest["git"].get<std::string>().empty());
  ASSERT_EQ(manifest["faults"].size(), 2U);
  EXPECT_EQ(manifest["faults"][0]["took_effect"], true);
  EXPECT_EQ(manifest["faults"][0]["first_cycle"], 20);
  EXPECT_EQ(manifest["faults"][0]["last_cycle"], 39);
  EXPECT_EQ(manifest["faults"][1]["took_effect"], false);
  EXPECT_TRUE(manifest["faults"][1]["first_cycle"].is_null());
  EXPECT_EQ(manifest["rerun"], nlohmann::json(f.info.rerun));
  EXPECT_EQ(manifest["cycles"], 100);

  const auto metrics = nlohmann::json::parse(slurp(run / "metrics.json"));
  EXPECT_EQ(metrics["experiment"], "loe-then-late-bias");
  ASSERT_EQ(metrics["fault_windows"].size(), 2U);
  EXPECT_EQ(metrics["fault_windows"][0]["type"], "loss_of_effectiveness");
  EXPECT_NEAR(metrics["fault_windows"][0]["max_abs_error_m"].get<double>(), 0.01, 1e-12);
  EXPECT_EQ(metrics["fault_windows"][1]["samples"], 0) << "its window lies after the run's end";
  ASSERT_EQ(metrics["setpoint_steps"].size(), 1U);
  EXPECT_TRUE(metrics["setpoint_steps"][0]["settling_2pct_s"].is_null()) << "never within 2 % of a 0.01 m step";
}

TEST(RunFolder, AnUnwritableFolderIsAnErrorNamingIt) {
  const Fixture f = two_faults();
  const tank::test::TempDir dir("run-folder");
  dir.write("file", "x");
  try {
    (void)write_run_folder(dir.path() / "file" / "run", f.scenario, f.metrics, f.info);
    FAIL() << "a folder under a file was created";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("file/run"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace tank::experiment
