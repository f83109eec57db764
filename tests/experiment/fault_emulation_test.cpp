// The faults tankd emulates on a rig without a simulated plant: what the
// driver is sent and what the law reads, as pure functions of the faults and
// the time since the experiment's start; never anything in the safe state.
#include "tank/experiment/fault_emulation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

namespace {

using tank::config::FaultMask;
using tank::config::FaultSpec;
using tank::config::FaultType;
using tank::config::fault_bit;
using namespace tank::experiment;

constexpr double kQmax = 2.0e-4;

FaultSpec fault(FaultType type, double start_s, double end_s) {
  FaultSpec f;
  f.type = type;
  f.start_s = start_s;
  f.end_s = end_s;
  return f;
}

TEST(FaultEmulation, LossOfEffectivenessScalesTheCommandInItsWindowOnly) {
  FaultSpec loe = fault(FaultType::loss_of_effectiveness, 10.0, 20.0);
  loe.alpha = 0.7;
  const std::vector<FaultSpec> faults{loe};
  FaultMask m = 0;
  EXPECT_DOUBLE_EQ(emulated_pump_flow(faults, 9.99, 1e-4, false, kQmax, m), 1e-4);
  EXPECT_EQ(m, 0U);
  EXPECT_DOUBLE_EQ(emulated_pump_flow(faults, 10.0, 1e-4, false, kQmax, m), 0.7e-4);
  EXPECT_EQ(m, fault_bit(FaultType::loss_of_effectiveness));
  m = 0;
  EXPECT_DOUBLE_EQ(emulated_pump_flow(faults, 20.0, 1e-4, false, kQmax, m), 1e-4) << "end_s is outside";
  EXPECT_EQ(m, 0U);
}

TEST(FaultEmulation, AnAdditiveOffsetIsConstantOrSinusoidalAsTheSpecSays) {
  FaultSpec constant = fault(FaultType::additive, 0.0, 100.0);
  constant.amplitude_m3_s = 2e-5;
  FaultSpec sine = fault(FaultType::additive, 10.0, 100.0);
  sine.amplitude_m3_s = 1e-5;
  sine.period_s = 4.0;
  FaultMask m = 0;
  EXPECT_DOUBLE_EQ(emulated_pump_flow(std::vector<FaultSpec>{constant}, 5.0, 1e-4, false, kQmax, m), 1.2e-4);
  // A quarter period after its start the sine is at its amplitude, half a period after at 0.
  EXPECT_NEAR(emulated_pump_flow(std::vector<FaultSpec>{sine}, 11.0, 1e-4, false, kQmax, m), 1.1e-4, 1e-18);
  EXPECT_NEAR(emulated_pump_flow(std::vector<FaultSpec>{sine}, 12.0, 1e-4, false, kQmax, m), 1e-4, 1e-18);
  EXPECT_NEAR(emulated_pump_flow(std::vector<FaultSpec>{sine}, 13.0, 1e-4, false, kQmax, m), 0.9e-4, 1e-18);
  EXPECT_EQ(m, fault_bit(FaultType::additive));
}

TEST(FaultEmulation, TheSafeStateGetsExactlyZeroWhateverIsEmulated) {
  FaultSpec offset = fault(FaultType::additive, 0.0, 100.0);
  offset.amplitude_m3_s = 1e-4;
  FaultSpec loe = fault(FaultType::loss_of_effectiveness, 0.0, 100.0);
  loe.alpha = 0.5;
  FaultMask m = 0;
  EXPECT_EQ(emulated_pump_flow(std::vector<FaultSpec>{offset, loe}, 5.0, 0.0, true, kQmax, m), 0.0);
  EXPECT_EQ(emulated_pump_flow(std::vector<FaultSpec>{offset, loe}, 5.0, 1e-4, true, kQmax, m), 0.0);
  EXPECT_EQ(m, 0U) << "nothing is emulated in the safe state";
}

TEST(FaultEmulation, AnEmulatedCommandIsClampedToZeroAndThePumpsMaximum) {
  FaultSpec up = fault(FaultType::additive, 0.0, 100.0);
  up.amplitude_m3_s = 1.0;
  FaultSpec down = fault(FaultType::additive, 0.0, 100.0);
  down.amplitude_m3_s = -1.0;
  FaultSpec nan = fault(FaultType::additive, 0.0, 100.0);
  nan.amplitude_m3_s = std::numeric_limits<double>::quiet_NaN();
  FaultMask m = 0;
  EXPECT_EQ(emulated_pump_flow(std::vector<FaultSpec>{up}, 1.0, 1e-4, false, kQmax, m), kQmax);
  EXPECT_EQ(emulated_pump_flow(std::vector<FaultSpec>{down}, 1.0, 1e-4, false, kQmax, m), 0.0);
  EXPECT_EQ(emulated_pump_flow(std::vector<FaultSpec>{nan}, 1.0, 1e-4, false, kQmax, m), 0.0);
}

TEST(FaultEmulation, SensorBiasAndDriftOffsetTheReadingAndPumpFaultsDoNot) {
  FaultSpec bias = fault(FaultType::sensor_bias, 0.0, 10.0);
  bias.offset_m = -0.1;
  FaultSpec drift = fault(FaultType::sensor_drift, 5.0, 100.0);
  drift.rate_m_s = 1e-3;
  FaultSpec loe = fault(FaultType::loss_of_effectiveness, 0.0, 100.0);
  loe.alpha = 0.5;
  const std::vector<FaultSpec> faults{bias, drift, loe};
  FaultMask m = 0;
  EXPECT_DOUBLE_EQ(emulated_level_offset_m(faults, 1.0, m), -0.1);
  EXPECT_EQ(m, fault_bit(FaultType::sensor_bias));
  m = 0;
  EXPECT_DOUBLE_EQ(emulated_level_offset_m(faults, 7.0, m), -0.1 + 2e-3);
  EXPECT_DOUBLE_EQ(emulated_level_offset_m(faults, 15.0, m), 1e-2);
  EXPECT_EQ(m, fault_bit(FaultType::sensor_bias) | fault_bit(FaultType::sensor_drift));
}

TEST(FaultEmulation, SensorNoisesVariancesAddWhileActiveAndOnlyThen) {
  FaultSpec a;
  a.type = FaultType::sensor_noise;
  a.start_s = 2.0;
  a.end_s = 6.0;
  a.noise_m = 3e-3;
  FaultSpec b = a;
  b.start_s = 4.0;
  b.noise_m = 4e-3;
  FaultSpec bias;
  bias.type = FaultType::sensor_bias;
  bias.offset_m = 0.01;
  const std::vector<FaultSpec> faults{a, b, bias};
  tank::config::FaultMask m = 0;
  EXPECT_EQ(emulated_noise_sd_m(faults, 1.0, m), 0.0);
  EXPECT_EQ(m, 0) << "a bias is not noise";
  EXPECT_DOUBLE_EQ(emulated_noise_sd_m(faults, 3.0, m), 3e-3);
  EXPECT_NEAR(emulated_noise_sd_m(faults, 5.0, m), 5e-3, 1e-15);
  EXPECT_EQ(m, fault_bit(FaultType::sensor_noise));
  EXPECT_EQ(emulated_noise_sd_m(faults, 6.0, m), 0.0);
}

TEST(FaultEmulation, OnlyWhatSoftwareCanDoHonestlyIsEmulable) {
  for (std::size_t i = 0; i < tank::config::kFaultTypeCount; ++i) {
    const auto t = static_cast<FaultType>(i);
    const bool expected = t == FaultType::loss_of_effectiveness || t == FaultType::additive ||
                          t == FaultType::sensor_bias || t == FaultType::sensor_drift ||
                          t == FaultType::sensor_noise;
    EXPECT_EQ(emulable(t), expected) << tank::config::to_string(t);
    if (!expected) {
      EXPECT_STRNE(why_not_emulable(t), "it can be emulated") << tank::config::to_string(t);
    }
  }
}

}  // namespace
