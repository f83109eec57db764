// RunMetrics: the windows an experiment's schedule and faults define, the
// metrics over each, and the evidence of when each fault took effect.
#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"
#include "tank/experiment/run_metrics.hpp"

namespace tank::experiment {
namespace {

using config::Experiment;
using config::FaultSpec;
using config::FaultType;
using config::Scenario;

constexpr double kDt = 0.1;

Scenario scenario_of(double duration_s, std::vector<FaultSpec> faults = {}) {
  Scenario s;
  s.duration_s = duration_s;
  s.faults = std::move(faults);
  return s;
}

// Feeds level(t) for t in [0, duration) every kDt, with the setpoint given.
template <class Level, class Setpoint>
RunMetricsResult run(RunMetrics& m, double duration_s, Level level, Setpoint setpoint, FaultBits faults = 0) {
  const auto n = static_cast<std::uint64_t>(std::llround(duration_s / kDt));
  for (std::uint64_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * kDt;
    m.add({.cycle = k, .t_s = t, .level_m = level(t), .setpoint_m = setpoint(t), .saturated = false, .faults = faults});
  }
  return m.result();
}

TEST(RunMetrics, WithoutEntriesTheWholeRunIsOneStepFromTheFirstReadingToTheConfigsSetpoint) {
  const Scenario s = scenario_of(10.0);
  RunMetrics m(s, Experiment{}, 0.4, kDt);
  const auto r = run(m, 10.0, [](double) { return 0.1; }, [](double) { return 0.4; });
  ASSERT_EQ(r.setpoints().size(), 1U);
  const auto& w = r.setpoints()[0];
  EXPECT_DOUBLE_EQ(w.from_s, 0.0);
  EXPECT_DOUBLE_EQ(w.to_s, 10.0);
  EXPECT_DOUBLE_EQ(w.start_m, 0.1);
  EXPECT_DOUBLE_EQ(w.target_m, 0.4);
  EXPECT_NEAR(w.max_abs_error_m, 0.3, 1e-12);
  EXPECT_NEAR(w.iae_m_s, 0.3 * 10.0, 1e-9);
  EXPECT_NEAR(w.ise_m2_s, 0.09 * 10.0, 1e-9);
  EXPECT_TRUE(std::isnan(w.settling_2pct_s)) << "never within 2 % of the step";
  EXPECT_EQ(w.samples, 100U);
}

TEST(RunMetrics, EntriesSplitTheRunIntoStepsThatStartFromThePreviousTarget) {
  Experiment e;
  e.setpoint[0] = {.at_s = 2.0, .m = 0.3};
  e.setpoint[1] = {.at_s = 6.0, .m = 0.2};
  e.setpoint_count = 2;
  RunMetrics m(scenario_of(10.0), e, 0.4, kDt);
  const auto r = m.result();
  ASSERT_EQ(r.setpoints().size(), 3U);
  EXPECT_DOUBLE_EQ(r.setpoints()[0].to_s, 2.0);
  EXPECT_DOUBLE_EQ(r.setpoints()[0].target_m, 0.4);
  EXPECT_DOUBLE_EQ(r.setpoints()[1].from_s, 2.0);
  EXPECT_DOUBLE_EQ(r.setpoints()[1].to_s, 6.0);
  EXPECT_DOUBLE_EQ(r.setpoints()[1].start_m, 0.4);
  EXPECT_DOUBLE_EQ(r.setpoints()[2].start_m, 0.3);
  EXPECT_DOUBLE_EQ(r.setpoints()[2].to_s, 10.0);
}

TEST(RunMetrics, AnEntryAtZeroLeavesNoWindowForTheConfigsSetpoint) {
  Experiment e;
  e.setpoint[0] = {.at_s = 0.0, .m = 0.2};
  e.setpoint_count = 1;
  RunMetrics m(scenario_of(5.0), e, 0.4, kDt);
  const auto r = run(m, 5.0, [](double) { return 0.0; }, [](double) { return 0.2; });
  ASSERT_EQ(r.setpoints().size(), 1U);
  EXPECT_DOUBLE_EQ(r.setpoints()[0].target_m, 0.2);
  EXPECT_DOUBLE_EQ(r.setpoints()[0].start_m, 0.0) << "the first reading";
}

TEST(RunMetrics, OvershootCountsOnlyThePassBeyondTheTargetInTheStepsDirection) {
  Experiment e;
  e.setpoint[0] = {.at_s = 0.0, .m = 0.4};
  e.setpoint[1] = {.at_s = 10.0, .m = 0.2};
  e.setpoint_count = 2;
  RunMetrics m(scenario_of(20.0), e, 0.4, kDt);
  // Up to 0.41 in the upward step, down to 0.195 in the downward one, and
  // 0.1 m below target early in the upward step (not an overshoot).
  const auto r = run(
      m, 20.0,
      [](double t) { return t < 10.0 ? (t < 1.0 ? 0.3 : (t < 5.0 ? 0.41 : 0.4)) : (t < 15.0 ? 0.195 : 0.2); },
      [](double t) { return t < 10.0 ? 0.4 : 0.2; });
  ASSERT_EQ(r.setpoints().size(), 2U);
  EXPECT_NEAR(r.setpoints()[0].overshoot_m, 0.01, 1e-12);
  EXPECT_NEAR(r.setpoints()[1].overshoot_m, 0.005, 1e-12);
}

TEST(RunMetrics, SettlingIsWhenTheLevelLastEntersTheTwoPercentBandAndStays) {
  Experiment e;
  e.setpoint[0] = {.at_s = 0.0, .m = 0.3};
  e.setpoint[1] = {.at_s = 10.0, .m = 0.5};  // a 0.2 m step: the band is +-4 mm
  e.setpoint_count = 2;
  RunMetrics m(scenario_of(30.0), e, 0.3, kDt);
  // In the band at 13 s, out again 14-15 s, in for good from 16 s.
  const auto r = run(
      m, 30.0,
      [](double t) {
        if (t < 9.95) return 0.3;
        if (t < 12.95) return 0.45;
        if (t < 13.95) return 0.498;
        if (t < 15.95) return 0.49;
        return 0.503;
      },
      [](double t) { return t < 9.95 ? 0.3 : 0.5; });
  EXPECT_NEAR(r.setpoints()[1].settling_2pct_s, 6.0, 1e-9);
  EXPECT_NEAR(r.setpoints()[0].settling_2pct_s, 0.0, 1e-12) << "already in the band";
}

// A run that starts at its setpoint (the first reading a noise step away from
// it) holds, it does not step: its band is 2 % of the target, not 2 % of the
// 0.2 mm between them.
TEST(RunMetrics, AStepThatStartsWithinTheTargetsBandIsAHoldJudgedOnThatBand) {
  RunMetrics m(scenario_of(20.0), Experiment{}, 0.4, kDt);
  const auto r = run(
      m, 20.0, [](double t) { return t < 0.05 ? 0.4002 : (t < 10.0 ? 0.4015 : 0.3995); }, [](double) { return 0.4; });
  ASSERT_EQ(r.setpoints().size(), 1U);
  EXPECT_NEAR(r.setpoints()[0].start_m, 0.4002, 1e-12);
  EXPECT_NEAR(r.setpoints()[0].settling_2pct_s, 0.0, 1e-12) << "within 8 mm of 0.4 m throughout";
  // Outside the target's band at the end: never settled, as for any step.
  RunMetrics far(scenario_of(20.0), Experiment{}, 0.4, kDt);
  const auto f = run(far, 20.0, [](double t) { return t < 0.05 ? 0.4002 : 0.41; }, [](double) { return 0.4; });
  EXPECT_TRUE(std::isnan(f.setpoints()[0].settling_2pct_s));
}

TEST(RunMetrics, SamplesWithoutAReadingAreCountedAndLeftOutOfTheIntegrals) {
  const Scenario s = scenario_of(1.0);
  RunMetrics m(s, Experiment{}, 0.4, kDt);
  const auto r = run(m, 1.0, [](double t) { return t < 0.5 ? 0.4 : std::nan(""); }, [](double) { return 0.4; });
  EXPECT_EQ(r.whole.samples, 10U);
  EXPECT_EQ(r.whole.missing_samples, 5U);
  EXPECT_DOUBLE_EQ(r.whole.iae_m_s, 0.0);
  EXPECT_TRUE(std::isfinite(r.whole.max_abs_error_m));
}

TEST(RunMetrics, AFaultWindowRunsFromItsStartToItsEndOrTheRunsEnd) {
  FaultSpec loe{.type = FaultType::loss_of_effectiveness, .start_s = 2.0, .end_s = 4.0, .alpha = 0.7};
  FaultSpec leak{.type = FaultType::leak, .start_s = 8.0};  // end: never
  RunMetrics m(scenario_of(10.0, {loe, leak}), Experiment{}, 0.4, kDt);
  const auto r = run(m, 10.0, [](double t) { return t >= 2.0 && t < 4.0 ? 0.35 : 0.4; }, [](double) { return 0.4; });
  ASSERT_EQ(r.faults().size(), 2U);
  EXPECT_DOUBLE_EQ(r.faults()[0].to_s, 4.0);
  EXPECT_NEAR(r.faults()[0].max_abs_error_m, 0.05, 1e-12);
  EXPECT_NEAR(r.faults()[0].iae_m_s, 0.05 * 2.0, 1e-9);
  EXPECT_EQ(r.faults()[0].samples, 20U);
  EXPECT_DOUBLE_EQ(r.faults()[1].to_s, 10.0);
  EXPECT_EQ(r.faults()[1].samples, 20U);
}

TEST(RunMetrics, EvidenceRecordsTheFirstAndLastCycleEachFaultTookEffect) {
  const std::vector<FaultSpec> faults = {
      {.type = FaultType::loss_of_effectiveness, .start_s = 2.0, .end_s = 4.0, .alpha = 0.7},
      {.type = FaultType::sensor_bias, .start_s = 20.0, .end_s = 30.0, .offset_m = 0.01},  // after the end
  };
  RunMetrics m(scenario_of(10.0, faults), Experiment{}, 0.4, kDt);
  for (std::uint64_t k = 0; k < 100; ++k) {
    const double t = static_cast<double>(k) * kDt;
    const config::FaultMask active = t >= 2.0 && t < 4.0 ? config::fault_bit(FaultType::loss_of_effectiveness) : 0;
    m.add({.cycle = k, .t_s = t, .level_m = 0.4, .setpoint_m = 0.4, .faults = effective_faults(faults, t, active)});
  }
  const auto r = m.result();
  EXPECT_TRUE(r.evidence[0].took_effect());
  EXPECT_EQ(r.evidence[0].first_cycle, 20U);
  EXPECT_EQ(r.evidence[0].last_cycle, 39U);
  EXPECT_EQ(r.evidence[0].cycles, 20U);
  EXPECT_FALSE(r.evidence[1].took_effect());
}

TEST(RunMetrics, AFaultTakesEffectOnlyWhenItsTypeIsActiveInItsWindow) {
  const std::vector<FaultSpec> faults = {
      {.type = FaultType::leak, .start_s = 1.0, .end_s = 2.0, .area_m2 = 1e-5},
      {.type = FaultType::leak, .start_s = 5.0, .end_s = 6.0, .area_m2 = 1e-5},
  };
  const config::FaultMask leak = config::fault_bit(FaultType::leak);
  EXPECT_EQ(effective_faults(faults, 1.5, leak), 0b01U);
  EXPECT_EQ(effective_faults(faults, 5.5, leak), 0b10U);
  EXPECT_EQ(effective_faults(faults, 3.0, leak), 0U) << "a leak of another origin is not the experiment's";
  EXPECT_EQ(effective_faults(faults, 1.5, 0), 0U) << "scheduled, but not applied";
}

TEST(RunMetrics, AddingASampleAllocatesNothing) {
  Experiment e;
  e.setpoint[0] = {.at_s = 0.0, .m = 0.3};
  e.setpoint_count = 1;
  RunMetrics m(scenario_of(10.0, {{.type = FaultType::leak, .start_s = 1.0, .area_m2 = 1e-5}}), e, 0.3, kDt);
  tank::test::AllocationScope scope;
  for (std::uint64_t k = 0; k < 100; ++k) {
    m.add({.cycle = k, .t_s = static_cast<double>(k) * kDt, .level_m = 0.29, .setpoint_m = 0.3, .faults = 1});
  }
  (void)m.result();
  EXPECT_EQ(scope.allocations(), 0U);
  EXPECT_TRUE(tank::test::allocation_hooks_installed());
}

}  // namespace
}  // namespace tank::experiment
