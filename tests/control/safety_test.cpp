// The safety layer's reactions, cycle by cycle, on a fake clock.
#include "tank/control/safety.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace tank::control {
namespace {

constexpr std::int64_t kMs = 1'000'000;

struct Rig {
  SafetyLayer layer{SafetyParams{2.0e-4, 0.6, 100 * kMs, 3}};
  std::int64_t now{1000 * kMs};
  std::uint32_t seq{0};

  // One 10 ms cycle with a fresh sample (or not).
  SafetyDecision cycle(double level, bool valid = true, bool fresh = true, double requested = 1e-4) {
    now += 10 * kMs;
    if (fresh) last_stamp = now;
    SafetyInput in;
    in.now_ns = now;
    in.level_m = level;
    in.sample_stamp_ns = last_stamp;
    in.sample_valid = valid;
    in.have_sample = have || fresh;
    have = in.have_sample;
    in.new_sample = fresh;
    in.requested_flow_m3_s = requested;
    in.bus_babbling = babbling;
    in.driver_available = driver_up;
    in.sensor_verdict = verdict;
    in.pump_reported_fault = pump_fault;
    in.accommodation_impossible = impossible;
    in.foreign_commander = foreign;
    in.pump_timeout_too_long = pump_holds;
    return layer.step(in);
  }
  std::int64_t last_stamp{0};
  bool have{false};
  bool babbling{false};  // the driver's babbling-node flag
  bool driver_up{true};
  SensorVerdict verdict{SensorVerdict::ok};  // the diagnosis's verdict on the sensor
  bool pump_fault{false};
  bool impossible{false};
  bool foreign{false};     // the driver saw another node's PumpCommand
  bool pump_holds{false};  // the pump reports a command timeout above the bound
};

TEST(Safety, StartsInTheSafeStateUntilTheFirstValidSample) {
  Rig r;
  auto d = r.cycle(0.0, false, false);
  EXPECT_EQ(d.state, SafetyState::startup);
  EXPECT_TRUE(d.safe);
  EXPECT_EQ(d.flow_m3_s, 0.0);
  d = r.cycle(0.2, false, true);  // a sample, but flagged invalid
  EXPECT_EQ(d.state, SafetyState::startup);
  d = r.cycle(0.2);
  EXPECT_EQ(d.state, SafetyState::running);
  EXPECT_TRUE(d.changed);
  EXPECT_DOUBLE_EQ(d.flow_m3_s, 1e-4);
}

TEST(Safety, SensorTimeoutForcesFlowZeroThenRecoversAfterGoodSamples) {
  Rig r;
  r.cycle(0.3);
  // GIVEN no new sample for more than 100 ms
  SafetyDecision d;
  for (int i = 0; i < 10; ++i) d = r.cycle(0.3, true, false);
  EXPECT_EQ(d.state, SafetyState::running) << "100 ms is not yet a timeout";
  d = r.cycle(0.3, true, false);
  // THEN safe state
  EXPECT_EQ(d.state, SafetyState::sensor_timeout);
  EXPECT_EQ(d.flow_m3_s, 0.0);
  // WHEN samples return, THEN 3 good samples in a row are needed
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::sensor_timeout);
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::sensor_timeout);
  d = r.cycle(0.3);
  EXPECT_EQ(d.state, SafetyState::running);
  EXPECT_GT(d.flow_m3_s, 0.0);
}

TEST(Safety, InvalidAndNaNSamplesForceFlowZero) {
  Rig r;
  r.cycle(0.3);
  auto d = r.cycle(0.3, false);
  EXPECT_EQ(d.state, SafetyState::sensor_invalid);
  EXPECT_EQ(d.flow_m3_s, 0.0);
  d = r.cycle(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(d.state, SafetyState::sensor_nan);
  EXPECT_EQ(d.flow_m3_s, 0.0);
  r.cycle(0.3);
  r.cycle(0.3);
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::running);
}

TEST(Safety, RecoveryCountRestartsWhenAFaultReturns) {
  Rig r;
  r.cycle(0.3);
  r.cycle(0.3, false);
  r.cycle(0.3);
  r.cycle(0.3);
  EXPECT_EQ(r.cycle(0.3, false).state, SafetyState::sensor_invalid);
  r.cycle(0.3);
  r.cycle(0.3);
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::running);
}

TEST(Safety, HighHighLevelStopsThePumpEvenBeforeStartupEnds) {
  Rig r;
  auto d = r.cycle(0.65);
  EXPECT_EQ(d.state, SafetyState::high_high);
  EXPECT_EQ(d.flow_m3_s, 0.0);
  r.cycle(0.59);
  r.cycle(0.59);
  EXPECT_EQ(r.cycle(0.59).state, SafetyState::running);
  EXPECT_EQ(r.cycle(0.60).state, SafetyState::high_high) << "at the limit counts as high-high";
}

TEST(Safety, ClampsTheRequestToThePumpRange) {
  Rig r;
  auto d = r.cycle(0.3, true, true, 5.0);
  EXPECT_DOUBLE_EQ(d.flow_m3_s, 2.0e-4);
  EXPECT_TRUE(d.clamped);
  d = r.cycle(0.3, true, true, -1.0);
  EXPECT_DOUBLE_EQ(d.flow_m3_s, 0.0);
  d = r.cycle(0.3, true, true, std::nan(""));
  EXPECT_DOUBLE_EQ(d.flow_m3_s, 0.0);
}

TEST(Safety, AnUnavailableDriverForcesFlowZeroAndRecoversAfterGoodSamples) {
  Rig r;
  r.cycle(0.3);
  SafetyInput in;
  in.now_ns = r.now + 10 * kMs;
  in.level_m = 0.3;
  in.sample_stamp_ns = in.now_ns;
  in.sample_valid = true;
  in.have_sample = true;
  in.new_sample = true;
  in.requested_flow_m3_s = 1e-4;
  in.driver_available = false;
  const auto d = r.layer.step(in);
  EXPECT_EQ(d.state, SafetyState::driver_fault);
  EXPECT_EQ(d.flow_m3_s, 0.0);
  r.now = in.now_ns;
  r.cycle(0.3);
  r.cycle(0.3);
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::running);
}

TEST(Safety, ABabblingNodeForcesFlowZeroAndRecoversAfterGoodSamplesOnceItStops) {
  Rig r;
  ASSERT_EQ(r.cycle(0.3).state, SafetyState::running);
  // GIVEN a node babbling on the sensor's ID, with the sensor's own samples
  // still arriving valid and fresh
  r.babbling = true;
  SafetyDecision d = r.cycle(0.3);
  // THEN the pump gets flow 0 for as long as it lasts
  EXPECT_EQ(d.state, SafetyState::babbling);
  EXPECT_TRUE(d.changed);
  EXPECT_TRUE(d.safe);
  EXPECT_EQ(d.flow_m3_s, 0.0);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(r.cycle(0.3).state, SafetyState::babbling);
  // WHEN it stops, recovery_samples (3) good samples are needed, as after a sensor fault
  r.babbling = false;
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::babbling);
  EXPECT_EQ(r.cycle(0.3, true, false).state, SafetyState::babbling) << "no new sample: no progress";
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::babbling);
  d = r.cycle(0.3);
  EXPECT_EQ(d.state, SafetyState::running);
  EXPECT_DOUBLE_EQ(d.flow_m3_s, 1e-4);
}

TEST(Safety, BabblingRanksBelowADriverFaultAndAboveTheSensorFaultsAndTheOverflow) {
  Rig r;
  r.cycle(0.3);
  r.babbling = true;
  EXPECT_EQ(r.cycle(0.3, true, false).state, SafetyState::babbling);
  for (int i = 0; i < 12; ++i) r.cycle(0.3, true, false);  // > 100 ms without a sample
  EXPECT_EQ(r.cycle(0.3, true, false).state, SafetyState::babbling) << "over the timeout";
  EXPECT_EQ(r.cycle(0.3, false).state, SafetyState::babbling) << "over an invalid sample";
  EXPECT_EQ(r.cycle(0.7).state, SafetyState::babbling) << "over high-high: the sample cannot be trusted";
  r.driver_up = false;
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::driver_fault);
  r.driver_up = true;
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::babbling);
  r.babbling = false;
  EXPECT_EQ(r.cycle(0.3, true, false).state, SafetyState::babbling) << "no new sample: no recovery yet";
}

TEST(Safety, BabblingShowsEvenBeforeTheFirstSampleAndEndsInStartup) {
  Rig r;
  EXPECT_EQ(r.cycle(0.0, false, false).state, SafetyState::startup);
  r.babbling = true;
  EXPECT_EQ(r.cycle(0.0, false, false).state, SafetyState::babbling);
  r.babbling = false;
  const SafetyDecision d = r.cycle(0.0, false, false);
  EXPECT_EQ(d.state, SafetyState::startup) << "still no sample";
  EXPECT_EQ(d.flow_m3_s, 0.0);
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::running) << "the first good sample, as at any start";
  EXPECT_STREQ(to_string(SafetyState::babbling), "babbling");
}

TEST(Safety, StopLatchesFlowZero) {
  Rig r;
  r.cycle(0.3);
  r.layer.stop();
  for (int i = 0; i < 5; ++i) {
    const auto d = r.cycle(0.3);
    EXPECT_EQ(d.state, SafetyState::stopped);
    EXPECT_EQ(d.flow_m3_s, 0.0);
  }
}

TEST(Safety, ASensorVerdictLatchesFlowZeroUntilAcknowledged) {
  Rig r;
  r.cycle(0.3);
  r.verdict = SensorVerdict::jump;
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::sensor_jump);
  // The verdict goes (a sensor that jumped to 0 reads a steady 0): still latched.
  r.verdict = SensorVerdict::ok;
  for (int i = 0; i < 20; ++i) {
    const auto d = r.cycle(0.0);
    EXPECT_EQ(d.state, SafetyState::sensor_jump);
    EXPECT_EQ(d.flow_m3_s, 0.0);
  }
  EXPECT_TRUE(r.layer.acknowledge());
  EXPECT_FALSE(r.layer.acknowledge()) << "nothing latched any more";
  // Released: a fault state, so it recovers after recovery_samples good samples.
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::sensor_jump);
  r.cycle(0.3);
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::running);
}

TEST(Safety, AcknowledgingWhileTheCauseStaysLatchesAgain) {
  Rig r;
  r.cycle(0.3);
  r.verdict = SensorVerdict::flatline;
  r.cycle(0.3);
  EXPECT_TRUE(r.layer.acknowledge());
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::sensor_flatline);
  EXPECT_EQ(r.layer.latched(), SafetyState::sensor_flatline);
}

TEST(Safety, ALatchedStateRanksBelowADriverFaultAndAboveTheSamplesOwnFaults) {
  Rig r;
  r.cycle(0.3);
  r.verdict = SensorVerdict::implausible;
  r.cycle(0.3);
  r.verdict = SensorVerdict::ok;
  EXPECT_EQ(r.cycle(0.3, /*valid=*/false).state, SafetyState::sensor_implausible);
  r.driver_up = false;
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::driver_fault);
  r.driver_up = true;
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::sensor_implausible);
}

TEST(Safety, AnOverflowShowsThroughALatchedAccommodationLimitWhichThenHoldsAgain) {
  Rig r;
  r.cycle(0.3);
  SafetyInput in;
  // Latch accommodation_limit through the layer's own input.
  r.now += 10 * kMs;
  in.now_ns = r.now;
  in.level_m = 0.5;
  in.sample_stamp_ns = r.now;
  in.sample_valid = true;
  in.have_sample = true;
  in.new_sample = true;
  in.requested_flow_m3_s = 1e-4;
  in.accommodation_limit = true;
  r.last_stamp = r.now;
  EXPECT_EQ(r.layer.step(in).state, SafetyState::accommodation_limit);
  EXPECT_EQ(r.cycle(0.61).state, SafetyState::high_high) << "a trusted overflow is what the operator must see";
  const auto d = r.cycle(0.55);
  EXPECT_EQ(d.state, SafetyState::accommodation_limit) << "still latched";
  EXPECT_EQ(d.flow_m3_s, 0.0);
}

TEST(Safety, APumpThatReportsAFaultGetsFlowZeroAndRecoversWhenItClears) {
  Rig r;
  r.cycle(0.3);
  r.pump_fault = true;
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::pump_fault);
  EXPECT_EQ(r.cycle(0.3).flow_m3_s, 0.0);
  r.pump_fault = false;
  for (int i = 0; i < 3; ++i) r.cycle(0.3);
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::running);
}

TEST(Safety, AForeignCommanderLatchesFlowZeroUntilAcknowledgedAfterItStops) {
  Rig r;
  ASSERT_EQ(r.cycle(0.3).state, SafetyState::running);
  // GIVEN another node sending valid PumpCommands on tankd's ID
  r.foreign = true;
  SafetyDecision d = r.cycle(0.3);
  EXPECT_EQ(d.state, SafetyState::foreign_commander);
  EXPECT_TRUE(d.safe);
  EXPECT_EQ(d.flow_m3_s, 0.0);
  EXPECT_TRUE(is_latched(SafetyState::foreign_commander));
  // It outranks the sample's own faults and an overflow (the pump obeys someone else).
  EXPECT_EQ(r.cycle(0.7).state, SafetyState::foreign_commander);
  EXPECT_EQ(r.cycle(0.3, false).state, SafetyState::foreign_commander);
  r.babbling = true;
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::babbling) << "a babbling node ranks above it";
  r.babbling = false;
  // WHEN it stops, the state holds: the operator must find the other commander.
  r.foreign = false;
  for (int i = 0; i < 20; ++i) EXPECT_EQ(r.cycle(0.3).state, SafetyState::foreign_commander);
  EXPECT_TRUE(r.layer.acknowledge());
  // Acknowledged, the commander gone: recovery_samples (3) good samples, as after any fault.
  for (int i = 0; i < 2; ++i) EXPECT_EQ(r.cycle(0.3).state, SafetyState::foreign_commander);
  d = r.cycle(0.3);
  EXPECT_EQ(d.state, SafetyState::running);
  EXPECT_DOUBLE_EQ(d.flow_m3_s, 1e-4);
}

TEST(Safety, AcknowledgingAForeignCommanderThatStillSendsLatchesAgain) {
  Rig r;
  r.cycle(0.3);
  r.foreign = true;
  r.cycle(0.3);
  EXPECT_TRUE(r.layer.acknowledge());
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::foreign_commander);
  EXPECT_EQ(r.layer.latched(), SafetyState::foreign_commander);
}

TEST(Safety, AForeignCommanderShowsEvenBeforeTheFirstSample) {
  Rig r;
  EXPECT_EQ(r.cycle(0.0, false, false).state, SafetyState::startup);
  r.foreign = true;
  EXPECT_EQ(r.cycle(0.0, false, false).state, SafetyState::foreign_commander);
}

TEST(Safety, APumpThatHoldsItsCommandTooLongGetsFlowZeroUntilItReportsABoundedTimeout) {
  Rig r;
  r.cycle(0.3);
  r.pump_holds = true;
  SafetyDecision d = r.cycle(0.3);
  EXPECT_EQ(d.state, SafetyState::pump_timeout_too_long);
  EXPECT_EQ(d.flow_m3_s, 0.0);
  EXPECT_FALSE(is_latched(SafetyState::pump_timeout_too_long));
  r.pump_fault = true;
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::pump_fault) << "the pump's own fault ranks first";
  r.pump_fault = false;
  r.pump_holds = false;
  for (int i = 0; i < 3; ++i) r.cycle(0.3);
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::running);
}

TEST(Safety, AccommodationImpossibleAlarmsButPassesTheLawsFlow) {
  Rig r;
  r.cycle(0.3);
  r.impossible = true;
  const auto d = r.cycle(0.3, true, true, 2.0e-4);
  EXPECT_EQ(d.state, SafetyState::accommodation_impossible);
  EXPECT_EQ(d.flow_m3_s, 2.0e-4);
  EXPECT_FALSE(d.safe);
  r.impossible = false;
  for (int i = 0; i < 3; ++i) r.cycle(0.3);
  EXPECT_EQ(r.cycle(0.3).state, SafetyState::running);
}

TEST(Safety, ADiagnosisVerdictBeforeTheFirstSampleChangesNothing) {
  Rig r;
  r.verdict = SensorVerdict::jump;
  EXPECT_EQ(r.cycle(0.3, true, false).state, SafetyState::startup);
}

}  // namespace
}  // namespace tank::control
