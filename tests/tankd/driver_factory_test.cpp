// tankd's driver factory: driver.type picks the driver, and each gets its
// parameters from the config (make_driver, socketcan_params_from).
#include "tank/daemon/driver_factory.hpp"

#include <gtest/gtest.h>

#include <string>

#include "tank/config/config.hpp"
#include "tank/drivers/fault_injector.hpp"

namespace tank::daemon {
namespace {

using drivers::DriverError;
using drivers::DriverStatus;
using drivers::LevelSample;

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kT0 = 123'000'000'456;

config::Config base_config() {
  config::Config c = config::load_config(TANK_SOURCE_DIR "/config/tankd.json");
  c.sim.x0_m = 0.3;
  return c;
}

TEST(MakeDriver, SimTypeBuildsTheSimDriver) {
  config::Config c = base_config();
  c.driver.type = config::DriverType::sim;
  const auto d = make_driver(c);
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->name(), "sim");
  EXPECT_NE(d->fault_injector(), nullptr);
  d->configure();
  d->activate(kT0);
  LevelSample s{};
  EXPECT_EQ(d->read(kT0 + 10 * kMs, s), DriverStatus::ok);
  d->deactivate(kT0 + 10 * kMs);
}

TEST(MakeDriver, SocketcanBuildsTheCanDriverWhoseConfigureNamesTheInterface) {
  config::Config c = base_config();
  c.driver.type = config::DriverType::socketcan;
  c.driver.socketcan.interface = "tanknosuch0";
  auto d = make_driver(c);
  EXPECT_EQ(d->name(), "socketcan");
  // No such interface here (and on a kernel without CAN, no AF_CAN at all):
  // configure() fails with a DriverError naming the config key.
  try {
    d->configure();
    FAIL() << "configured a CAN interface that does not exist";
  } catch (const DriverError& e) {
    EXPECT_NE(std::string(e.what()).find("interface tanknosuch0 (driver.socketcan.interface)"), std::string::npos)
        << e.what();
  }
}

TEST(MakeDriver, SocketcanParamsComeFromTheirKeysAndTheSensorTimeout) {
  config::Config c = base_config();
  c.driver.socketcan.interface = "vcan7";
  c.driver.socketcan.level_sensor_id = 0x120;
  c.driver.socketcan.pump_command_id = 0x220;
  c.driver.socketcan.pump_status_id = 0x221;
  c.driver.socketcan.rcvbuf_bytes = 8192;
  c.driver.socketcan.sndbuf_bytes = 4096;
  c.driver.socketcan.reattach_interval_ms = 250.0;
  c.safety.sensor_timeout_ms = 150.0;
  const drivers::SocketCanParams p = socketcan_params_from(c);
  EXPECT_EQ(p.interface, "vcan7");
  EXPECT_EQ(p.ids.level_sensor, 0x120U);
  EXPECT_EQ(p.ids.pump_command, 0x220U);
  EXPECT_EQ(p.ids.pump_status, 0x221U);
  EXPECT_EQ(p.rcvbuf_bytes, 8192U);
  EXPECT_EQ(p.sndbuf_bytes, 4096U);
  EXPECT_EQ(p.reattach_interval_ns, 250'000'000);
  EXPECT_EQ(p.sensor_timeout_ns, 150'000'000);
}

TEST(MakeDriver, SocketcanReceiveBoundAndBabblingDetectorComeFromTheirKeys) {
  config::Config c = base_config();
  // max_rx_per_cycle 0: derived from the bit rate and the period.
  c.driver.socketcan.bitrate_bps = 250000;
  c.loop.period_ms = 20.0;
  EXPECT_EQ(socketcan_params_from(c).max_rx_per_cycle, 91U) << "2 x 20 ms x 250 kbit/s / 111 bits = 90.1";
  c.driver.socketcan.max_rx_per_cycle = 300;
  c.driver.socketcan.babble_rate_factor = 6.0;
  c.driver.socketcan.babble_bound_cycles = 7;
  c.plant.sensor_rate_hz = 50.0;
  const drivers::SocketCanParams p = socketcan_params_from(c);
  EXPECT_EQ(p.max_rx_per_cycle, 300U);
  EXPECT_DOUBLE_EQ(p.babble.rate_factor, 6.0);
  EXPECT_EQ(p.babble.bound_cycles, 7U);
  EXPECT_DOUBLE_EQ(p.babble.sensor_rate_hz, 50.0);
}

TEST(MakeDriver, PumpStatusModeComesFromItsKeyOrThePlantsReport) {
  config::Config c = base_config();
  EXPECT_EQ(socketcan_params_from(c).pump_status, control::PumpStatusMode::optional) << "the default";
  c.driver.socketcan.pump_status = control::PumpStatusMode::absent;
  EXPECT_EQ(socketcan_params_from(c).pump_status, control::PumpStatusMode::absent);
  c.driver.type = config::DriverType::socketcan;
  EXPECT_EQ(make_driver(c)->pump_status_mode(), control::PumpStatusMode::absent);
  // The sim driver's pump reports when plant.pump_reports_flow says so: then it is required.
  c.driver.type = config::DriverType::sim;
  EXPECT_EQ(make_driver(c)->pump_status_mode(), control::PumpStatusMode::required);
  c.plant.pump_reports_flow = false;
  EXPECT_EQ(make_driver(c)->pump_status_mode(), control::PumpStatusMode::absent);
}

}  // namespace
}  // namespace tank::daemon
