// SchedulePlayer: the setpoint and law an experiment's schedule puts in
// effect at each time, as experiment.hpp defines them.
#include <gtest/gtest.h>

#include <cmath>

#include "tank/experiment/schedule_player.hpp"

namespace tank::experiment {
namespace {

using config::Experiment;
using control::ControlMode;

Experiment staircase_with_ramp() {
  Experiment e;
  e.setpoint[0] = {.at_s = 0.0, .m = 0.2};
  e.setpoint[1] = {.at_s = 60.0, .m = 0.4, .ramp_s = 20.0};
  e.setpoint[2] = {.at_s = 120.0, .m = 0.3};
  e.setpoint_count = 3;
  e.mode[0] = {.at_s = 30.0, .law = ControlMode::ftc};
  e.mode[1] = {.at_s = 90.0, .law = ControlMode::active_ftc};
  e.mode_count = 2;
  return e;
}

TEST(SchedulePlayer, BeforeTheFirstEntryTheConfigsSetpointAndLawHold) {
  Experiment e;
  e.setpoint[0] = {.at_s = 10.0, .m = 0.2};
  e.setpoint_count = 1;
  SchedulePlayer p(e, 0.35, ControlMode::nominal);
  const auto now = p.at(9.999);
  EXPECT_DOUBLE_EQ(now.setpoint_m, 0.35);
  EXPECT_EQ(now.mode, ControlMode::nominal);
  EXPECT_EQ(now.setpoint_entry, -1);
  EXPECT_EQ(now.mode_entry, -1);
  EXPECT_DOUBLE_EQ(p.at(10.0).setpoint_m, 0.2);
}

TEST(SchedulePlayer, AStepTakesEffectAtItsTimeAndHoldsUntilTheNext) {
  const Experiment e = staircase_with_ramp();
  SchedulePlayer p(e, 0.0, ControlMode::nominal);
  EXPECT_DOUBLE_EQ(p.at(0.0).setpoint_m, 0.2);
  EXPECT_DOUBLE_EQ(p.at(59.99).setpoint_m, 0.2);
  const auto later = p.at(120.0);
  EXPECT_DOUBLE_EQ(later.setpoint_m, 0.3);
  EXPECT_EQ(later.setpoint_entry, 2);
  EXPECT_DOUBLE_EQ(p.at(1e6).setpoint_m, 0.3);
}

TEST(SchedulePlayer, ARampMovesLinearlyFromThePreviousSetpointAndEndsOnItsValue) {
  const Experiment e = staircase_with_ramp();
  SchedulePlayer p(e, 0.0, ControlMode::nominal);
  EXPECT_DOUBLE_EQ(p.at(60.0).setpoint_m, 0.2);
  EXPECT_NEAR(p.at(65.0).setpoint_m, 0.25, 1e-12);
  EXPECT_NEAR(p.at(70.0).setpoint_m, 0.3, 1e-12);
  EXPECT_DOUBLE_EQ(p.at(80.0).setpoint_m, 0.4);
  EXPECT_DOUBLE_EQ(p.at(100.0).setpoint_m, 0.4);
}

TEST(SchedulePlayer, AFirstEntrysRampStartsFromTheConfigsSetpoint) {
  Experiment e;
  e.setpoint[0] = {.at_s = 0.0, .m = 0.5, .ramp_s = 10.0};
  e.setpoint_count = 1;
  SchedulePlayer p(e, 0.1, ControlMode::nominal);
  EXPECT_NEAR(p.at(5.0).setpoint_m, 0.3, 1e-12);
}

TEST(SchedulePlayer, LawSwitchesTakeEffectAtTheirTimes) {
  const Experiment e = staircase_with_ramp();
  SchedulePlayer p(e, 0.4, ControlMode::nominal);
  EXPECT_EQ(p.at(29.9).mode, ControlMode::nominal);
  EXPECT_EQ(p.at(30.0).mode, ControlMode::ftc);
  const auto now = p.at(95.0);
  EXPECT_EQ(now.mode, ControlMode::active_ftc);
  EXPECT_EQ(now.mode_entry, 1);
}

TEST(SchedulePlayer, SkippingPastSeveralEntriesLandsOnTheLastOneDue) {
  const Experiment e = staircase_with_ramp();
  SchedulePlayer p(e, 0.0, ControlMode::nominal);
  const auto now = p.at(130.0);  // a stall: no call between 0 and 130 s
  EXPECT_DOUBLE_EQ(now.setpoint_m, 0.3);
  EXPECT_EQ(now.setpoint_entry, 2);
  EXPECT_EQ(now.mode, ControlMode::active_ftc);
}

TEST(SchedulePlayer, AnEmptyScheduleHoldsTheConfigsValuesThroughout) {
  const Experiment e;
  SchedulePlayer p(e, 0.4, ControlMode::active_ftc);
  for (double t : {0.0, 1.0, 1e9}) {
    const auto now = p.at(t);
    EXPECT_DOUBLE_EQ(now.setpoint_m, 0.4);
    EXPECT_EQ(now.mode, ControlMode::active_ftc);
  }
}

TEST(SchedulePlayer, ANonFiniteTimeNeverYieldsANonFiniteSetpoint) {
  const Experiment e = staircase_with_ramp();
  SchedulePlayer p(e, 0.0, ControlMode::nominal);
  (void)p.at(65.0);
  EXPECT_TRUE(std::isfinite(p.at(std::nan("")).setpoint_m));
}

}  // namespace
}  // namespace tank::experiment
