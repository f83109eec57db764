// Validation of scenario files (config/scenarios/*.json) and of a run (config
// and scenario together): every malformed document is rejected with every
// problem named.
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "config_test_support.hpp"
#include "tank/config/config.hpp"

namespace {

using namespace tank::config::validation_test;

// ---------------------------------------------------------------------------
// Malformed scenario documents, through parse_run(valid config, "tankd.json",
// text, "s.json").

class MalformedScenario : public testing::TestWithParam<BadDocument> {};

TEST_P(MalformedScenario, IsRejectedWithEveryProblemNamed) {
  const BadDocument& doc = GetParam();
  const auto problems =
      problems_of([&] { (void)tank::config::parse_run(kValidConfig, "tankd.json", doc.text, "s.json"); });
  EXPECT_THAT(problems, testing::UnorderedElementsAreArray(doc.problems));
}

const BadDocument kMalformedScenarios[] = {
    // The scenario itself.
    {"MissingDuration", R"({"name": "x", "faults": []})", {"duration_s is required (a number in (0, 1e+06])"}},
    {"ZeroDuration", R"({"duration_s": 0})", {"duration_s must be in (0, 1e+06], got 0"}},
    {"DurationAsString", R"({"duration_s": "150"})", {R"(duration_s must be a number, got "150")"}},
    {"NameAsNumber", R"({"name": 5, "duration_s": 150})", {"name must be a string, got 5"}},
    {"UnknownScenarioKey",
     R"({"duration_s": 150, "fault": []})",
     {"fault is not a known key (did you mean faults?)"}},
    {"ScenarioNotAnObject", R"([{"duration_s": 150}])", {"s.json: the document must be an object, got an array"}},
    {"ScenarioSyntaxError",
     "{\n  \"duration_s\": 150,\n  \"faults\": [\n    {\"type\": \"leak\" \"area_m2\": 1e-5}\n  ]\n}",
     {AllOf(StartsWith("s.json: invalid JSON: "), HasSubstr("line 4"))}},
    {"ScenarioDuplicateFaultKey",
     R"({"duration_s": 150, "faults": [
          {"type": "leak", "area_m2": 1e-5},
          {"type": "loss_of_effectiveness", "alpha": 0.7, "alpha": 0.8}]})",
     {R"(s.json: duplicate key "faults[1].alpha")"}},

    // faults.
    {"FaultsNotAnArray",
     R"({"duration_s": 150, "faults": {"type": "leak", "area_m2": 1e-5}})",
     {"faults must be an array of fault objects, got an object"}},
    {"FaultNotAnObject", R"({"duration_s": 150, "faults": [42]})", {"faults[0] must be an object, got 42"}},
    {"SensorAndPumpFaultParametersRequiredAndInRange",
     R"({"duration_s": 150, "faults": [
          {"type": "sensor_bias"},
          {"type": "sensor_drift", "rate_m_s": 2},
          {"type": "sensor_spike", "amplitude_m": 0.1},
          {"type": "pump_stuck", "flow_m3_s": -1e-5},
          {"type": "flow_sensor_bias", "offset_m3_s": "1e-5"},
          {"type": "pump_dead", "alpha": 0.5}]})",
     {"faults[0].offset_m is required (a number in [-2, 2])", "faults[1].rate_m_s must be in [-1, 1], got 2",
      "faults[2].period_s is required (a number > 0)", "faults[3].flow_m3_s must be in [0, 1], got -1e-05",
      R"(faults[4].offset_m3_s must be a number, got "1e-5")",
      "faults[5].alpha is not a known key (known here: end_s, name, start_s, type)"}},
    {"FaultMissingType",
     R"({"duration_s": 150, "faults": [{"alpha": 0.7, "start_s": 80}]})",
     {"faults[0].type is required (one of " + kFaultTypes + ")"}},
    {"UnknownFaultType",
     R"({"duration_s": 150, "faults": [{"type": "bias", "amplitude_m3_s": 1e-5}]})",
     {"faults[0].type must be one of " + kFaultTypes + R"(, got "bias")"}},
    {"FaultTypeAsNumber",
     R"({"duration_s": 150, "faults": [{"type": 1}]})",
     {"faults[0].type must be one of " + kFaultTypes + ", got 1"}},
    {"AlphaZero",
     R"({"duration_s": 150, "faults": [{"type": "loss_of_effectiveness", "alpha": 0}]})",
     {"faults[0].alpha must be in (0, 1], got 0"}},
    {"AlphaAboveOne",
     R"({"duration_s": 150, "faults": [{"type": "loss_of_effectiveness", "alpha": 1.5}]})",
     {"faults[0].alpha must be in (0, 1], got 1.5"}},
    {"LossOfEffectivenessWithoutAlpha",
     R"({"duration_s": 150, "faults": [{"type": "loss_of_effectiveness", "start_s": 80}]})",
     {"faults[0].alpha is required (a number in (0, 1])"}},
    {"NegativeLeakArea",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": -1e-5}]})",
     {"faults[0].area_m2 must be > 0, got -1e-05"}},
    {"LeakWithoutArea",
     R"({"duration_s": 150, "faults": [{"type": "leak"}]})",
     {"faults[0].area_m2 is required (a number > 0)"}},
    {"AdditiveWithoutAmplitude",
     R"({"duration_s": 150, "faults": [{"type": "additive", "period_s": 10}]})",
     {"faults[0].amplitude_m3_s is required (a number in [-1, 1])"}},
    {"AdditiveZeroPeriod",
     R"({"duration_s": 150, "faults": [{"type": "additive", "amplitude_m3_s": 2e-5, "period_s": 0}]})",
     {"faults[0].period_s must be > 0, got 0"}},
    {"EndEqualToStart",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "start_s": 80, "end_s": 80}]})",
     {"faults[0].end_s must be > start_s (80), got 80"}},
    {"EndBeforeStart",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "start_s": 90, "end_s": 80.5}]})",
     {"faults[0].end_s must be > start_s (90), got 80.5"}},
    {"EndZeroWithDefaultStart",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "end_s": 0}]})",
     {"faults[0].end_s must be > start_s (0 by default), got 0"}},
    {"NegativeStartNotComparedWithEnd",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "start_s": -5, "end_s": 0}]})",
     {"faults[0].start_s must be >= 0, got -5"}},
    {"MisspelledKeyInFault",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "strat_s": 80}]})",
     {"faults[0].strat_s is not a known key (did you mean start_s?)"}},
    {"ParameterOfAnotherFaultType",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "alpha": 0.7}]})",
     {"faults[0].alpha is not a known key (known here: area_m2, end_s, name, start_s, type)"}},
    {"SecondFaultNamedByIndex",
     R"({"duration_s": 150, "faults": [
          {"type": "leak", "area_m2": 1e-5},
          {"type": "loss_of_effectiveness", "alpha": -0.2}]})",
     {"faults[1].alpha must be in (0, 1], got -0.2"}},

    // overrides.
    {"OverridesNotAnObject",
     R"({"duration_s": 150, "overrides": [1]})",
     {"overrides must be an object (a partial config), got an array"}},
    {"OverridesValueOutOfRange",
     R"({"duration_s": 150, "overrides": {"sim": {"input_delay_s": 90}}})",
     {"overrides.sim.input_delay_s must be in [0, 60], got 90"}},
    {"OverridesMisspelledKey",
     R"({"duration_s": 150, "overrides": {"sim": {"inputdelay_s": 1}}})",
     {"overrides.sim.inputdelay_s is not a known key (did you mean input_delay_s?)"}},
    {"OverridesSectionNotAnObject",
     R"({"duration_s": 150, "overrides": {"model": 1}})",
     {"overrides.model must be an object, got 1"}},
    {"OverridesUnknownSection",
     R"({"duration_s": 150, "overrides": {"pump": {}}})",
     {"overrides.pump is not a known key (known here: $schema, control, diagnosis, driver, experiment, loop, model, monitor, "
      "plant, safety, sim, telemetry)"}},
    {"OverridesBreakConsistency",
     R"({"duration_s": 150, "overrides": {"model": {"delay_s": 60}, "sim": {"step_s": 1e-6}}})",
     {"model.delay_s / sim.step_s must be <= 1e7 (history length), got 60000000.0"}},

    // Everything at once.
    {"BusFaultUnknownType", R"({"duration_s": 10, "bus_faults": [{"type": "jam"}]})",
     {"bus_faults[0].type must be one of " + kBusFaultTypes + R"(, got "jam")"}},
    {"BusFaultWithParameter", R"({"duration_s": 10, "bus_faults": [{"type": "drop", "flow_m3_s": 1e-3}]})",
     {"bus_faults[0].flow_m3_s is not a known key (known here: end_s, name, start_s, type)"}},
    {"SeveralErrorsAllReported",
     R"({
       "duration_s": -1,
       "overrides": {"control": {"mode": "off"}},
       "faults": [
         {"type": "loss_of_effectiveness", "alpha": 1.5, "start_s": 80, "end_s": 70},
         {"type": "leak", "area_m2": 0},
         {"type": "additive"},
         {"kind": "leak"}
       ]
     })",
     {"duration_s must be in (0, 1e+06], got -1", "overrides.control.mode must be one of " + kModes + R"(, got "off")",
      "faults[0].end_s must be > start_s (80), got 70", "faults[0].alpha must be in (0, 1], got 1.5",
      "faults[1].area_m2 must be > 0, got 0", "faults[2].amplitude_m3_s is required (a number in [-1, 1])",
      "faults[3].type is required (one of " + kFaultTypes + ")",
      "faults[3].kind is not a known key (known here: alpha, amplitude_m, amplitude_m3_s, area_m2, end_s, flow_m3_s, "
      "name, noise_m, offset_m, offset_m3_s, period_s, rate_m_s, start_s, type)"}},
};

INSTANTIATE_TEST_SUITE_P(ScenarioDocuments, MalformedScenario, testing::ValuesIn(kMalformedScenarios), case_name);

TEST(ParseRun, ReportsSyntaxErrorsOfBothDocuments) {
  const auto problems = problems_of([] { (void)tank::config::parse_run("{", "tankd.json", "[", "s.json"); });
  ASSERT_EQ(problems.size(), 2U);
  EXPECT_THAT(problems[0], AllOf(StartsWith("tankd.json: invalid JSON: "), HasSubstr("line 1")));
  EXPECT_THAT(problems[1], AllOf(StartsWith("s.json: invalid JSON: "), HasSubstr("line 1")));
}

TEST(ParseRun, ReportsProblemsOfConfigAndScenarioTogether) {
  const auto problems = problems_of([] {
    (void)tank::config::parse_run(R"({"model": {"tank_area_m2": -1}})", "tankd.json",
                                  R"({"duration_s": 150, "faults": [{"type": "leak"}]})", "s.json");
  });
  EXPECT_THAT(problems, testing::ElementsAre("model.tank_area_m2 must be > 0, got -1",
                                             "faults[0].area_m2 is required (a number > 0)"));
}

TEST(ConfigError, WhatJoinsEveryProblemOnItsOwnLine) {
  const ConfigError e({"first problem", "second problem"});
  EXPECT_STREQ(e.what(), "first problem\nsecond problem");
  EXPECT_THAT(e.problems(), testing::ElementsAre("first problem", "second problem"));
}

}  // namespace
