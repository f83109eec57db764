// The simulated pump in the plant library: what it puts into the pipe under
// the pump faults (pump_output_m3_s, Plant::step) and what it reports
// (PumpModel), as every simulated rig uses them.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "tank/config/config.hpp"
#include "tank/hil/faults.hpp"
#include "tank/hil/plant.hpp"
#include "tank/hil/pump_model.hpp"

namespace tank::hil {
namespace {

using config::FaultSpec;
using config::FaultType;

FaultState active(FaultSpec f) {
  f.start_s = 0.0;
  return FaultSchedule({f}).at(1.0);
}

FaultSpec of(FaultType t) {
  FaultSpec f;
  f.type = t;
  return f;
}

PlantParams plant_params(double input_delay_s = 0.0) {
  PlantParams p;
  p.x0_m = 0.3;
  p.delay_s = 0.0;
  p.input_delay_s = input_delay_s;
  p.step_s = 0.001;
  return p;
}

TEST(PumpModel, HealthyPumpReportsWhatItDelivers) {
  PumpModel pump(PumpParams{});
  const PumpReport r = pump.report(1e-4, FaultState{});
  EXPECT_DOUBLE_EQ(r.delivered_m3_s, 1e-4);
  EXPECT_DOUBLE_EQ(r.reported_m3_s, 1e-4);
  EXPECT_EQ(r.fault_bits, 0);
}

TEST(PumpModel, LossOfEffectivenessAndAdditiveShowInTheReportedFlowALeakDoesNot) {
  PumpModel pump(PumpParams{});
  FaultSpec loe = of(FaultType::loss_of_effectiveness);
  loe.alpha = 0.7;
  EXPECT_NEAR(pump.report(1e-4, active(loe)).reported_m3_s, 0.7e-4, 1e-18);
  FaultSpec add = of(FaultType::additive);
  add.amplitude_m3_s = -3e-5;
  EXPECT_NEAR(pump.report(1e-4, active(add)).reported_m3_s, 0.7e-4, 1e-18);
  add.amplitude_m3_s = -3e-4;
  EXPECT_DOUBLE_EQ(pump.report(1e-4, active(add)).reported_m3_s, 0.0) << "starved, not reversed";
  FaultSpec leak = of(FaultType::leak);
  leak.area_m2 = 1e-5;
  EXPECT_DOUBLE_EQ(pump.report(1e-4, active(leak)).reported_m3_s, 1e-4);
}

TEST(PumpModel, DeadPumpDeliversAndReportsZeroWithoutFaultBits) {
  const FaultState s = active(of(FaultType::pump_dead));
  EXPECT_DOUBLE_EQ(pump_output_m3_s(1e-4, s), 0.0);
  PumpModel pump(PumpParams{});
  const PumpReport r = pump.report(pump_output_m3_s(1e-4, s), s);
  EXPECT_DOUBLE_EQ(r.reported_m3_s, 0.0);
  EXPECT_EQ(r.fault_bits, 0);
}

TEST(PumpModel, StuckPumpDeliversItsFlowWhateverItIsToldAlsoZero) {
  FaultSpec f = of(FaultType::pump_stuck);
  f.flow_m3_s = 6e-5;
  const FaultState s = active(f);
  EXPECT_DOUBLE_EQ(pump_output_m3_s(0.0, s), 6e-5);
  EXPECT_DOUBLE_EQ(pump_output_m3_s(2e-4, s), 6e-5);
  PumpModel pump(PumpParams{});
  EXPECT_DOUBLE_EQ(pump.report(pump_output_m3_s(0.0, s), s).reported_m3_s, 6e-5);
}

TEST(PumpModel, AlarmStopsThePumpAndReportsOvertemperature) {
  const FaultState s = active(of(FaultType::pump_alarm));
  EXPECT_DOUBLE_EQ(pump_output_m3_s(1e-4, s), 0.0);
  PumpModel pump(PumpParams{});
  const PumpReport r = pump.report(pump_output_m3_s(1e-4, s), s);
  EXPECT_DOUBLE_EQ(r.reported_m3_s, 0.0);
  EXPECT_EQ(r.fault_bits, kPumpFaultOvertemperature);
}

TEST(PumpModel, StoppedWinsOverStuck) {
  FaultSpec stuck = of(FaultType::pump_stuck);
  stuck.flow_m3_s = 6e-5;
  const FaultState s = FaultSchedule({stuck}).at(1.0) + FaultSchedule({of(FaultType::pump_dead)}).at(1.0);
  EXPECT_DOUBLE_EQ(pump_output_m3_s(1e-4, s), 0.0);
}

TEST(PumpModel, FlowSensorBiasOffsetsTheReportNotTheDeliveredFlow) {
  FaultSpec f = of(FaultType::flow_sensor_bias);
  f.offset_m3_s = 2e-5;
  const FaultState s = active(f);
  EXPECT_DOUBLE_EQ(pump_output_m3_s(1e-4, s), 1e-4);
  PumpModel pump(PumpParams{});
  PumpReport r = pump.report(1e-4, s);
  EXPECT_DOUBLE_EQ(r.delivered_m3_s, 1e-4);
  EXPECT_NEAR(r.reported_m3_s, 1.2e-4, 1e-18);
  f.offset_m3_s = -5e-4;
  r = pump.report(1e-4, active(f));
  EXPECT_DOUBLE_EQ(r.reported_m3_s, 0.0) << "a report is never negative";
}

TEST(PumpModel, NoiseIsSeededWithItsOwnStreamAndHasTheConfiguredSpread) {
  auto series = [](std::uint64_t seed) {
    PumpModel pump(PumpParams{1e-6, seed, true});
    std::vector<double> v;
    for (int k = 0; k < 20000; ++k) v.push_back(pump.report(1e-4, FaultState{}).reported_m3_s - 1e-4);
    return v;
  };
  const auto a = series(7);
  EXPECT_EQ(a, series(7)) << "same seed, same noise";
  EXPECT_NE(a, series(8));
  double sum = 0.0, sq = 0.0;
  for (double e : a) {
    sum += e;
    sq += e * e;
  }
  const double mean = sum / static_cast<double>(a.size());
  EXPECT_NEAR(mean, 0.0, 5e-8);
  EXPECT_NEAR(std::sqrt(sq / static_cast<double>(a.size()) - mean * mean), 1e-6, 3e-8);
  EXPECT_NE(PumpModel::stream_seed(7), 7U) << "not the level sensor's stream";
}

TEST(PumpModel, ParamsComeFromSimAndPlantKeys) {
  config::Config c;
  c.sim.flow_noise_m3_s = 3e-6;
  c.sim.seed = 11;
  c.plant.pump_reports_flow = false;
  const PumpParams p = pump_params_from(c);
  EXPECT_DOUBLE_EQ(p.noise_m3_s, 3e-6);
  EXPECT_EQ(p.seed, 11U);
  EXPECT_FALSE(p.reports);
}

TEST(Plant, PumpFaultsOverrideTheFlowBeforeThePipe) {
  // tau = 50 ms: the tank sees the dead pump's 0 only tau after it died.
  Plant plant(plant_params(0.05));
  FaultSpec dead = of(FaultType::pump_dead);
  dead.start_s = 0.1;
  const FaultSchedule schedule({dead});
  for (int k = 0; k < 200; ++k) {
    const double t_s = k * 0.001;
    plant.step(1e-4, schedule.at(t_s));
    if (k == 120) {
      EXPECT_DOUBLE_EQ(plant.pump_flow_m3_s(), 0.0) << "the pump is dead";
      EXPECT_DOUBLE_EQ(plant.delivered_flow_m3_s(), 1e-4) << "the pipe still holds what it pumped before";
    }
  }
  EXPECT_DOUBLE_EQ(plant.delivered_flow_m3_s(), 0.0) << "tau later the tank gets nothing";
}

TEST(Plant, AStuckPumpFillsTheTankAlthoughToldZero) {
  Plant plant(plant_params());
  FaultSpec stuck = of(FaultType::pump_stuck);
  stuck.flow_m3_s = 2e-4;
  const FaultState s = active(stuck);
  const double x0 = plant.level_m();
  for (int k = 0; k < 1000; ++k) plant.step(0.0, s);
  EXPECT_DOUBLE_EQ(plant.delivered_flow_m3_s(), 2e-4);
  EXPECT_GT(plant.level_m(), x0);
}

}  // namespace
}  // namespace tank::hil
