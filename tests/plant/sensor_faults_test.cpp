// The level sensor's value faults in the plant library (FaultSchedule ->
// FaultState -> SensorModel): what every simulated rig's sensor delivers.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "tank/hil/faults.hpp"
#include "tank/hil/sensor_model.hpp"

namespace tank::hil {
namespace {

using config::FaultSpec;
using config::FaultType;

FaultSpec fault(FaultType t, double start_s, double end_s) {
  FaultSpec f;
  f.type = t;
  f.start_s = start_s;
  f.end_s = end_s;
  return f;
}

// Readings of a level that rises 1 mm per reading, every 10 ms from t = 0.
std::vector<double> readings(const FaultSchedule& schedule, int n, SensorParams p = {}, double dt_s = 0.01) {
  SensorModel sensor(p);
  std::vector<double> out;
  for (int k = 0; k < n; ++k) {
    const double t_s = k * dt_s;
    out.push_back(sensor.sample(0.3 + 0.001 * k, schedule.at(t_s)).level_m);
  }
  return out;
}

TEST(SensorFaults, NoiseAddsItsStandardDeviationWhileActiveAndLeavesTheBaseNoiseAsItWas) {
  FaultSpec f = fault(FaultType::sensor_noise, 10.0, 60.0);
  f.noise_m = 2e-3;
  const SensorParams p{.noise_m = 1e-3, .seed = 7};
  const auto with = readings(FaultSchedule({f}), 6000, p);
  const auto without = readings(FaultSchedule(), 6000, p);
  // Outside the window the two are the same readings, noise and all: the
  // fault draws from a generator of its own.
  for (int k = 0; k < 1000; ++k) ASSERT_EQ(with[k], without[k]) << k;
  // Inside, the difference is the fault's noise alone: mean 0, SD noise_m.
  double sum = 0.0;
  double sum2 = 0.0;
  for (int k = 1000; k < 6000; ++k) {
    const double d = with[k] - without[k];
    sum += d;
    sum2 += d * d;
  }
  const double n = 5000.0;
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 5 * 2e-3 / std::sqrt(n));
  EXPECT_NEAR(sd, 2e-3, 0.1e-3);
}

TEST(SensorFaults, BiasOffsetsEveryReadingWhileActive) {
  FaultSpec f = fault(FaultType::sensor_bias, 0.05, 0.1);
  f.offset_m = -0.2;
  const auto r = readings(FaultSchedule({f}), 15);
  for (int k = 0; k < 15; ++k) {
    const double want = 0.3 + 0.001 * k + (k >= 5 && k < 10 ? -0.2 : 0.0);
    EXPECT_NEAR(r[k], want, 1e-12) << k;
  }
}

TEST(SensorFaults, DriftGrowsWithTheTimeSinceTheStart) {
  FaultSpec f = fault(FaultType::sensor_drift, 0.05, 1.0);
  f.rate_m_s = 0.5;
  const auto r = readings(FaultSchedule({f}), 10);
  for (int k = 0; k < 10; ++k) {
    const double t_s = k * 0.01;
    const double want = 0.3 + 0.001 * k + (k >= 5 ? 0.5 * (t_s - 0.05) : 0.0);
    EXPECT_NEAR(r[k], want, 1e-12) << k;
  }
}

TEST(SensorFaults, StuckHoldsTheFirstReadingExactlyEvenWithNoise) {
  const FaultSpec f = fault(FaultType::sensor_stuck, 0.05, 0.1);
  const auto r = readings(FaultSchedule({f}), 15, SensorParams{0.01, 3});
  for (int k = 6; k < 10; ++k) EXPECT_EQ(r[k], r[5]) << "exactly the value at the start, k = " << k;
  EXPECT_NE(r[10], r[5]) << "released at end_s";
  EXPECT_NE(r[4], r[5]);
}

TEST(SensorFaults, StuckStartsAfreshOnALaterFault) {
  const auto r = readings(FaultSchedule({fault(FaultType::sensor_stuck, 0.0, 0.03),
                                         fault(FaultType::sensor_stuck, 0.05, 0.08)}),
                          8);
  EXPECT_DOUBLE_EQ(r[2], 0.3);
  EXPECT_DOUBLE_EQ(r[3], 0.303);
  EXPECT_DOUBLE_EQ(r[5], 0.305);
  EXPECT_DOUBLE_EQ(r[7], 0.305);
}

TEST(SensorFaults, SpikeOffsetsOneReadingPerPeriodFromTheStart) {
  FaultSpec f = fault(FaultType::sensor_spike, 0.1, 0.45);
  f.amplitude_m = 0.25;
  f.period_s = 0.1;
  const auto r = readings(FaultSchedule({f}), 60);
  std::vector<int> spikes;
  for (int k = 0; k < 60; ++k) {
    const double clean = 0.3 + 0.001 * k;
    if (std::fabs(r[k] - clean) > 1e-12) {
      EXPECT_NEAR(r[k] - clean, 0.25, 1e-12) << k;
      spikes.push_back(k);
    }
  }
  EXPECT_EQ(spikes, (std::vector<int>{10, 20, 30, 40})) << "at start_s + k period_s, until end_s";
}

TEST(SensorFaults, SpikeIsOneReadingEvenWhenTheSensorIsReadSlowerThanThePeriodAllows) {
  // Readings every 0.25 s and a spike every 0.1 s: each reading after a new
  // outlier instant is one outlier (not several added up).
  FaultSpec f = fault(FaultType::sensor_spike, 0.0, 10.0);
  f.amplitude_m = 0.1;
  f.period_s = 0.1;
  const auto r = readings(FaultSchedule({f}), 4, {}, 0.25);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(r[k], 0.3 + 0.001 * k + 0.1, 1e-12) << k;
}

TEST(SensorFaults, ValueFaultsSetTheirBitsAndLeaveThePlantAlone) {
  FaultSpec b = fault(FaultType::sensor_bias, 0.0, 1.0);
  b.offset_m = 0.1;
  const FaultState s = FaultSchedule({b, fault(FaultType::sensor_stuck, 0.0, 1.0)}).at(0.5);
  EXPECT_EQ(s.active, static_cast<config::FaultMask>(config::fault_bit(FaultType::sensor_bias) |
                                                     config::fault_bit(FaultType::sensor_stuck)));
  EXPECT_EQ(s.active & ~kSensorFaults, 0U);
  EXPECT_DOUBLE_EQ(s.alpha, 1.0);
  EXPECT_DOUBLE_EQ(s.additive_m3_s, 0.0);
  EXPECT_DOUBLE_EQ(s.leak_area_m2, 0.0);
}

TEST(SensorFaults, BiasesOfTwoSchedulesAdd) {
  FaultSpec a = fault(FaultType::sensor_bias, 0.0, 1.0);
  a.offset_m = 0.1;
  FaultSpec b = a;
  b.offset_m = -0.05;
  const FaultState s = FaultSchedule({a}).at(0.5) + FaultSchedule({b}).at(0.5);
  EXPECT_NEAR(s.sensor_offset_m, 0.05, 1e-15);
}

}  // namespace
}  // namespace tank::hil
