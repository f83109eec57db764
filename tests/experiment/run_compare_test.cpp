// compare_runs: run folders side by side, their mean and spread, and runs of
// other experiments refused by the window that differs.
#include <gtest/gtest.h>

#include <fstream>

#include "temp_dir.hpp"
#include "tank/experiment/run_compare.hpp"
#include "tank/experiment/run_folder.hpp"

namespace tank::experiment {
namespace {

// A 10 s run at 0.1 s: a step to 0.4 m at 0 s and to 0.3 m at 5 s, the level
// `offset_m` off the setpoint throughout; a leak from 2 to 4 s.
std::filesystem::path write_run(const tank::test::TempDir& dir, const std::string& name, double offset_m,
                                double second_step_s = 5.0, const std::string& law = "active_ftc") {
  config::Scenario s;
  s.name = "two-steps";
  s.duration_s = 10.0;
  s.faults = {{.type = config::FaultType::leak, .start_s = 2.0, .end_s = 4.0, .area_m2 = 1e-5}};
  config::Experiment e;
  e.setpoint[0] = {.at_s = 0.0, .m = 0.4};
  e.setpoint[1] = {.at_s = second_step_s, .m = 0.3};
  e.setpoint_count = 2;
  RunMetrics m(s, e, 0.4, 0.1);
  for (std::uint64_t k = 0; k < 100; ++k) {
    const double t = static_cast<double>(k) * 0.1;
    const double sp = t < second_step_s ? 0.4 : 0.3;
    m.add({.cycle = k, .t_s = t, .level_m = sp - offset_m, .setpoint_m = sp,
           .faults = effective_faults(s.faults, t, config::fault_bit(config::FaultType::leak))});
  }
  RunInfo info;
  info.runner = "tank-sim";
  info.driver = "twin";
  info.law = law;
  info.config_path = "tankd.json";
  info.config_text = "{}";
  info.experiment_path = "two-steps.json";
  info.experiment_text = "{}";
  const auto path = dir.path() / name;
  (void)write_run_folder(path, s, m.result(), info);
  return path;
}

TEST(RunCompare, RunsSitSideBySideWithTheirMeanAndSpread) {
  const tank::test::TempDir dir("compare");
  const auto a = write_run(dir, "a", 0.001);
  const auto b = write_run(dir, "b", 0.003, 5.0, "nominal");
  const std::string table = compare_runs({read_run_folder(a), read_run_folder(b)});
  // max |e| of step 0: 1 and 3 mm, mean 2, sample std dev sqrt(2).
  EXPECT_NE(table.find("| step 0 (-> 0.4 m, 0-5 s) | max |e| mm | 1 | 3 | 2 | 1.41 | 1 .. 3 |"), std::string::npos)
      << table;
  EXPECT_NE(table.find("| faults[0] leak (2-4 s) | max |e| mm | 1 | 3 |"), std::string::npos) << table;
  EXPECT_EQ(table.find("faults[0] leak (2-4 s) | overshoot"), std::string::npos) << "overshoot is a step's";
  EXPECT_NE(table.find("1: two-steps active_ftc (tank-sim, twin), " + a.string()), std::string::npos) << table;
  EXPECT_NE(table.find("2: two-steps nominal (tank-sim, twin)"), std::string::npos) << table;
}

TEST(RunCompare, OneRunHasNoStatistics) {
  const tank::test::TempDir dir("compare");
  const std::string table = compare_runs({read_run_folder(write_run(dir, "a", 0.001))});
  EXPECT_EQ(table.find("mean"), std::string::npos) << table;
  EXPECT_NE(table.find("| step 1 (-> 0.3 m, 5-10 s) | max |e| mm | 1 |"), std::string::npos) << table;
}

TEST(RunCompare, AStepThatNeverSettledShowsAsNeverAndHasNoMean) {
  const tank::test::TempDir dir("compare");
  // 3 mm off a 0.1 m step: outside its 2 mm band throughout.
  const auto a = write_run(dir, "a", 0.003);
  const auto b = write_run(dir, "b", 0.0);
  const std::string table = compare_runs({read_run_folder(a), read_run_folder(b)});
  EXPECT_NE(table.find("| step 1 (-> 0.3 m, 5-10 s) | settling 2 % s | never | 0 | – | – | 0 .. never |"),
            std::string::npos)
      << table;
}

TEST(RunCompare, RunsOfAnotherScheduleAreRefusedNamingTheWindow) {
  const tank::test::TempDir dir("compare");
  const auto a = write_run(dir, "a", 0.001);
  const auto b = write_run(dir, "b", 0.001, 6.0);
  try {
    (void)compare_runs({read_run_folder(a), read_run_folder(b)});
    FAIL() << "compared runs of different schedules";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("setpoint_steps[0] spans 0-6"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not of one experiment"), std::string::npos) << e.what();
  }
}

TEST(RunCompare, AFolderThatIsNoRunIsNamed) {
  const tank::test::TempDir dir("compare");
  try {
    (void)read_run_folder(dir.path());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("manifest.json: cannot open"), std::string::npos) << e.what();
  }
  dir.write("manifest.json", "{");
  dir.write("metrics.json", "{}");
  try {
    (void)read_run_folder(dir.path());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("manifest.json: not JSON"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace tank::experiment
