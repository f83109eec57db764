// The sim driver's faults at plant time: a scenario file (sim.scenario),
// faults injected at run time, and the sensor faults.
#include "tank/hil/sim_driver.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "sim_driver_fixture.hpp"
#include "tank/config/config.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/hil/plant.hpp"

namespace tank::hil {
namespace {

using namespace sim_driver_test;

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

}  // namespace
}  // namespace tank::hil
