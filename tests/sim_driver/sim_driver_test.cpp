// The simulated-plant driver (driver.type "sim"): the plant runs in wall time
// given by explicit now_ns values (no sleeping), plays scenario and injected
// faults at plant time, and its cycle calls allocate nothing.
#include "tank/hil/sim_driver.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "tank/config/config.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/hil/plant.hpp"
#include "temp_dir.hpp"

namespace tank::hil {
namespace {

namespace fs = std::filesystem;
using config::FaultSpec;
using config::FaultType;
using drivers::DriverError;
using drivers::DriverStatus;
using drivers::LevelSample;
using drivers::PumpCommand;
using test::AllocationScope;
using test::TempDir;
using testing::HasSubstr;

const fs::path kSourceDir{TANK_SOURCE_DIR};

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kS = 1'000'000'000;
// An arbitrary CLOCK_MONOTONIC origin: plant time 0 is wherever activate() is.
constexpr std::int64_t kT0 = 123 * kS + 456;

// The shipped config (1 ms step, d = 2 s, no noise) with the level at x0.
config::Config base_config(double x0_m = 0.3) {
  config::Config c = config::load_config(kSourceDir / "config" / "tankd.json");
  c.sim.x0_m = x0_m;
  c.sim.scenario.clear();
  return c;
}

PumpCommand pump(double flow_m3_s) {
  PumpCommand cmd;
  cmd.flow_m3_s = flow_m3_s;
  cmd.enable = true;
  cmd.safe_state = false;
  return cmd;
}

// Pump flow that balances the main outflow at level x (x' = 0 without faults).
double equilibrium_flow(const config::Config& c, double x_m) {
  const control::TankModel m(c.model.tank);
  return -m.f(x_m) / m.g(x_m);
}

FaultSpec fault(FaultType type, double start_s, double end_s) {
  FaultSpec f;
  f.type = type;
  f.start_s = start_s;
  f.end_s = end_s;
  return f;
}

FaultSpec loss_of_effectiveness(double alpha, double start_s, double end_s) {
  FaultSpec f = fault(FaultType::loss_of_effectiveness, start_s, end_s);
  f.alpha = alpha;
  return f;
}

config::Scenario scenario_with(std::vector<FaultSpec> faults) {
  config::Scenario s;
  s.name = "test";
  s.faults = std::move(faults);
  return s;
}

// Configured and activated at kT0.
SimDriverParams with_scenario(const config::Config& c, config::Scenario s) {
  SimDriverParams p = sim_driver_params_from(c);
  p.scenario = std::move(s);
  return p;
}

struct Active {
  explicit Active(const config::Config& c) : driver(sim_driver_params_from(c)) { start(); }
  Active(const config::Config& c, config::Scenario s) : driver(with_scenario(c, std::move(s))) { start(); }
  void start() {
    driver.configure();
    driver.activate(kT0);
  }
  DriverStatus read_at(std::int64_t t_ns) { return driver.read(kT0 + t_ns, sample); }
  SimDriver driver;
  LevelSample sample{};
};

// A config file in `dir` whose sim.scenario is `scenario_path` (as written).
config::Config config_file_with_scenario(const TempDir& dir, const std::string& scenario_path) {
  dir.write("etc/tankd.json", R"({"sim": {"x0_m": 0.3, "scenario": ")" + scenario_path + R"("}})");
  return config::load_config(dir.path() / "etc" / "tankd.json");
}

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
// Scenario file (sim.scenario).

TEST(SimDriverScenario, PlaysAScenarioFileRelativeToTheConfigFolder) {
  // GIVEN etc/tankd.json with sim.scenario "scenarios/loe.json" (relative to etc/)
  const TempDir dir;
  dir.write("etc/scenarios/loe.json", R"({"name": "loe", "duration_s": 10,
      "faults": [{"type": "loss_of_effectiveness", "alpha": 0.5, "start_s": 0.05, "end_s": 0.1}]})");
  const config::Config c = config_file_with_scenario(dir, "scenarios/loe.json");
  Active a(c);
  ASSERT_EQ(a.driver.scenario_faults().size(), 1U);
  const double q = 1.0e-4;
  ASSERT_EQ(a.driver.write(kT0, pump(q)), DriverStatus::ok);
  // The same fault schedule on a bare plant: the driver's level must match it.
  hil::Plant reference(hil::plant_params_from(c));
  hil::FaultSchedule schedule;
  ASSERT_TRUE(schedule.add(loss_of_effectiveness(0.5, 0.05, 0.1)));
  auto reference_to = [&](double t_s) {
    while (reference.time_s() < t_s - 1e-9) reference.step(q, schedule.at(reference.time_s()));
  };
  const auto loe = hil::fault_bit(FaultType::loss_of_effectiveness);

  // WHEN plant time is before, inside and after the fault's window
  ASSERT_EQ(a.read_at(40 * kMs), DriverStatus::ok);
  EXPECT_EQ(a.driver.active_faults(), 0U);
  ASSERT_EQ(a.read_at(60 * kMs), DriverStatus::ok);
  // THEN its bit is set only inside, and it acts on the plant
  EXPECT_EQ(a.driver.active_faults(), loe);
  reference_to(0.06);
  EXPECT_DOUBLE_EQ(a.driver.true_level_m(), reference.level_m());
  ASSERT_EQ(a.read_at(100 * kMs), DriverStatus::ok);
  EXPECT_EQ(a.driver.active_faults(), 0U) << "end_s is exclusive";
  reference_to(0.1);
  EXPECT_DOUBLE_EQ(a.driver.true_level_m(), reference.level_m());
  EXPECT_TRUE(a.sample.valid) << "a plant fault does not touch the sensor";
}

TEST(SimDriverScenario, MissingScenarioFileIsADriverErrorNamingTheFile) {
  const TempDir dir;
  const config::Config c = config_file_with_scenario(dir, "no-such-scenario.json");
  SimDriver d(sim_driver_params_from(c));
  try {
    d.configure();
    FAIL() << "configure() accepted a missing scenario file";
  } catch (const DriverError& e) {
    const std::string file = (dir.path() / "etc" / "no-such-scenario.json").string();
    EXPECT_THAT(e.what(), HasSubstr(file));
    EXPECT_THAT(e.what(), HasSubstr("cannot open"));
  }
  EXPECT_FALSE(d.configured());
}

TEST(SimDriverScenario, InvalidScenarioIsADriverErrorNamingTheFileAndEveryProblem) {
  const TempDir dir;
  dir.write("etc/bad.json", R"({"duration_s": 10, "faults": [
      {"type": "loss_of_effectiveness", "alpha": 2},
      {"type": "leak"}]})");
  SimDriver d(sim_driver_params_from(config_file_with_scenario(dir, "bad.json")));
  try {
    d.configure();
    FAIL() << "configure() accepted an invalid scenario";
  } catch (const DriverError& e) {
    EXPECT_THAT(e.what(), HasSubstr((dir.path() / "etc" / "bad.json").string()));
    EXPECT_THAT(e.what(), HasSubstr("faults[0].alpha must be in (0, 1], got 2"));
    EXPECT_THAT(e.what(), HasSubstr("faults[1].area_m2"));
  }
}

TEST(SimDriverScenario, ScenarioWithOverridesIsRejectedNotSilentlyHalfApplied) {
  const TempDir dir;
  dir.write("etc/overrides.json", R"({"duration_s": 10, "overrides": {"sim": {"input_delay_s": 1.0}}})");
  SimDriver d(sim_driver_params_from(config_file_with_scenario(dir, "overrides.json")));
  try {
    d.configure();
    FAIL() << "configure() accepted a scenario with overrides";
  } catch (const DriverError& e) {
    EXPECT_THAT(e.what(), HasSubstr((dir.path() / "etc" / "overrides.json").string()));
    EXPECT_THAT(e.what(), HasSubstr("overrides"));
  }
}

TEST(SimDriverScenario, ShippedScenarioLoadsByAbsolutePath) {
  config::Config c = base_config();
  c.sim.scenario = (kSourceDir / "config" / "scenarios" / "loe30-leak.json").string();
  SimDriver d(sim_driver_params_from(c));
  d.configure();
  ASSERT_EQ(d.scenario_faults().size(), 2U);
  EXPECT_EQ(d.scenario_faults()[0].type, FaultType::loss_of_effectiveness);
  EXPECT_EQ(d.scenario_faults()[1].type, FaultType::leak);
}

// ---------------------------------------------------------------------------
// Injected faults.

TEST(SimDriverInjection, InjectedFaultWindowCountsFromTheInjection) {
  Active a(base_config());
  EXPECT_TRUE(a.driver.fault_injector() != nullptr);
  // GIVEN the plant at 1.0 s
  ASSERT_EQ(a.read_at(1 * kS), DriverStatus::ok);
  // WHEN a fault for [0.5 s, 1.0 s) from now is injected
  ASSERT_TRUE(a.driver.inject_fault(kT0 + 1 * kS, loss_of_effectiveness(0.7, 0.5, 1.0)));
  ASSERT_EQ(a.driver.injected_faults().size(), 1U);
  EXPECT_DOUBLE_EQ(a.driver.injected_faults()[0].start_s, 1.5);
  // THEN it is active at plant time [1.5, 2.0)
  const auto loe = hil::fault_bit(FaultType::loss_of_effectiveness);
  EXPECT_EQ(a.driver.active_faults(), 0U);
  ASSERT_EQ(a.read_at(1400 * kMs), DriverStatus::ok);
  EXPECT_EQ(a.driver.active_faults(), 0U);
  ASSERT_EQ(a.read_at(1600 * kMs), DriverStatus::ok);
  EXPECT_EQ(a.driver.active_faults(), loe);
  ASSERT_EQ(a.read_at(2000 * kMs), DriverStatus::ok);
  EXPECT_EQ(a.driver.active_faults(), 0U);
}

TEST(SimDriverInjection, ClearFaultsRemovesOnlyInjectedFaults) {
  FaultSpec leak = fault(FaultType::leak, 0.0, std::numeric_limits<double>::infinity());
  leak.area_m2 = 1.0e-5;
  Active a(base_config(), scenario_with({leak}));
  ASSERT_TRUE(a.driver.inject_fault(kT0, loss_of_effectiveness(0.5, 0.0, std::numeric_limits<double>::infinity())));
  ASSERT_EQ(a.read_at(10 * kMs), DriverStatus::ok);
  const auto leak_bit = hil::fault_bit(FaultType::leak);
  const auto loe_bit = hil::fault_bit(FaultType::loss_of_effectiveness);
  EXPECT_EQ(a.driver.active_faults(), leak_bit | loe_bit);
  a.driver.clear_faults();
  EXPECT_EQ(a.driver.active_faults(), leak_bit);
  EXPECT_EQ(a.driver.injected_faults().size(), 0U);
  EXPECT_EQ(a.driver.scenario_faults().size(), 1U);
}

TEST(SimDriverInjection, FullFaultTableRefusesFurtherInjections) {
  Active a(base_config());
  for (std::size_t i = 0; i < config::kMaxFaults; ++i) {
    ASSERT_TRUE(a.driver.inject_fault(kT0, loss_of_effectiveness(0.9, 1.0, 2.0))) << "fault " << i;
  }
  EXPECT_FALSE(a.driver.inject_fault(kT0, loss_of_effectiveness(0.9, 1.0, 2.0)));
  EXPECT_EQ(a.driver.injected_faults().size(), config::kMaxFaults);
  a.driver.clear_faults();
  EXPECT_TRUE(a.driver.inject_fault(kT0, loss_of_effectiveness(0.9, 1.0, 2.0)));
}

TEST(SimDriverInjection, InvalidWindowIsRefused) {
  Active a(base_config());
  EXPECT_FALSE(a.driver.inject_fault(kT0, loss_of_effectiveness(0.9, 2.0, 1.0)));
  EXPECT_FALSE(a.driver.inject_fault(kT0, loss_of_effectiveness(0.9, -1.0, 1.0)));
  EXPECT_FALSE(a.driver.inject_fault(kT0, loss_of_effectiveness(0.9, std::numeric_limits<double>::quiet_NaN(), 1.0)));
  EXPECT_EQ(a.driver.injected_faults().size(), 0U);
}

// ---------------------------------------------------------------------------
// Sensor faults.

TEST(SimDriverSensorFaults, SilenceGivesNoNewSampleAndLeavesTheSampleUnchanged) {
  Active a(base_config(), scenario_with({fault(FaultType::sensor_silence, 0.05, 0.1)}));
  ASSERT_EQ(a.read_at(40 * kMs), DriverStatus::ok);
  const LevelSample before = a.sample;
  // WHEN plant time is inside the silence
  EXPECT_EQ(a.read_at(60 * kMs), DriverStatus::no_new_sample);
  // THEN `out` is untouched, nothing is counted, but the plant keeps running
  EXPECT_EQ(a.sample.sequence, before.sequence);
  EXPECT_EQ(a.sample.stamp_ns, before.stamp_ns);
  EXPECT_DOUBLE_EQ(a.sample.level_m, before.level_m);
  EXPECT_EQ(a.sample.valid, before.valid);
  EXPECT_EQ(a.driver.counters().samples, 1U);
  EXPECT_NEAR(a.driver.plant_time_s(), 0.06, 1e-12);
  EXPECT_EQ(a.driver.active_faults(), hil::fault_bit(FaultType::sensor_silence));
  // AND after it samples come again, the sequence continuing
  ASSERT_EQ(a.read_at(100 * kMs), DriverStatus::ok);
  EXPECT_EQ(a.sample.sequence, before.sequence + 1);
  EXPECT_TRUE(a.sample.valid);
}

TEST(SimDriverSensorFaults, InvalidGivesSamplesFlaggedInvalid) {
  Active a(base_config(), scenario_with({fault(FaultType::sensor_invalid, 0.05, 0.1)}));
  ASSERT_EQ(a.read_at(60 * kMs), DriverStatus::ok);
  EXPECT_FALSE(a.sample.valid);
  EXPECT_DOUBLE_EQ(a.sample.level_m, a.driver.true_level_m());
  EXPECT_EQ(a.sample.sequence, 1U);
  ASSERT_EQ(a.read_at(100 * kMs), DriverStatus::ok);
  EXPECT_TRUE(a.sample.valid);
}

TEST(SimDriverSensorFaults, NanGivesValidFlaggedNanSamples) {
  Active a(base_config(), scenario_with({fault(FaultType::sensor_nan, 0.05, 0.1)}));
  ASSERT_EQ(a.read_at(60 * kMs), DriverStatus::ok);
  EXPECT_TRUE(std::isnan(a.sample.level_m));
  EXPECT_TRUE(a.sample.valid);
  EXPECT_TRUE(std::isfinite(a.driver.true_level_m()));
  ASSERT_EQ(a.read_at(100 * kMs), DriverStatus::ok);
  EXPECT_TRUE(std::isfinite(a.sample.level_m));
}

TEST(SimDriverSensorFaults, InjectedSensorFaultActsFromTheInjection) {
  Active a(base_config());
  ASSERT_EQ(a.read_at(1 * kS), DriverStatus::ok);
  ASSERT_TRUE(a.driver.inject_fault(kT0 + 1 * kS, fault(FaultType::sensor_silence, 0.0, 0.02)));
  EXPECT_EQ(a.read_at(1010 * kMs), DriverStatus::no_new_sample);
  EXPECT_EQ(a.read_at(1020 * kMs), DriverStatus::ok);
}

// ---------------------------------------------------------------------------
// Noise.

std::vector<double> noisy_levels(std::uint64_t seed, int n) {
  config::Config c = base_config();
  c.sim.sensor_noise_m = 0.01;
  c.sim.seed = seed;
  Active a(c);
  std::vector<double> levels;
  for (int k = 1; k <= n; ++k) {
    EXPECT_EQ(a.read_at(k * 10 * kMs), DriverStatus::ok);
    levels.push_back(a.sample.level_m);
  }
  return levels;
}

TEST(SimDriverNoise, SameSeedGivesTheSameNoisySamples) {
  EXPECT_EQ(noisy_levels(7, 50), noisy_levels(7, 50));
  EXPECT_NE(noisy_levels(7, 50), noisy_levels(8, 50));
}

TEST(SimDriverNoise, NoiseHasTheConfiguredSpreadAndSparesTheTrueLevel) {
  config::Config c = base_config(0.3);
  c.sim.sensor_noise_m = 0.01;
  Active a(c);
  ASSERT_EQ(a.driver.write(kT0, pump(equilibrium_flow(c, 0.3))), DriverStatus::ok);
  double sum = 0.0;
  double sum_sq = 0.0;
  constexpr int kN = 2000;
  for (int k = 1; k <= kN; ++k) {
    ASSERT_EQ(a.read_at(k * kMs), DriverStatus::ok);
    const double e = a.sample.level_m - a.driver.true_level_m();
    sum += e;
    sum_sq += e * e;
  }
  const double mean = sum / kN;
  const double sd = std::sqrt(sum_sq / kN - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.001);
  EXPECT_NEAR(sd, 0.01, 0.001);
  EXPECT_NEAR(a.driver.true_level_m(), 0.3, 1e-9);
}

TEST(SimDriverNoise, ReconfigureRestartsTheNoiseSequence) {
  config::Config c = base_config();
  c.sim.sensor_noise_m = 0.01;
  SimDriver d(sim_driver_params_from(c));
  LevelSample s{};
  d.configure();
  d.activate(kT0);
  ASSERT_EQ(d.read(kT0 + kMs, s), DriverStatus::ok);
  const double first = s.level_m;
  d.deactivate(kT0 + kMs);
  d.configure();
  d.activate(kT0);
  ASSERT_EQ(d.read(kT0 + kMs, s), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(s.level_m, first);
  EXPECT_EQ(s.sequence, 1U);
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
