// The sim driver's pump status: the plant library's pump report, measured at
// every read, and its mode from plant.pump_reports_flow.
#include "tank/hil/sim_driver.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "sim_driver_fixture.hpp"
#include "tank/config/config.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/hil/faults.hpp"

namespace tank::hil {
namespace {

using namespace sim_driver_test;
using drivers::PumpStatusSample;

TEST(SimDriverPumpStatus, ReportsTheDeliveredFlowOncePerReadWithTheReadsStamp) {
  Active a(base_config());
  EXPECT_EQ(a.driver.pump_status_mode(), control::PumpStatusMode::required);
  PumpStatusSample s{};
  EXPECT_EQ(a.driver.read_pump_status(kT0, s), DriverStatus::no_new_sample) << "nothing measured before a read";
  ASSERT_EQ(a.driver.write(kT0, pump(1.0e-4)), DriverStatus::ok);
  ASSERT_EQ(a.read_at(20 * kMs), DriverStatus::ok);
  ASSERT_EQ(a.driver.read_pump_status(kT0 + 20 * kMs, s), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(s.delivered_flow_m3_s, 1.0e-4);
  EXPECT_EQ(s.stamp_ns, kT0 + 20 * kMs);
  EXPECT_EQ(s.fault_bits, 0);
  EXPECT_EQ(s.sequence, 1U);
  EXPECT_EQ(a.driver.read_pump_status(kT0 + 20 * kMs, s), DriverStatus::no_new_sample);
  ASSERT_EQ(a.read_at(30 * kMs), DriverStatus::ok);
  ASSERT_EQ(a.driver.read_pump_status(kT0 + 30 * kMs, s), DriverStatus::ok);
  EXPECT_EQ(s.sequence, 2U);
}

TEST(SimDriverPumpStatus, ShowsThePumpFaultsAndTheFlowBias) {
  FaultSpec loe = loss_of_effectiveness(0.5, 0.0, 0.1);
  FaultSpec alarm = fault(FaultType::pump_alarm, 0.1, 0.2);
  FaultSpec stuck = fault(FaultType::pump_stuck, 0.2, 0.3);
  stuck.flow_m3_s = 7.0e-5;
  FaultSpec bias = fault(FaultType::flow_sensor_bias, 0.3, 0.4);
  bias.offset_m3_s = 1.0e-5;
  Active a(base_config(), scenario_with({loe, alarm, stuck, bias}));
  ASSERT_EQ(a.driver.write(kT0, pump(1.0e-4)), DriverStatus::ok);
  PumpStatusSample s{};
  auto status_at = [&](std::int64_t t_ns) {
    EXPECT_EQ(a.read_at(t_ns), DriverStatus::ok);
    EXPECT_EQ(a.driver.read_pump_status(kT0 + t_ns, s), DriverStatus::ok);
    return s;
  };
  EXPECT_NEAR(status_at(50 * kMs).delivered_flow_m3_s, 0.5e-4, 1e-18) << "loss of effectiveness";
  const PumpStatusSample alarmed = status_at(150 * kMs);
  EXPECT_DOUBLE_EQ(alarmed.delivered_flow_m3_s, 0.0);
  EXPECT_EQ(alarmed.fault_bits, kPumpFaultOvertemperature);
  ASSERT_EQ(a.driver.write(kT0 + 150 * kMs, pump(0.0)), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(status_at(250 * kMs).delivered_flow_m3_s, 7.0e-5) << "stuck, although told 0";
  ASSERT_EQ(a.driver.write(kT0 + 250 * kMs, pump(1.0e-4)), DriverStatus::ok);
  EXPECT_NEAR(status_at(350 * kMs).delivered_flow_m3_s, 1.1e-4, 1e-18) << "the report is biased";
  EXPECT_DOUBLE_EQ(a.driver.delivered_flow_m3_s(), 1.0e-4) << "the delivered flow is not";
}

TEST(SimDriverPumpStatus, AbsentWhenThePumpDoesNotReport) {
  config::Config c = base_config();
  c.plant.pump_reports_flow = false;
  Active a(c);
  EXPECT_EQ(a.driver.pump_status_mode(), control::PumpStatusMode::absent);
  ASSERT_EQ(a.read_at(20 * kMs), DriverStatus::ok);
  PumpStatusSample s{};
  EXPECT_EQ(a.driver.read_pump_status(kT0 + 20 * kMs, s), DriverStatus::no_new_sample);
}

TEST(SimDriverPumpStatus, UnavailableWhenNotActive) {
  SimDriver driver(sim_driver_params_from(base_config()));
  PumpStatusSample s{};
  EXPECT_EQ(driver.read_pump_status(kT0, s), DriverStatus::unavailable);
}

TEST(SimDriverSensorFaults, StuckAndBiasActOnTheSamplesRead) {
  FaultSpec bias = fault(FaultType::sensor_bias, 0.0, 0.05);
  bias.offset_m = -0.3;
  Active a(base_config(0.3), scenario_with({bias, fault(FaultType::sensor_stuck, 0.05, 1.0)}));
  ASSERT_EQ(a.driver.write(kT0, pump(2.0e-4)), DriverStatus::ok);
  ASSERT_EQ(a.read_at(10 * kMs), DriverStatus::ok);
  EXPECT_NEAR(a.sample.level_m, a.driver.true_level_m() - 0.3, 1e-12);
  ASSERT_EQ(a.read_at(60 * kMs), DriverStatus::ok);
  const double held_m = a.sample.level_m;
  ASSERT_EQ(a.read_at(500 * kMs), DriverStatus::ok);
  EXPECT_EQ(a.sample.level_m, held_m);
  EXPECT_NE(a.driver.true_level_m(), held_m) << "the tank moved, the reading did not";
}

}  // namespace
}  // namespace tank::hil
