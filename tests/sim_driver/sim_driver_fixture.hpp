// What the sim driver's tests share: the shipped config at a chosen level, pump
// commands, faults and scenarios, and a driver activated at an arbitrary
// CLOCK_MONOTONIC origin (plant time is wall time given as now_ns, no sleeping).
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "alloc_counter.hpp"
#include "tank/config/config.hpp"
#include "tank/control/tank_model.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/hil/sim_driver.hpp"
#include "temp_dir.hpp"

namespace tank::hil::sim_driver_test {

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

inline const fs::path kSourceDir{TANK_SOURCE_DIR};

inline constexpr std::int64_t kMs = 1'000'000;
inline constexpr std::int64_t kS = 1'000'000'000;
// An arbitrary CLOCK_MONOTONIC origin: plant time 0 is wherever activate() is.
inline constexpr std::int64_t kT0 = 123 * kS + 456;

// The shipped config (1 ms step, d = 2 s, no noise) with the level at x0.
inline config::Config base_config(double x0_m = 0.3) {
  config::Config c = config::load_config(kSourceDir / "config" / "tankd.json");
  c.sim.x0_m = x0_m;
  c.sim.scenario.clear();
  return c;
}

inline PumpCommand pump(double flow_m3_s) {
  PumpCommand cmd;
  cmd.flow_m3_s = flow_m3_s;
  cmd.enable = true;
  cmd.safe_state = false;
  return cmd;
}

// Pump flow that balances the main outflow at level x (x' = 0 without faults).
inline double equilibrium_flow(const config::Config& c, double x_m) {
  const control::TankModel m(c.model.tank);
  return -m.f(x_m) / m.g(x_m);
}

inline FaultSpec fault(FaultType type, double start_s, double end_s) {
  FaultSpec f;
  f.type = type;
  f.start_s = start_s;
  f.end_s = end_s;
  return f;
}

inline FaultSpec loss_of_effectiveness(double alpha, double start_s, double end_s) {
  FaultSpec f = fault(FaultType::loss_of_effectiveness, start_s, end_s);
  f.alpha = alpha;
  return f;
}

inline config::Scenario scenario_with(std::vector<FaultSpec> faults) {
  config::Scenario s;
  s.name = "test";
  s.faults = std::move(faults);
  return s;
}

// Configured and activated at kT0.
inline SimDriverParams with_scenario(const config::Config& c, config::Scenario s) {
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
inline config::Config config_file_with_scenario(const TempDir& dir, const std::string& scenario_path) {
  dir.write("etc/tankd.json", R"({"sim": {"x0_m": 0.3, "scenario": ")" + scenario_path + R"("}})");
  return config::load_config(dir.path() / "etc" / "tankd.json");
}

}  // namespace tank::hil::sim_driver_test
