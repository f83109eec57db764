// The sim driver's sensor noise: seeded, with the configured spread, sparing
// the plant's true level, restarted by a reconfigure.
#include "tank/hil/sim_driver.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "sim_driver_fixture.hpp"
#include "tank/config/config.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/hil/plant.hpp"

namespace tank::hil {
namespace {

using namespace sim_driver_test;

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
    // Commanded every read, as the loop does (the pump stops after plant.pump_timeout_ms without one).
    ASSERT_EQ(a.driver.write(kT0 + k * kMs, pump(equilibrium_flow(c, 0.3))), DriverStatus::ok);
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

}  // namespace
}  // namespace tank::hil
