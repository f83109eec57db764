// The simulated-plant driver (driver.type "sim"): the plant follows wall time
// given by explicit now_ns values (no sleeping), its lifecycle, its pump
// commands, and its cycle calls allocate nothing.
#include "tank/hil/sim_driver.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "sim_driver_fixture.hpp"
#include "tank/config/config.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/hil/plant.hpp"

namespace tank::hil {
namespace {

using namespace sim_driver_test;

// ---------------------------------------------------------------------------
// Time: the plant follows wall time.

TEST(SimDriverTime, EquilibriumFlowKeepsTheLevelOverTenReadsTenMillisecondsApart) {
  const config::Config c = base_config(0.3);
  Active a(c);
  // GIVEN the pump at the flow that balances the outflow at 0.3 m
  ASSERT_EQ(a.driver.write(kT0, pump(equilibrium_flow(c, 0.3))), DriverStatus::ok);
  // WHEN the loop reads every 10 ms for 100 ms
  for (int k = 1; k <= 10; ++k) {
    ASSERT_EQ(a.read_at(k * 10 * kMs), DriverStatus::ok);
    EXPECT_NEAR(a.sample.level_m, 0.3, 1e-9) << "read " << k;
  }
  // THEN plant time is the wall time elapsed and the level has not moved
  EXPECT_NEAR(a.driver.plant_time_s(), 0.1, 1e-12);
  EXPECT_NEAR(a.driver.true_level_m(), 0.3, 1e-9);
  EXPECT_EQ(a.driver.plant_lag_events(), 0U);
}

TEST(SimDriverTime, WithoutFlowTheLevelFallsExactlyAsThePlantPredicts) {
  const config::Config c = base_config(0.3);
  Active a(c);
  hil::Plant reference(hil::plant_params_from(c));
  ASSERT_EQ(a.driver.write(kT0, pump(0.0)), DriverStatus::ok);
  for (int k = 1; k <= 10; ++k) {
    ASSERT_EQ(a.read_at(k * 10 * kMs), DriverStatus::ok);
    for (int i = 0; i < 10; ++i) reference.step(0.0, hil::FaultState{});
    EXPECT_DOUBLE_EQ(a.sample.level_m, reference.level_m()) << "read " << k;
  }
  EXPECT_LT(a.driver.true_level_m(), 0.3);
  EXPECT_DOUBLE_EQ(a.driver.plant_time_s(), reference.time_s());
}

TEST(SimDriverTime, PlantTimeAdvancesInWholeStepsAndNeverAheadOfWallTime) {
  Active a(base_config());
  // 10.5 ms elapsed: 10 steps of 1 ms; the half step is done by the next read.
  ASSERT_EQ(a.read_at(10 * kMs + kMs / 2), DriverStatus::ok);
  EXPECT_NEAR(a.driver.plant_time_s(), 0.010, 1e-12);
  ASSERT_EQ(a.read_at(11 * kMs), DriverStatus::ok);
  EXPECT_NEAR(a.driver.plant_time_s(), 0.011, 1e-12);
  // Reading again at the same instant (or earlier) adds nothing.
  ASSERT_EQ(a.read_at(11 * kMs), DriverStatus::ok);
  ASSERT_EQ(a.read_at(5 * kMs), DriverStatus::ok);
  EXPECT_NEAR(a.driver.plant_time_s(), 0.011, 1e-12);
}

TEST(SimDriverTime, CatchUpAfterAFiveSecondGapIsBoundedToOneSecondAndCounted) {
  Active a(base_config());
  ASSERT_EQ(a.read_at(10 * kMs), DriverStatus::ok);
  // WHEN the process stalls for 5 s between two reads
  ASSERT_EQ(a.read_at(5 * kS + 10 * kMs), DriverStatus::ok);
  // THEN one read simulates at most 1 s, and the rest is dropped and counted
  EXPECT_NEAR(a.driver.plant_time_s(), 1.010, 1e-9);
  EXPECT_EQ(a.driver.plant_lag_events(), 1U);
  EXPECT_NEAR(a.driver.plant_lag_s(), 4.0, 1e-9);
  // AND from then on plant time follows wall time 4 s behind (no second catch-up)
  ASSERT_EQ(a.read_at(5 * kS + 20 * kMs), DriverStatus::ok);
  EXPECT_NEAR(a.driver.plant_time_s(), 1.020, 1e-9);
  EXPECT_EQ(a.driver.plant_lag_events(), 1U);
}

TEST(SimDriverTime, ExactlyOneSecondOfCatchUpIsNotAStall) {
  Active a(base_config());
  ASSERT_EQ(a.read_at(1 * kS), DriverStatus::ok);
  EXPECT_NEAR(a.driver.plant_time_s(), 1.0, 1e-9);
  EXPECT_EQ(a.driver.plant_lag_events(), 0U);
}

TEST(SimDriverTime, InputTransportDelayHoldsThePumpFlowBackFromTheTank) {
  config::Config c = base_config();
  c.sim.input_delay_s = 0.05;
  Active a(c);
  ASSERT_EQ(a.driver.write(kT0, pump(1.0e-4)), DriverStatus::ok);
  ASSERT_EQ(a.read_at(40 * kMs), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 1.0e-4) << "the pump runs at once";
  EXPECT_DOUBLE_EQ(a.driver.inflow_m3_s(), 0.0) << "the water is still in the pipe";
  ASSERT_EQ(a.read_at(60 * kMs), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(a.driver.inflow_m3_s(), 1.0e-4);
}

TEST(SimDriverTime, APumpWithoutCommandsForItsTimeoutStopsAsTankPlantsDoes) {
  config::Config c = base_config();
  c.plant.pump_timeout_ms = 100.0;
  Active a(c);
  // GIVEN a command at 0 and none after it
  ASSERT_EQ(a.driver.write(kT0, pump(1.0e-4)), DriverStatus::ok);
  ASSERT_EQ(a.read_at(99 * kMs), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 1.0e-4) << "within its timeout the pump holds the command";
  // WHEN 100 ms pass without one (a stalled loop), THEN the pump has stopped
  ASSERT_EQ(a.read_at(400 * kMs), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 0.0);
  // and it stopped at 100 ms: the plant is where a command of 0 at 100 ms puts it
  Active stopped(c);
  ASSERT_EQ(stopped.driver.write(kT0, pump(1.0e-4)), DriverStatus::ok);
  ASSERT_EQ(stopped.read_at(100 * kMs), DriverStatus::ok);
  ASSERT_EQ(stopped.driver.write(kT0 + 100 * kMs, pump(0.0)), DriverStatus::ok);
  ASSERT_EQ(stopped.read_at(400 * kMs), DriverStatus::ok);
  EXPECT_EQ(a.driver.true_level_m(), stopped.driver.true_level_m());
  config::Config holding = c;
  holding.plant.pump_timeout_ms = 60000.0;
  Active held(holding);
  ASSERT_EQ(held.driver.write(kT0, pump(1.0e-4)), DriverStatus::ok);
  ASSERT_EQ(held.read_at(400 * kMs), DriverStatus::ok);
  EXPECT_GT(held.driver.true_level_m(), a.driver.true_level_m()) << "a pump that held would have kept filling";
  // AND the next command starts it again
  ASSERT_EQ(a.driver.write(kT0 + 400 * kMs, pump(1.0e-4)), DriverStatus::ok);
  ASSERT_EQ(a.read_at(450 * kMs), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 1.0e-4);
}

// ---------------------------------------------------------------------------
// Lifecycle.

TEST(SimDriverLifecycle, ReadAndWriteAreUnavailableBeforeActivate) {
  SimDriver d(sim_driver_params_from(base_config()));
  LevelSample s{};
  EXPECT_EQ(d.read(kT0, s), DriverStatus::unavailable);
  d.configure();
  EXPECT_EQ(d.read(kT0, s), DriverStatus::unavailable);
  EXPECT_EQ(d.write(kT0, pump(1e-4)), DriverStatus::unavailable);
  EXPECT_DOUBLE_EQ(d.delivered_flow_m3_s(), 0.0);
  EXPECT_EQ(d.counters().samples, 0U);
  EXPECT_EQ(d.counters().commands, 0U);
}

TEST(SimDriverLifecycle, ActivateBeforeConfigureIsADriverError) {
  SimDriver d(sim_driver_params_from(base_config()));
  EXPECT_THROW(d.activate(kT0), DriverError);
}

TEST(SimDriverLifecycle, ConfigureWhileActiveIsADriverError) {
  Active a(base_config());
  EXPECT_THROW(a.driver.configure(), DriverError);
}

TEST(SimDriverLifecycle, DeactivateTurnsThePumpOffAndLaterCallsAreUnavailable) {
  Active a(base_config());
  ASSERT_EQ(a.driver.write(kT0, pump(1.0e-4)), DriverStatus::ok);
  ASSERT_EQ(a.read_at(10 * kMs), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 1.0e-4);
  // WHEN the driver is deactivated
  a.driver.deactivate(kT0 + 20 * kMs);
  // THEN the safe state (flow 0) was written as a command, and the driver is stopped
  EXPECT_FALSE(a.driver.active());
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 0.0);
  EXPECT_EQ(a.driver.counters().commands, 2U);
  const LevelSample before = a.sample;
  EXPECT_EQ(a.read_at(30 * kMs), DriverStatus::unavailable);
  EXPECT_EQ(a.sample.sequence, before.sequence);
  EXPECT_EQ(a.driver.write(kT0 + 30 * kMs, pump(1.0e-4)), DriverStatus::unavailable);
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 0.0);
}

TEST(SimDriverLifecycle, ReactivationContinuesPlantTimeWhereItStopped) {
  Active a(base_config());
  ASSERT_EQ(a.read_at(100 * kMs), DriverStatus::ok);
  a.driver.deactivate(kT0 + 100 * kMs);
  // Ten seconds later the plant resumes from 0.1 s, not from 10.1 s.
  a.driver.activate(kT0 + 10 * kS);
  ASSERT_EQ(a.read_at(10 * kS + 10 * kMs), DriverStatus::ok);
  EXPECT_NEAR(a.driver.plant_time_s(), 0.110, 1e-9);
  EXPECT_EQ(a.driver.plant_lag_events(), 0U);
}

TEST(SimDriverLifecycle, ReadGivesANewStampedSampleEveryCall) {
  Active a(base_config());
  for (std::uint32_t k = 1; k <= 3; ++k) {
    const std::int64_t now = kT0 + k * 10 * kMs;
    ASSERT_EQ(a.driver.read(now, a.sample), DriverStatus::ok);
    EXPECT_EQ(a.sample.sequence, k);
    EXPECT_EQ(a.sample.stamp_ns, now);
    EXPECT_TRUE(a.sample.valid);
  }
  EXPECT_EQ(a.driver.counters().samples, 3U);
}

// ---------------------------------------------------------------------------
// Pump commands.

TEST(SimDriverPump, SafeStateOrDisabledCommandDeliversNoFlow) {
  Active a(base_config());
  PumpCommand safe = pump(1.0e-4);
  safe.safe_state = true;
  ASSERT_EQ(a.driver.write(kT0, safe), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 0.0);
  EXPECT_DOUBLE_EQ(a.driver.commanded_flow_m3_s(), 1.0e-4);

  PumpCommand disabled = pump(1.0e-4);
  disabled.enable = false;
  ASSERT_EQ(a.driver.write(kT0, disabled), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 0.0);

  ASSERT_EQ(a.driver.write(kT0, pump(1.0e-4)), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 1.0e-4);
  EXPECT_EQ(a.driver.counters().commands, 3U);
}

TEST(SimDriverPump, NonFiniteFlowDeliversNoFlow) {
  Active a(base_config());
  ASSERT_EQ(a.driver.write(kT0, pump(std::numeric_limits<double>::quiet_NaN())), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 0.0);
  EXPECT_TRUE(std::isnan(a.driver.commanded_flow_m3_s()));
  ASSERT_EQ(a.driver.write(kT0, pump(std::numeric_limits<double>::infinity())), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 0.0);
}

TEST(SimDriverPump, FlowIsClampedBetweenZeroAndThePumpMaximum) {
  const config::Config c = base_config();
  Active a(c);
  ASSERT_EQ(a.driver.write(kT0, pump(-1.0e-4)), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 0.0);
  ASSERT_EQ(a.driver.write(kT0, pump(1.0)), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), c.control.pump_max_m3_s);
}

// ---------------------------------------------------------------------------
// Real-time contract.

TEST(SimDriverRealTime, ThousandReadWriteCyclesAfterActivateAllocateNothing) {
  config::Config c = base_config(0.3);
  c.sim.sensor_noise_m = 0.001;
  c.sim.input_delay_s = 0.5;
  FaultSpec additive = fault(FaultType::additive, 1.0, 5.0);
  additive.amplitude_m3_s = 1.0e-5;
  additive.period_s = 2.0;
  Active a(c,
           scenario_with({loss_of_effectiveness(0.7, 2.0, 6.0), additive, fault(FaultType::sensor_silence, 3.0, 3.5)}));
  const FaultSpec injected = fault(FaultType::sensor_nan, 0.1, 0.2);
  std::uint64_t ok = 0;

  std::uint64_t allocations = 0;
  {
    const AllocationScope counting;
    for (int k = 1; k <= 1000; ++k) {
      const std::int64_t now = kT0 + k * 10 * kMs;
      if (a.driver.read(now, a.sample) == DriverStatus::ok) ++ok;
      (void)a.driver.write(now, pump(equilibrium_flow(c, 0.3)));
      if (k % 100 == 0) (void)a.driver.inject_fault(now, injected);
      if (k % 250 == 0) a.driver.clear_faults();
      (void)a.driver.active_faults();
      (void)a.driver.counters();
    }
    (void)a.driver.read(kT0 + 20 * kS, a.sample);  // a stall: bounded catch-up
    a.driver.deactivate(kT0 + 20 * kS);
    allocations = counting.allocations();
  }

  EXPECT_EQ(allocations, 0U);
  EXPECT_GT(ok, 900U) << "the loop did run";
  EXPECT_EQ(a.driver.plant_lag_events(), 1U);
}

TEST(SimDriverRealTime, AllocationCounterSeesAllocations) {
  // The counter itself works (guards the test above against a vacuous pass).
  ASSERT_TRUE(test::allocation_hooks_installed());
  std::uint64_t allocations = 0;
  std::vector<int>* v = nullptr;
  {
    const AllocationScope counting;
    v = new std::vector<int>(100);
    allocations = counting.allocations();
  }
  delete v;
  EXPECT_GE(allocations, 2U);
}

}  // namespace
}  // namespace tank::hil
