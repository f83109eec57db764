// Experiment files (config/experiments/*.json): a scenario plus a schedule of
// setpoints and law switches. A valid schedule reads back exactly; every rule
// of the format is refused with its entry's path and the value found; every
// scenario file is a valid experiment, and a scenario reader refuses a
// schedule it would not play.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "config_test_support.hpp"
#include "tank/config/config.hpp"
#include "tank/config/experiment.hpp"
#include "tank/config/json_reader.hpp"
#include "tank/config/keys.hpp"

namespace {

using namespace tank::config::validation_test;
namespace cfg = tank::config;
using tank::control::ControlMode;
using testing::ElementsAre;
using testing::IsEmpty;

cfg::ExperimentRun experiment(const std::string& text) {
  return cfg::parse_experiment(kValidConfig, "tankd.json", text, "e.json");
}

std::vector<std::string> problems_of_experiment(const std::string& text) {
  return problems_of([&] { (void)experiment(text); });
}

constexpr const char* kStaircase = R"({
  "duration_s": 240,
  "setpoint": [
    {"at_s": 0, "m": 0.2},
    {"at_s": 60, "m": 0.4},
    {"at_s": 120, "m": 0.3},
    {"at_s": 180, "m": 0.5}
  ],
  "mode": [{"at_s": 0, "law": "active_ftc"}]
})";

void expect_staircase(const cfg::Experiment& e) {
  ASSERT_EQ(e.setpoint_count, 4U);
  const double at[] = {0.0, 60.0, 120.0, 180.0};
  const double m[] = {0.2, 0.4, 0.3, 0.5};
  for (std::size_t i = 0; i < 4; ++i) {
    SCOPED_TRACE(i);
    // Exactly the numbers the file writes: nothing is rounded or derived.
    EXPECT_EQ(e.setpoints()[i].at_s, at[i]);
    EXPECT_EQ(e.setpoints()[i].m, m[i]);
    EXPECT_EQ(e.setpoints()[i].ramp_s, 0.0) << "no ramp_s: a step";
  }
}

TEST(Experiment, AStaircaseReadsBackExactly) {
  const cfg::ExperimentRun run = experiment(kStaircase);
  expect_staircase(run.experiment);
  ASSERT_EQ(run.experiment.mode_count, 1U);
  EXPECT_EQ(run.experiment.mode_switches()[0].at_s, 0.0);
  EXPECT_EQ(run.experiment.mode_switches()[0].law, ControlMode::active_ftc);
  EXPECT_DOUBLE_EQ(run.scenario.duration_s, 240.0);
  EXPECT_TRUE(run.scenario.faults.empty());
}

TEST(Experiment, RampsAndLawSwitchesReadIntoTheirEntries) {
  const cfg::ExperimentRun run = experiment(R"({
    "duration_s": 300,
    "setpoint": [{"at_s": 10, "m": 0.3, "ramp_s": 20}, {"at_s": 30, "m": 0.45, "ramp_s": 0},
                 {"at_s": 200, "m": 0.25, "ramp_s": 100}],
    "mode": [{"at_s": 0, "law": "nominal"}, {"at_s": 100, "law": "ftc"}, {"at_s": 299.5, "law": "active_ftc"}]
  })");
  const cfg::Experiment& e = run.experiment;
  ASSERT_EQ(e.setpoint_count, 3U);
  // A ramp that ends exactly where the next entry starts, and one that ends
  // exactly at the end of the run, are valid.
  EXPECT_EQ(e.setpoints()[0].ramp_s, 20.0);
  EXPECT_EQ(e.setpoints()[1].m, 0.45);
  EXPECT_EQ(e.setpoints()[2].ramp_s, 100.0);
  ASSERT_EQ(e.mode_count, 3U);
  EXPECT_EQ(e.mode_switches()[0].law, ControlMode::nominal);
  EXPECT_EQ(e.mode_switches()[1].law, ControlMode::ftc);
  EXPECT_EQ(e.mode_switches()[2].at_s, 299.5);
  EXPECT_EQ(e.mode_switches()[2].law, ControlMode::active_ftc);
}

TEST(Experiment, AScheduleFillsItsCapacityExactly) {
  cfg::Json doc = {{"duration_s", 1000}};
  doc["setpoint"] = cfg::Json::array();
  for (std::size_t i = 0; i < cfg::kMaxSetpointSteps; ++i)
    doc["setpoint"].push_back(cfg::Json{{"at_s", i}, {"m", 0.3}});
  doc["mode"] = cfg::Json::array();
  for (std::size_t i = 0; i < cfg::kMaxModeSwitches; ++i) doc["mode"].push_back(cfg::Json{{"at_s", i}, {"law", "ftc"}});
  const cfg::ExperimentRun run = experiment(doc.dump());
  EXPECT_EQ(run.experiment.setpoint_count, cfg::kMaxSetpointSteps);
  EXPECT_EQ(run.experiment.mode_count, cfg::kMaxModeSwitches);
  EXPECT_EQ(run.experiment.setpoints().back().at_s, static_cast<double>(cfg::kMaxSetpointSteps - 1));
}

TEST(Experiment, SetpointsAreJudgedByTheConfigTheRunUsesWithItsOverrides) {
  // 0.58 is outside the config's [0.05, 0.55], inside the overridden limits.
  const cfg::ExperimentRun run = experiment(R"({
    "duration_s": 100,
    "overrides": {"control": {"setpoint_max_m": 0.58}},
    "setpoint": [{"at_s": 10, "m": 0.58}]
  })");
  EXPECT_EQ(run.experiment.setpoints()[0].m, 0.58);
  EXPECT_EQ(run.config.commands.setpoint_max_m, 0.58);
}

TEST(Experiment, AScenarioIsAnExperimentWithAnEmptySchedule) {
  constexpr const char* kScenario = R"({"duration_s": 150, "overrides": {"sim": {"input_delay_s": 1}},
    "faults": [{"type": "leak", "area_m2": 1e-5, "start_s": 80, "end_s": 90}]})";
  const cfg::Run as_scenario = cfg::parse_run(kValidConfig, "tankd.json", kScenario, "s.json");
  const cfg::ExperimentRun as_experiment = experiment(kScenario);
  EXPECT_TRUE(as_experiment.experiment.empty());
  EXPECT_EQ(as_experiment.scenario.duration_s, as_scenario.scenario.duration_s);
  ASSERT_EQ(as_experiment.scenario.faults.size(), 1U);
  EXPECT_EQ(as_experiment.scenario.faults[0].area_m2, 1e-5);
  EXPECT_EQ(as_experiment.scenario.faults[0].start_s, 80.0);
  EXPECT_EQ(as_experiment.config.sim.input_delay_s, 1.0);
  EXPECT_THAT(cfg::changed_keys(as_scenario.config, as_experiment.config), IsEmpty());
}

TEST(Experiment, AnEmptyListIsNoSchedule) {
  EXPECT_TRUE(experiment(R"({"duration_s": 10, "setpoint": [], "mode": []})").experiment.empty());
}

// A scenario reader plays no schedule: it refuses one instead of dropping it.
TEST(ScenarioReader, RefusesAnExperimentsSchedule) {
  const auto problems = problems_of([] { (void)cfg::parse_run(kValidConfig, "tankd.json", kStaircase, "s.json"); });
  EXPECT_THAT(problems, ElementsAre("setpoint is only read from an experiment file: a scenario plays no setpoint "
                                    "schedule",
                                    "mode is only read from an experiment file: a scenario plays no mode schedule"));
}

// ---------------------------------------------------------------------------
// Malformed experiments, through parse_experiment(valid config, "tankd.json",
// text, "e.json"): each problem exactly, with the entry's path and the value.

class MalformedExperiment : public testing::TestWithParam<BadDocument> {};

TEST_P(MalformedExperiment, IsRejectedWithEveryProblemNamed) {
  const BadDocument& doc = GetParam();
  EXPECT_THAT(problems_of_experiment(doc.text), testing::UnorderedElementsAreArray(doc.problems));
}

const BadDocument kMalformedExperiments[] = {
    // The lists' shape.
    {"SetpointNotAnArray",
     R"({"duration_s": 240, "setpoint": {"at_s": 0, "m": 0.2}})",
     {"setpoint must be an array of {at_s, m, ramp_s} objects, got an object"}},
    {"ModeNotAnArray",
     R"({"duration_s": 240, "mode": "active_ftc"})",
     {R"(mode must be an array of {at_s, law} objects, got "active_ftc")"}},
    {"SetpointEntryNotAnObject",
     R"({"duration_s": 240, "setpoint": [{"at_s": 0, "m": 0.2}, 0.4]})",
     {"setpoint[1] must be an object, got 0.4"}},

    // A setpoint entry's own fields.
    {"SetpointWithoutAt",
     R"({"duration_s": 240, "setpoint": [{"m": 0.2}]})",
     {"setpoint[0].at_s is required (a number >= 0)"}},
    {"SetpointWithoutM",
     R"({"duration_s": 240, "setpoint": [{"at_s": 0}]})",
     {"setpoint[0].m is required (a number in [0, 2])"}},
    {"NegativeAt",
     R"({"duration_s": 240, "setpoint": [{"at_s": -1, "m": 0.2}]})",
     {"setpoint[0].at_s must be >= 0, got -1"}},
    {"MAsString",
     R"({"duration_s": 240, "setpoint": [{"at_s": 0, "m": "0.2"}]})",
     {R"(setpoint[0].m must be a number, got "0.2")"}},
    {"MAboveAnyLevel",
     R"({"duration_s": 240, "setpoint": [{"at_s": 0, "m": 3}]})",
     {"setpoint[0].m must be in [0, 2], got 3"}},
    {"NegativeRamp",
     R"({"duration_s": 240, "setpoint": [{"at_s": 0, "m": 0.2, "ramp_s": -5}]})",
     {"setpoint[0].ramp_s must be >= 0, got -5"}},
    {"MisspeltRampInThirdEntry",
     R"({"duration_s": 240, "setpoint": [{"at_s": 0, "m": 0.2}, {"at_s": 60, "m": 0.4},
                                          {"at_s": 120, "m": 0.3, "ramp": 10}]})",
     {"setpoint[2].ramp is not a known key (did you mean ramp_s?)"}},
    {"UnknownKeyInSetpointEntry",
     R"({"duration_s": 240, "setpoint": [{"at_s": 0, "m": 0.2, "law": "ftc"}]})",
     {"setpoint[0].law is not a known key (known here: at_s, m, ramp_s)"}},

    // The order and the end of the run.
    {"SetpointAtEqualToPrevious",
     R"({"duration_s": 240, "setpoint": [{"at_s": 0, "m": 0.2}, {"at_s": 120, "m": 0.4}, {"at_s": 120, "m": 0.3}]})",
     {"setpoint[2].at_s must be > setpoint[1].at_s (120), got 120"}},
    {"SetpointAtBeforePrevious",
     R"({"duration_s": 240, "setpoint": [{"at_s": 60, "m": 0.2}, {"at_s": 30.5, "m": 0.4}]})",
     {"setpoint[1].at_s must be > setpoint[0].at_s (60), got 30.5"}},
    {"SetpointAtTheEndOfTheRun",
     R"({"duration_s": 240, "setpoint": [{"at_s": 0, "m": 0.2}, {"at_s": 240, "m": 0.4}]})",
     {"setpoint[1].at_s must be < duration_s (240), got 240"}},
    {"SetpointAfterTheEndOfTheRun",
     R"({"duration_s": 240, "setpoint": [{"at_s": 300, "m": 0.2}]})",
     {"setpoint[0].at_s must be < duration_s (240), got 300"}},
    {"OrderNotJudgedAgainstAnInvalidEntry",
     R"({"duration_s": 240, "setpoint": [{"at_s": "x", "m": 0.2}, {"at_s": 10, "m": 0.4}]})",
     {R"(setpoint[0].at_s must be a number, got "x")"}},
    {"EndNotJudgedAgainstAnInvalidDuration",
     R"({"duration_s": 0, "setpoint": [{"at_s": 300, "m": 0.2, "ramp_s": 50}], "mode": [{"at_s": 300, "law": "ftc"}]})",
     {"duration_s must be in (0, 1e+06], got 0"}},

    // Ramps.
    {"RampPastTheNextEntry",
     R"({"duration_s": 240, "setpoint": [{"at_s": 0, "m": 0.2}, {"at_s": 60, "m": 0.4, "ramp_s": 70},
                                          {"at_s": 120, "m": 0.3}]})",
     {"setpoint[1].ramp_s must be <= setpoint[2].at_s - setpoint[1].at_s = 60, got 70"}},
    {"RampPastTheEndOfTheRun",
     R"({"duration_s": 240, "setpoint": [{"at_s": 180, "m": 0.5, "ramp_s": 60.5}]})",
     {"setpoint[0].ramp_s must be <= duration_s - setpoint[0].at_s = 60, got 60.5"}},

    // The config's setpoint limits.
    {"SetpointAboveTheConfigsLimit",
     R"({"duration_s": 240, "setpoint": [{"at_s": 0, "m": 0.2}, {"at_s": 60, "m": 0.6}]})",
     {"setpoint[1].m must be in [control.setpoint_min_m, control.setpoint_max_m] = [0.05, 0.55], got 0.6"}},
    {"SetpointBelowTheConfigsLimit",
     R"({"duration_s": 240, "setpoint": [{"at_s": 0, "m": 0.01}]})",
     {"setpoint[0].m must be in [control.setpoint_min_m, control.setpoint_max_m] = [0.05, 0.55], got 0.01"}},
    {"SetpointAboveTheOverriddenLimit",
     R"({"duration_s": 240, "overrides": {"control": {"setpoint_max_m": 0.45}},
         "setpoint": [{"at_s": 0, "m": 0.5}]})",
     {"setpoint[0].m must be in [control.setpoint_min_m, control.setpoint_max_m] = [0.05, 0.45], got 0.5"}},
    {"LimitsNotJudgedWhenTheOverridesAreInvalid",
     R"({"duration_s": 240, "overrides": {"control": {"setpoint_max_m": -1}},
         "setpoint": [{"at_s": 0, "m": 0.6}]})",
     {"overrides.control.setpoint_max_m must be in [0, 2], got -1"}},

    // Law switches.
    {"UnknownLaw",
     R"({"duration_s": 240, "mode": [{"at_s": 0, "law": "pid"}]})",
     {"mode[0].law must be one of " + kModes + R"(, got "pid")"}},
    {"SwitchWithoutLaw",
     R"({"duration_s": 240, "mode": [{"at_s": 0}]})",
     {"mode[0].law is required (one of " + kModes + ")"}},
    {"SwitchWithoutAt",
     R"({"duration_s": 240, "mode": [{"law": "ftc"}]})",
     {"mode[0].at_s is required (a number >= 0)"}},
    {"UnknownKeyInModeEntry",
     R"({"duration_s": 240, "mode": [{"at_s": 0, "law": "ftc", "m": 0.3}]})",
     {"mode[0].m is not a known key (known here: at_s, law)"}},
    {"SwitchAtEqualToPrevious",
     R"({"duration_s": 240, "mode": [{"at_s": 50, "law": "nominal"}, {"at_s": 50, "law": "ftc"}]})",
     {"mode[1].at_s must be > mode[0].at_s (50), got 50"}},
    {"SwitchAtTheEndOfTheRun",
     R"({"duration_s": 240, "mode": [{"at_s": 240, "law": "ftc"}]})",
     {"mode[0].at_s must be < duration_s (240), got 240"}},

    // Everything at once, each problem once.
    {"SeveralProblemsAllReported",
     R"({"duration_s": 100,
         "faults": [{"type": "leak"}],
         "setpoint": [{"at_s": 0, "m": 0.7, "ramp_s": 20}, {"at_s": 10, "m": 0.3}, {"at_s": 5, "m": 0.3, "hold_s": 1}],
         "mode": [{"at_s": 10, "law": "ftc"}, {"at_s": 100, "law": "off"}]})",
     {"faults[0].area_m2 is required (a number > 0)",
      "setpoint[0].m must be in [control.setpoint_min_m, control.setpoint_max_m] = [0.05, 0.55], got 0.7",
      "setpoint[0].ramp_s must be <= setpoint[1].at_s - setpoint[0].at_s = 10, got 20",
      "setpoint[2].hold_s is not a known key (known here: at_s, m, ramp_s)",
      "setpoint[2].at_s must be > setpoint[1].at_s (10), got 5",
      "mode[1].law must be one of " + kModes + R"(, got "off")", "mode[1].at_s must be < duration_s (100), got 100"}},
};

INSTANTIATE_TEST_SUITE_P(ExperimentDocuments, MalformedExperiment, testing::ValuesIn(kMalformedExperiments), case_name);

TEST(Experiment, TooManyEntriesAreRefusedNamingTheLimit) {
  cfg::Json doc = {{"duration_s", 1000}};
  doc["setpoint"] = cfg::Json::array();
  for (std::size_t i = 0; i <= cfg::kMaxSetpointSteps; ++i)
    doc["setpoint"].push_back(cfg::Json{{"at_s", i}, {"m", 0.3}});
  doc["mode"] = cfg::Json::array();
  for (std::size_t i = 0; i <= cfg::kMaxModeSwitches; ++i)
    doc["mode"].push_back(cfg::Json{{"at_s", i}, {"law", "ftc"}});
  EXPECT_THAT(problems_of_experiment(doc.dump()), ElementsAre("setpoint must have at most 64 entries, got 65",
                                                              "mode must have at most 16 entries, got 17"));
}

// ---------------------------------------------------------------------------
// The entries' table: the reader knows exactly its fields, with their ranges.

TEST(ScheduleEntryKeys, TheReaderKnowsExactlyTheTablesFields) {
  for (const auto& list : cfg::scenario_keys()) {
    if (list.entries.empty()) continue;
    SCOPED_TRACE(std::string(list.key));
    EXPECT_TRUE(list.experiment_only);
    EXPECT_GT(list.max_items, 0U);
    std::vector<std::string> known;
    cfg::Json entry = {{"qqqqqqqqqqqq", 1}};
    for (const auto& f : list.entries) {
      known.emplace_back(f.key);
      if (!f.choices.empty()) {
        entry[std::string(f.key)] = std::string(f.choices[0]);
      } else {
        entry[std::string(f.key)] = f.key == "m" ? 0.3 : f.range.lo;  // in range, and valid in a 10 s run
      }
    }
    std::sort(known.begin(), known.end());
    std::string names;
    for (const auto& k : known) names += (names.empty() ? "" : ", ") + k;
    const cfg::Json doc = {{"duration_s", 10}, {std::string(list.key), {entry}}};
    EXPECT_THAT(problems_of_experiment(doc.dump()),
                ElementsAre(std::string(list.key) + "[0].qqqqqqqqqqqq is not a known key (known here: " + names + ")"));
  }
}

TEST(ScheduleEntryKeys, EveryRequiredFieldIsRequiredWithItsRangeOrChoices) {
  for (const auto& list : cfg::scenario_keys()) {
    for (const auto& f : list.entries) {
      if (!f.required) continue;
      const cfg::Json doc = {{"duration_s", 10}, {std::string(list.key), {cfg::Json::object()}}};
      const std::string what = f.choices.empty() ? "a number " + f.range.text() : "one of " + one_of(f.choices);
      EXPECT_THAT(
          problems_of_experiment(doc.dump()),
          testing::Contains(std::string(list.key) + "[0]." + std::string(f.key) + " is required (" + what + ")"));
    }
  }
}

TEST(ScheduleEntryKeys, TheLawsAreTheControlModesTable) {
  const auto& law = cfg::entry_key(cfg::ScenarioKeyRole::mode, "law");
  ASSERT_EQ(law.choices.size(), tank::control::kControlModeCount);
  for (const auto& row : tank::control::kControlModes) {
    const cfg::Json doc = {{"duration_s", 10}, {"mode", {{{"at_s", 1}, {"law", std::string(row.name)}}}}};
    EXPECT_EQ(experiment(doc.dump()).experiment.mode_switches()[0].law, row.value) << row.name;
  }
}

// ---------------------------------------------------------------------------
// The shipped files.

std::vector<fs::path> json_files_in(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file() && entry.path().extension() == ".json") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(ShippedExperiments, EveryFileLoadsWithTheShippedConfigAndHasASchedule) {
  const auto files = json_files_in(kSourceDir / "config" / "experiments");
  ASSERT_FALSE(files.empty());
  for (const auto& file : files) {
    SCOPED_TRACE(file.string());
    try {
      const cfg::ExperimentRun run = cfg::load_experiment(kSourceDir / "config" / "tankd.json", file);
      EXPECT_EQ(run.scenario.name, file.stem().string());
      EXPECT_FALSE(run.experiment.empty()) << "a shipped experiment without a schedule belongs in config/scenarios";
    } catch (const ConfigError& e) {
      ADD_FAILURE() << e.what();
    }
  }
}

TEST(ShippedExperiments, TheStaircaseIsTheStaircase) {
  const cfg::ExperimentRun run = cfg::load_experiment(kSourceDir / "config" / "tankd.json",
                                                      kSourceDir / "config" / "experiments" / "staircase.json");
  expect_staircase(run.experiment);
  EXPECT_EQ(run.experiment.mode_count, 0U) << "the law is the config's (tank-sim --mode): one file for every law";
  EXPECT_DOUBLE_EQ(run.scenario.duration_s, 240.0);
}

TEST(ShippedExperiments, TheStaircaseBehindAPipeIsTheStaircaseWithTauHatEqualToTau) {
  for (const double tau : {2.0, 4.0}) {
    const auto name = "staircase-pipe" + std::to_string(static_cast<int>(tau)) + "s.json";
    SCOPED_TRACE(name);
    const cfg::ExperimentRun run =
        cfg::load_experiment(kSourceDir / "config" / "tankd.json", kSourceDir / "config" / "experiments" / name);
    expect_staircase(run.experiment);
    EXPECT_EQ(run.config.sim.input_delay_s, tau);
    EXPECT_EQ(run.config.control.input_delay_s, tau);
  }
}

TEST(ShippedExperiments, EveryShippedScenarioIsAValidExperimentWithAnEmptySchedule) {
  const auto files = json_files_in(kSourceDir / "config" / "scenarios");
  ASSERT_FALSE(files.empty());
  for (const auto& file : files) {
    SCOPED_TRACE(file.string());
    try {
      const cfg::ExperimentRun as_experiment = cfg::load_experiment(kSourceDir / "config" / "tankd.json", file);
      const cfg::Run as_scenario = cfg::load_run(kSourceDir / "config" / "tankd.json", file);
      EXPECT_TRUE(as_experiment.experiment.empty());
      EXPECT_EQ(as_experiment.scenario.name, as_scenario.scenario.name);
      EXPECT_EQ(as_experiment.scenario.faults.size(), as_scenario.scenario.faults.size());
      EXPECT_EQ(as_experiment.scenario.bus_faults.size(), as_scenario.scenario.bus_faults.size());
      EXPECT_THAT(cfg::changed_keys(as_scenario.config, as_experiment.config), IsEmpty());
    } catch (const ConfigError& e) {
      ADD_FAILURE() << e.what();
    }
  }
}

TEST(LoadExperiment, NamesAFileThatCannotBeRead) {
  const fs::path missing = kSourceDir / "config" / "experiments" / "no-such-experiment.json";
  EXPECT_THAT(problems_of([&] { (void)cfg::load_experiment(kSourceDir / "config" / "tankd.json", missing); }),
              ElementsAre(StartsWith(missing.string() + ": cannot open: ")));
}


// A running tankd judges an experiment against the configuration it runs on.
cfg::LiveExperiment live(const cfg::Config& running, const std::string& text) {
  return cfg::parse_live_experiment(running, text, "e.json");
}

TEST(LiveExperiment, ReadsTheScheduleAndFaultsAsTheFileReaderDoes) {
  const cfg::Config running = cfg::parse_config(kValidConfig);
  const cfg::LiveExperiment e = live(running, kStaircase);
  expect_staircase(e.experiment);
  EXPECT_DOUBLE_EQ(e.scenario.duration_s, 240.0);
  const cfg::ExperimentRun from_file = experiment(kStaircase);
  EXPECT_EQ(e.experiment.setpoint_count, from_file.experiment.setpoint_count);
}

TEST(LiveExperiment, JudgesSetpointsByTheRunningConfigsLimits) {
  cfg::Config running = cfg::parse_config(kValidConfig);
  running.commands.setpoint_max_m = 0.45;  // e.g. a rig whose tank is shorter than the file's config says
  const auto problems = problems_of([&] { (void)live(running, kStaircase); });
  EXPECT_THAT(problems, ElementsAre(HasSubstr("setpoint[3].m must be in [control.setpoint_min_m, "
                                              "control.setpoint_max_m] = [0.05, 0.45], got 0.5")));
}

TEST(LiveExperiment, RefusesOverridesNamingThemAndTankSim) {
  const cfg::Config running = cfg::parse_config(kValidConfig);
  const auto problems =
      problems_of([&] { (void)live(running, R"({"duration_s": 10, "overrides": {"sim": {"input_delay_s": 2}}})"); });
  ASSERT_EQ(problems.size(), 1U);
  EXPECT_THAT(problems[0], StartsWith("overrides must be empty for tankd"));
  EXPECT_THAT(problems[0], HasSubstr("tank-sim"));
}

TEST(LiveExperiment, AcceptsAnEmptyOverridesObject) {
  const cfg::Config running = cfg::parse_config(kValidConfig);
  EXPECT_NO_THROW((void)live(running, R"({"duration_s": 10, "overrides": {}})"));
}

TEST(LiveExperiment, RefusesBusFaults) {
  const cfg::Config running = cfg::parse_config(kValidConfig);
  const auto problems = problems_of(
      [&] { (void)live(running, R"({"duration_s": 10, "bus_faults": [{"type": "drop", "start_s": 1}]})"); });
  EXPECT_THAT(problems, ElementsAre(StartsWith("bus_faults must be empty for tankd")));
}

TEST(LiveExperiment, NamesEveryProblemWithItsKeyPath) {
  const cfg::Config running = cfg::parse_config(kValidConfig);
  const auto problems = problems_of([&] {
    (void)live(running, R"({"duration_s": 10, "setpoint": [{"at_s": 12, "m": 0.3}],
                            "faults": [{"type": "loss_of_effectiveness", "alpha": 2, "start_s": 1}]})");
  });
  EXPECT_THAT(problems, testing::UnorderedElementsAre(StartsWith("faults[0].alpha"), StartsWith("setpoint[0].at_s must be < duration_s")));
}

}  // namespace
