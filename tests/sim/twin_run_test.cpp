// An experiment on the twin: the schedule reaches the closed loop at its
// times, the run folder re-runs to the same bytes, and a fault that never
// took effect fails the run.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "slurp.hpp"
#include "temp_dir.hpp"
#include "tank/config/config.hpp"
#include "tank/hil/simulator.hpp"
#include "tank/hil/twin_run.hpp"

namespace tank::hil {
namespace {

using tank::test::slurp;

const std::filesystem::path kConfig = TANK_SOURCE_DIR "/config/tankd.json";

// The experiment `text` against config/tankd.json, from a file in dir.
config::ExperimentRun load(const test::TempDir& dir, const std::string& name, const std::string& text) {
  dir.write(name + ".json", text);
  return config::load_experiment(kConfig, dir.path() / (name + ".json"));
}

TwinRunInputs inputs_of(const config::ExperimentRun& run, const std::filesystem::path& config_path,
                        const std::filesystem::path& experiment_path) {
  TwinRunInputs in;
  in.config_path = config_path;
  in.config_text = run.config_text;
  in.experiment_path = experiment_path;
  in.experiment_text = run.experiment_text;
  in.samples_every = 10;
  return in;
}

constexpr const char* kSteps = R"({
  "duration_s": 30,
  "setpoint": [{"at_s": 0, "m": 0.2}, {"at_s": 10, "m": 0.3, "ramp_s": 5}, {"at_s": 20, "m": 0.25}],
  "mode": [{"at_s": 0, "law": "nominal"}, {"at_s": 12, "law": "active_ftc"}]
})";

TEST(TwinRun, TheSchedulesSetpointsAndLawsReachTheLoopAtTheirTimes) {
  const test::TempDir dir("twin");
  const auto run = load(dir, "steps", kSteps);
  Simulator sim(run.config, run.scenario, run.experiment);
  double at_9_9 = NAN, at_12_5 = NAN, at_16 = NAN, at_20 = NAN;
  bool active_before_12 = false;
  bool active_after_12 = false;
  sim.run([&](const SimSample& s) {
    const auto step = std::llround(s.t_s * 1000.0);  // sim.step_s = 1 ms
    if (step == 9900) at_9_9 = s.xref_m;
    if (step == 12500) at_12_5 = s.xref_m;
    if (step == 16000) at_16 = s.xref_m;
    if (step == 20000) at_20 = s.xref_m;
    const bool active = sim.controller().params().mode == control::ControlMode::active_ftc;
    if (s.t_s < 11.999) active_before_12 = active_before_12 || active;
    if (s.t_s >= 12.0) active_after_12 = active || active_after_12;
  });
  EXPECT_DOUBLE_EQ(at_9_9, 0.2);
  EXPECT_NEAR(at_12_5, 0.25, 1e-9) << "halfway up the 5 s ramp";
  EXPECT_DOUBLE_EQ(at_16, 0.3);
  EXPECT_DOUBLE_EQ(at_20, 0.25);
  EXPECT_FALSE(active_before_12);
  EXPECT_TRUE(active_after_12);
  EXPECT_EQ(sim.controller().params().mode, control::ControlMode::active_ftc);
}

TEST(TwinRun, TheRunFoldersCopiesReRunToTheSameSamplesAndMetrics) {
  const test::TempDir dir("twin");
  const auto run = load(dir, "loe", R"({
    "duration_s": 20,
    "setpoint": [{"at_s": 0, "m": 0.3}, {"at_s": 10, "m": 0.35}],
    "faults": [{"type": "loss_of_effectiveness", "start_s": 5, "end_s": 15, "alpha": 0.7}]
  })");
  const auto first = run_twin(run, inputs_of(run, kConfig, dir.path() / "loe.json"), dir.path() / "a");
  EXPECT_TRUE(first.failures.empty());
  // Again, from nothing but the folder's copies.
  const auto again = config::load_experiment(dir.path() / "a/config/tankd.json", dir.path() / "a/experiment/loe.json");
  const auto second = run_twin(
      again, inputs_of(again, dir.path() / "a/config/tankd.json", dir.path() / "a/experiment/loe.json"),
      dir.path() / "b");
  EXPECT_TRUE(second.failures.empty());
  const std::string samples = slurp(dir.path() / "a/samples.csv");
  EXPECT_GT(samples.size(), 1000U);
  EXPECT_EQ(samples, slurp(dir.path() / "b/samples.csv"));
  EXPECT_EQ(slurp(dir.path() / "a/metrics.json"), slurp(dir.path() / "b/metrics.json"));
  EXPECT_EQ(first.run.evidence[0].first_cycle, 5000U) << "the LOE took effect at 5 s, step 5000";
  EXPECT_EQ(first.run.evidence[0].last_cycle, 14999U);
  // The figure too, drawn from the same samples: the same file.
  const std::string figure = slurp(dir.path() / "a/figure.svg");
  EXPECT_NE(figure.find("<svg"), std::string::npos);
  EXPECT_EQ(figure, slurp(dir.path() / "b/figure.svg"));
}

TEST(TwinRun, AFaultScheduledAfterTheEndFailsTheRunNamingIt) {
  const test::TempDir dir("twin");
  const auto run = load(dir, "late", R"({
    "duration_s": 5,
    "faults": [{"type": "leak", "start_s": 1, "end_s": 2, "area_m2": 1e-5},
               {"type": "sensor_bias", "start_s": 50, "end_s": 60, "offset_m": 0.01}]
  })");
  const auto r = run_twin(run, inputs_of(run, kConfig, dir.path() / "late.json"), std::nullopt);
  ASSERT_EQ(r.failures.size(), 1U);
  EXPECT_NE(r.failures[0].find("faults[1] (sensor_bias)"), std::string::npos) << r.failures[0];
  EXPECT_TRUE(r.run.evidence[0].took_effect());
}

TEST(TwinRun, AStepsMetricsComeFromItsOwnWindow) {
  const test::TempDir dir("twin");
  const auto run = load(dir, "steps", kSteps);
  const auto r = run_twin(run, inputs_of(run, kConfig, dir.path() / "steps.json"), std::nullopt);
  ASSERT_EQ(r.run.setpoints().size(), 3U);
  const auto& ramp = r.run.setpoints()[1];
  EXPECT_DOUBLE_EQ(ramp.from_s, 10.0);
  EXPECT_DOUBLE_EQ(ramp.to_s, 20.0);
  EXPECT_DOUBLE_EQ(ramp.start_m, 0.2);
  EXPECT_EQ(ramp.samples, 10000U);
  EXPECT_EQ(ramp.missing_samples, 0U);
  // The error is measured against the ramp as it moves: at most the 0.1 m
  // the ramp climbs, never the step's full size at its start.
  EXPECT_GT(ramp.iae_m_s, 0.0);
  EXPECT_LE(ramp.max_abs_error_m, 0.1 + 1e-9);
  // The window is the entry's alone: the first step's samples are not in it.
  EXPECT_EQ(r.run.setpoints()[0].samples, 10000U);
  EXPECT_EQ(r.run.setpoints()[2].samples, 10000U);
}

}  // namespace
}  // namespace tank::hil
