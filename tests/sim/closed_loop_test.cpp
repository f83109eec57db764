// Closed loop in simulated time with fault injection: the paper's claims.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include "tank/config/config.hpp"
#include "tank/hil/simulator.hpp"

namespace tank::hil {
namespace {

config::Run load(const std::string& scenario, control::ControlMode mode) {
  auto run = config::load_run(TANK_SOURCE_DIR "/config/tankd.json",
                              std::filesystem::path(TANK_SOURCE_DIR "/config/scenarios/" + scenario + ".json"));
  run.config.control.mode = mode;
  return run;
}

Metrics simulate(const std::string& scenario, control::ControlMode mode) {
  const auto run = load(scenario, mode);
  Simulator sim(run.config, run.scenario);
  return sim.run();
}

TEST(ClosedLoop, FaultFreeLevelSettlesWithinOneMillimetreAfter40s) {
  for (auto mode : {control::ControlMode::nominal, control::ControlMode::ftc}) {
    // GIVEN the fault-free scenario from an empty tank
    const auto run = load("fault-free", mode);
    Simulator sim(run.config, run.scenario);
    // WHEN it runs 150 s
    double worst_after_40s = 0.0;
    sim.run([&](const SimSample& s) {
      if (s.t_s >= 40.0) worst_after_40s = std::max(worst_after_40s, std::fabs(s.xref_m - s.x_m));
    });
    // THEN from 40 s on the level stays within 1 mm of 0.4 m
    EXPECT_LT(worst_after_40s, 1e-3) << control::to_string(mode);
  }
}

class LossOfEffectiveness : public ::testing::TestWithParam<std::string> {};

TEST_P(LossOfEffectiveness, FtcKeepsTheFaultDeviationWithin60PercentOfTheNominalLaws) {
  // GIVEN loss of effectiveness and a leak for 80 s <= t < 90 s
  // WHEN both laws run the same scenario
  const Metrics nominal = simulate(GetParam(), control::ControlMode::nominal);
  const Metrics ftc = simulate(GetParam(), control::ControlMode::ftc);
  // THEN FTC's largest deviation is at most 0.6 x the nominal law's
  ASSERT_TRUE(std::isfinite(nominal.max_abs_error_fault_m));
  EXPECT_GT(nominal.max_abs_error_fault_m, 1e-3) << "the fault must actually disturb the nominal loop";
  EXPECT_LE(ftc.max_abs_error_fault_m, 0.6 * nominal.max_abs_error_fault_m)
      << "nominal " << nominal.max_abs_error_fault_m << " m, ftc " << ftc.max_abs_error_fault_m << " m";
  // AND both recover afterwards
  EXPECT_LT(nominal.steady_state_error_m, 1e-4);
  EXPECT_LT(ftc.steady_state_error_m, 1e-4);
}

INSTANTIATE_TEST_SUITE_P(PaperFigs4And5, LossOfEffectiveness,
                         ::testing::Values("loe20-leak", "loe30-leak", "loe40-leak"),
                         [](const auto& param_info) {
                           std::string n = param_info.param;
                           for (auto& ch : n) ch = ch == '-' ? '_' : ch;
                           return n;
                         });

TEST(ClosedLoop, TrueLyapunovRateIsNonPositiveAlongFaultFreeFtcTrajectoriesWhereverUnsaturated) {
  // GIVEN FTC mode without faults, with setpoint steps up and down
  auto run = load("fault-free", control::ControlMode::ftc);
  run.scenario.duration_s = 60.0;
  int checked = 0;
  for (double x0 : {0.0, 0.3, 0.55}) {
    run.config.sim.x0_m = x0;
    Simulator sim(run.config, run.scenario);
    // WHEN it runs; THEN dV/dt = -e x' (measured on the plant) is <= 0 unless the pump saturates
    sim.run([&](const SimSample& s) {
      if (s.control.status != control::ControlStatus::ok) return;
      const double e = s.xref_m - s.x_m;
      const double vdot_true = -e * s.xdot_m_s;
      ASSERT_LE(vdot_true, 1e-15) << "x0=" << x0 << " t=" << s.t_s;
      ++checked;
    });
  }
  EXPECT_GT(checked, 100000);
}

TEST(ClosedLoop, TransportDelayScenarioStaysBoundedAndRecoversUnderBothLaws) {
  // The paper does not model a pipe dead time; this documents how both laws fare.
  for (auto mode : {control::ControlMode::nominal, control::ControlMode::ftc}) {
    const auto run = load("loe30-leak-transport1s", mode);
    ASSERT_DOUBLE_EQ(run.config.sim.input_delay_s, 1.0);
    Simulator sim(run.config, run.scenario);
    double max_level = 0.0;
    const Metrics m = sim.run([&](const SimSample& s) { max_level = std::max(max_level, s.x_m); });
    EXPECT_LT(max_level, 0.45) << control::to_string(mode);
    EXPECT_LT(m.steady_state_error_m, 1e-3) << control::to_string(mode);
    EXPECT_EQ(m.non_finite_steps, 0U);
  }
}

TEST(ClosedLoopProperty, RandomParametersNeverGiveNaNAndKeepFlowAndLevelBounded) {
  std::mt19937_64 rng(424242);
  auto uni = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  for (int i = 0; i < 40; ++i) {
    auto run = load("loe30-leak", uni(0, 1) < 0.5 ? control::ControlMode::nominal : control::ControlMode::ftc);
    run.config.model.delay_s = uni(0.0, 4.0);
    run.config.control.setpoint_m = uni(0.1, 0.7);
    run.config.control.gain_k = uni(0.05, 1.0);
    run.config.control.gamma_gain = uni(0.0, 5.0);
    run.config.sim.x0_m = uni(0.0, 0.8);
    run.config.sim.input_delay_s = uni(0.0, 1.0);
    run.config.sim.sensor_noise_m = uni(0.0, 0.002);
    run.config.sim.seed = rng();
    run.config.sim.step_s = 0.005;
    run.scenario.faults[0].alpha = uni(0.3, 1.0);
    run.scenario.faults[1].area_m2 = uni(0.0, 3e-5) + 1e-9;
    run.scenario.duration_s = 120.0;
    Simulator sim(run.config, run.scenario);
    const double qmax = run.config.control.pump_max_m3_s;
    sim.run([&](const SimSample& s) {
      ASSERT_TRUE(std::isfinite(s.x_m) && std::isfinite(s.control.u) && std::isfinite(s.q_m3_s)) << "case " << i;
      ASSERT_GE(s.q_m3_s, 0.0);
      ASSERT_LE(s.q_m3_s, qmax);
      ASSERT_GE(s.x_m, 0.0);
      ASSERT_LT(s.x_m, 2.0) << "case " << i << " t " << s.t_s;
    });
  }
}

TEST(ClosedLoop, SensorNoiseIsReproducibleForAGivenSeed) {
  auto run = load("loe30-leak", control::ControlMode::ftc);
  run.config.sim.sensor_noise_m = 0.001;
  run.scenario.duration_s = 1.0;
  auto measured = [](const config::Run& r) {
    std::vector<double> m;
    Simulator sim(r.config, r.scenario);
    sim.run([&](const SimSample& s) { m.push_back(s.measured_m); });
    return m;
  };
  const auto a = measured(run);
  EXPECT_EQ(a, measured(run)) << "same seed, same noise";
  run.config.sim.seed = 2;
  EXPECT_NE(a, measured(run)) << "another seed draws other noise";
}

TEST(Metrics, AreComputedOverTheDocumentedWindows) {
  config::Scenario sc;
  sc.duration_s = 100.0;
  sc.faults.push_back(config::FaultSpec{config::FaultType::leak, 50.0, 60.0, 1.0, 1e-5, 0.0, 0.0});
  MetricsAccumulator acc(sc, 0.0, 1.0);
  control::ControlOutput out;
  for (int t = 0; t < 100; ++t) {
    // level ramps at 11 mm/s (reaches 0.36 m = 90 % at t = 33), then dips by 0.01 at t = 70 (inside 50..90) and 0.05 at t = 95 (outside)
    double x = std::min(0.011 * t, 0.4);
    if (t == 70) x = 0.39;
    if (t == 95) x = 0.35;
    acc.add(t, x, 0.4, out);
  }
  const Metrics m = acc.result();
  EXPECT_NEAR(m.max_abs_error_fault_m, 0.01, 1e-12);
  EXPECT_DOUBLE_EQ(m.rise_time_90_s, 33.0);
  EXPECT_NEAR(m.steady_state_error_m, 0.05 / 10.0, 1e-12);  // mean |e| over t in [90, 100)
  EXPECT_EQ(m.steps, 100U);
}

}  // namespace
}  // namespace tank::hil

namespace tank::hil {
namespace {

// The pump's report in the closed loop: tank-sim's SimSample carries it for a
// diagnosis to use; a pump that does not report gives NaN.
TEST(ClosedLoopPumpReport, AStuckPumpReportsItsFlowAndOneThatDoesNotReportGivesNaN) {
  auto run = config::load_run(TANK_SOURCE_DIR "/config/tankd.json",
                              std::filesystem::path(TANK_SOURCE_DIR "/config/scenarios/pump-stuck.json"));
  {
    Simulator sim(run.config, run.scenario);
    SimSample s;
    while (!sim.done() && s.t_s < 90.0) s = sim.step();
    EXPECT_TRUE(s.pump_reports);
    EXPECT_DOUBLE_EQ(s.pump_reported_m3_s, 5.0e-5) << "stuck at flow_m3_s whatever the law asks";
    EXPECT_EQ(s.pump_fault_bits, 0);
  }
  run.config.plant.pump_reports_flow = false;
  Simulator sim(run.config, run.scenario);
  const SimSample s = sim.step();
  EXPECT_FALSE(s.pump_reports);
  EXPECT_TRUE(std::isnan(s.pump_reported_m3_s));
}

}  // namespace
}  // namespace tank::hil
