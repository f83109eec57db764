// The simulated rig (eq. 40 with F and tau) on its own, without a controller.
#include "tank/hil/plant.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

namespace tank::hil {
namespace {

PlantParams params(double x0_m = 0.4, double delay_s = 0.0, double input_delay_s = 0.0) {
  PlantParams p;
  p.x0_m = x0_m;
  p.delay_s = delay_s;
  p.input_delay_s = input_delay_s;
  p.step_s = 0.001;
  return p;
}

// Pump flow that balances the main outflow at level x (x' = 0 without faults).
double equilibrium_flow(const PlantParams& p, double x_m) {
  const control::TankModel m(p.tank);
  return -m.f(x_m) / m.g(x_m);
}

TEST(Plant, HoldsItsLevelAtTheEquilibriumFlow) {
  const auto p = params(0.4, 2.0);
  Plant plant(p);
  const double q = equilibrium_flow(p, 0.4);
  for (int k = 0; k < 5000; ++k) plant.step(q, FaultState{});
  EXPECT_NEAR(plant.level_m(), 0.4, 1e-9);
}

TEST(Plant, RateFollowsEq40WithLossOfEffectivenessLeakAndAdditiveFault) {
  Plant plant(params());
  const control::TankModel m(PlantParams{}.tank);
  FaultState f;
  f.alpha = 0.7;
  f.leak_area_m2 = 1e-5;
  f.additive_m3_s = 5e-6;
  const double x = 0.35, xd = 0.3, q = 1e-4;
  const double want =
      m.f(xd) + 0.7 * ((q + 5e-6) * (1 + m.inlet_gain(xd)) - 1e-5 * std::sqrt(2 * 9.81 * x)) / 0.0154;
  EXPECT_NEAR(plant.rate_m_s(x, xd, q, f), want, 1e-15);
}

TEST(Plant, PumpDeliversOnlyBetweenZeroAndItsMaximum) {
  Plant plant(params(0.2));
  plant.step(-1.0, FaultState{});
  EXPECT_DOUBLE_EQ(plant.delivered_flow_m3_s(), 0.0);
  plant.step(1.0, FaultState{});
  EXPECT_DOUBLE_EQ(plant.delivered_flow_m3_s(), PlantParams{}.pump_max_m3_s);
  plant.step(std::numeric_limits<double>::quiet_NaN(), FaultState{});
  EXPECT_DOUBLE_EQ(plant.delivered_flow_m3_s(), 0.0) << "a NaN command is the safe state";
}

TEST(Plant, AnAdditiveFaultCanStarveThePumpButNotReverseIt) {
  Plant plant(params(0.0));
  FaultState f;
  f.additive_m3_s = -1.0;
  plant.step(1e-4, f);
  EXPECT_GE(plant.last_rate_m_s(), 0.0 - 1e-18);  // empty tank: no outflow, no negative inflow
}

TEST(Plant, LevelNeverGoesBelowZero) {
  Plant plant(params(0.001));
  FaultState leak;
  leak.leak_area_m2 = 1e-3;
  for (int k = 0; k < 20000; ++k) {
    plant.step(0.0, leak);
    ASSERT_GE(plant.level_m(), 0.0);
  }
  EXPECT_DOUBLE_EQ(plant.level_m(), 0.0);
}

TEST(Plant, InputTransportDelayShiftsTheInflowByTau) {
  // tau = 0.5 s: a step of the command reaches the tank 500 steps later.
  Plant plant(params(0.0, 0.0, 0.5));
  for (int k = 0; k < 500; ++k) {
    plant.step(1e-4, FaultState{});
    ASSERT_DOUBLE_EQ(plant.delivered_flow_m3_s(), 0.0) << k;
  }
  plant.step(1e-4, FaultState{});
  EXPECT_DOUBLE_EQ(plant.delivered_flow_m3_s(), 1e-4);
}

TEST(Plant, StateDelayFeedsFAndGWithTheLevelFromDSecondsAgo) {
  // Start at 0.4 m with the pump off: for the first d = 1 s the outflow is
  // f(x0) (the initial function), so the level falls linearly.
  const auto p = params(0.4, 1.0);
  Plant plant(p);
  const control::TankModel m(p.tank);
  for (int k = 0; k < 1000; ++k) plant.step(0.0, FaultState{});
  EXPECT_NEAR(plant.level_m(), 0.4 + 1.0 * m.f(0.4), 1e-9);
}

TEST(FaultSchedule, CombinesActiveFaultsAndIgnoresInactiveOnes) {
  using config::FaultSpec;
  using config::FaultType;
  FaultSpec loe{FaultType::loss_of_effectiveness, 10.0, 20.0, 0.8, 0.0, 0.0, 0.0};
  FaultSpec loe2{FaultType::loss_of_effectiveness, 15.0, 25.0, 0.5, 0.0, 0.0, 0.0};
  FaultSpec leak{FaultType::leak, 10.0, 20.0, 1.0, 1e-5, 0.0, 0.0};
  FaultSpec sine{FaultType::additive, 0.0, 100.0, 1.0, 0.0, 2e-5, 4.0};
  FaultSchedule s(std::vector<config::FaultSpec>{loe, loe2, leak, sine});
  EXPECT_DOUBLE_EQ(s.at(9.0).alpha, 1.0);
  EXPECT_DOUBLE_EQ(s.at(12.0).alpha, 0.8);
  EXPECT_DOUBLE_EQ(s.at(16.0).alpha, 0.4);
  EXPECT_DOUBLE_EQ(s.at(20.0).alpha, 0.5) << "end_s is exclusive";
  EXPECT_DOUBLE_EQ(s.at(12.0).leak_area_m2, 1e-5);
  EXPECT_NEAR(s.at(1.0).additive_m3_s, 2e-5, 1e-18);  // sin(pi/2)
  EXPECT_NEAR(s.at(3.0).additive_m3_s, -2e-5, 1e-18);
  EXPECT_EQ(s.at(12.0).active, fault_bit(FaultType::loss_of_effectiveness) | fault_bit(FaultType::leak) |
                                   fault_bit(FaultType::additive));
  EXPECT_EQ(s.at(200.0).active, 0);
}

TEST(Plant, RejectsInvalidParametersNamingThem) {
  auto p = params();
  p.tank.tank_area_m2 = 0.0;
  EXPECT_THROW(Plant{p}, std::invalid_argument);
  p = params();
  p.step_s = -1.0;
  EXPECT_THROW(Plant{p}, std::invalid_argument);
}

// A pump pattern that leaves water in a 0.5 s pipe and a level history that
// is not constant over the 2 s coil.
void run_pattern(Plant& plant, int steps) {
  for (int k = 0; k < steps; ++k) plant.step(k % 700 < 400 ? 1.5e-4 : 0.0, FaultState{});
}

TEST(Plant, AResumedPlantGoesOnExactlyAsTheOneWhoseStateItTook) {
  // GIVEN a plant that has pumped for 3 s, and a fresh one at another level that takes its state
  const auto p = params(0.4, 2.0, 0.5);
  Plant first(p);
  run_pattern(first, 3000);
  Plant second(params(0.1, 2.0, 0.5));
  second.resume(first.state());
  EXPECT_EQ(second.level_m(), first.level_m());
  EXPECT_EQ(second.delayed_level_m(), first.delayed_level_m());
  EXPECT_EQ(second.time_s(), 0.0) << "plant time is the new node's";
  // WHEN both go on with the same commands THEN they stay the same plant, bit for bit
  for (int k = 0; k < 4000; ++k) {
    const double u = k % 500 < 250 ? 0.0 : 1.2e-4;
    first.step(u, FaultState{});
    second.step(u, FaultState{});
    ASSERT_EQ(second.level_m(), first.level_m()) << k;
    ASSERT_EQ(second.delivered_flow_m3_s(), first.delivered_flow_m3_s()) << k;
  }
}

TEST(Plant, CoastingIsThePumpOffForThatLongWithoutMovingPlantTime) {
  const auto p = params(0.4, 2.0, 0.5);
  Plant coasting(p);
  Plant stepped(p);
  run_pattern(coasting, 3000);
  run_pattern(stepped, 3000);
  const double t_s = coasting.time_s();
  coasting.coast(1.25);
  for (int k = 0; k < 1250; ++k) stepped.step(0.0, FaultState{});
  EXPECT_EQ(coasting.level_m(), stepped.level_m());
  EXPECT_EQ(coasting.time_s(), t_s);
  EXPECT_EQ(coasting.delivered_flow_m3_s(), 0.0) << "after the pipe's 0.5 s, nothing arrives";
  const double x = coasting.level_m();
  coasting.coast(0.0);
  coasting.coast(-1.0);
  coasting.coast(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(coasting.level_m(), x) << "no time, no change";
}

TEST(Plant, WhatWasInThePipeStillArrivesWhileThePumpIsOff) {
  // GIVEN a tank fed its equilibrium flow through a 1 s pipe, and the same tank with the pipe emptied
  const auto p = params(0.4, 0.0, 1.0);
  const double q = equilibrium_flow(p, 0.4);
  Plant full(p);
  for (int k = 0; k < 3000; ++k) full.step(q, FaultState{});
  PlantState emptied = full.state();
  for (auto& e : emptied.pipe_history_m3_s) e = {0.0, 0.0};
  Plant empty(p);
  empty.resume(emptied);
  // WHEN both coast for 0.5 s with the pump off
  full.coast(0.5);
  empty.coast(0.5);
  // THEN the full pipe's water (0.5 s of q) reached its tank: at least q g 0.5 s more than the other's
  const control::TankModel m(p.tank);
  EXPECT_GT(full.level_m() - empty.level_m(), 0.9 * 0.5 * q * m.g(0.4));
  EXPECT_LT(full.level_m() - empty.level_m(), 1.1 * 0.5 * q * m.g(0.4));
}

TEST(Plant, ResumeRefusesAStateOfAnotherDelayOrABadLevel) {
  Plant plant(params(0.4, 2.0, 0.5));
  const PlantState other = Plant(params(0.4, 1.0, 0.5)).state();
  try {
    plant.resume(other);
    FAIL() << "a 1 s coil's history taken by a 2 s one";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("level_history_m has 1002 entries"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("needs 2002"), std::string::npos) << e.what();
  }
  PlantState pipe = Plant(params(0.4, 2.0, 0.25)).state();
  EXPECT_THROW(plant.resume(pipe), std::invalid_argument);
  PlantState s = plant.state();
  s.level_history_m[7] = -0.1;
  try {
    plant.resume(s);
    FAIL() << "a negative level";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("level_history_m[7]"), std::string::npos) << e.what();
  }
  s = plant.state();
  s.pipe_history_m3_s[3][1] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(plant.resume(s), std::invalid_argument);
  EXPECT_EQ(plant.level_m(), 0.4) << "a refused state changes nothing";
}

}  // namespace
}  // namespace tank::hil
