// control.mode active_ftc in closed loop, in simulated time, on the real
// hil::Plant and hil::FaultSchedule with the shipped scenarios: the goals of
// the active FTC issue, with the paper's FTC and the nominal law beside it.
//
// Each run is hil::Simulator, tank-sim's closed loop, with the plant and the
// controller given different parameters through the configuration: the
// plant's dead time tau (sim.input_delay_s) against the controller's belief
// tau_hat (control.input_delay_s), an outlet the model does not know
// (sim.plant_model).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "tank/config/config.hpp"
#include "tank/control/controller.hpp"
#include "tank/hil/plant.hpp"
#include "tank/hil/simulator.hpp"

namespace tank::hil {
namespace {

using control::ControlMode;

struct Case {
  std::string scenario{"loe30-leak"};
  ControlMode mode{ControlMode::active_ftc};
  double tau_s{0.0};       // the plant's pipe dead time
  double tau_hat_s{0.0};   // the controller's belief
  double duration_s{150.0};
  double noise_m{0.0};
  std::uint64_t seed{1};
  bool persistent{false};      // the scenario's faults never end
  double outlet_scale{1.0};    // the plant's outlet area / the model's
  double step_s{1.0e-3};
};

struct Outcome {
  double max_fault_m{0.0};      // max |e| from the first fault's start to 30 s after the last one's end
  double iae_fault_m_s{0.0};    // integral of |e| over the same window
  double overshoot_m{0.0};      // max (x - x_ref) before the first fault (the rise)
  double steady_m{0.0};         // mean |e| over the last 10 s
  std::uint64_t saturated_last_100s{0};
  double detected_after_s{std::numeric_limits<double>::quiet_NaN()};  // first detection after the fault's start
  double onset_after_s{std::numeric_limits<double>::quiet_NaN()};     // its onset estimate, from the fault's start
  int alarms_outside{0};        // detections that start outside the fault window
  double delta_on_m_s{0.0};     // the fault's initial level rate at the setpoint (0 without faults)
  double worst_prediction_error_m{0.0};  // |P_k - x_{k + n_tau}| (only when asked)
};

config::Run load(const std::string& scenario) {
  return config::load_run(TANK_SOURCE_DIR "/config/tankd.json",
                          std::filesystem::path(TANK_SOURCE_DIR "/config/scenarios/" + scenario + ".json"));
}

// The case as tank-sim runs it: the plant's pipe and outlet through sim.*
// (sim.input_delay_s, sim.plant_model), the controller's belief through
// control.input_delay_s.
config::Run configure(const Case& c) {
  config::Run run = load(c.scenario);
  run.scenario.duration_s = c.duration_s;
  if (c.persistent) {
    for (auto& f : run.scenario.faults) f.end_s = std::numeric_limits<double>::infinity();
  }
  run.config.control.mode = c.mode;
  run.config.control.input_delay_s = c.tau_hat_s;
  run.config.sim.input_delay_s = c.tau_s;
  run.config.sim.step_s = c.step_s;
  run.config.sim.sensor_noise_m = c.noise_m;
  run.config.sim.seed = c.seed;
  if (c.outlet_scale != 1.0) {
    run.config.sim.plant_model.outlet_area_m2 = c.outlet_scale * run.config.model.tank.outlet_area_m2;
  }
  return run;
}

Outcome simulate(const Case& c, bool check_prediction = false) {
  const config::Run run = configure(c);
  Simulator sim(run.config, run.scenario);

  double fault_from = std::numeric_limits<double>::infinity();
  double fault_to = -std::numeric_limits<double>::infinity();
  for (const auto& f : run.scenario.faults) {
    fault_from = std::min(fault_from, f.start_s);
    fault_to = std::max(fault_to, std::min(f.end_s, c.duration_s) + 30.0);
  }
  Outcome o;
  const double xref = run.config.control.setpoint_m;
  if (!run.scenario.faults.empty()) {
    // The fault's rate at the setpoint with the flow that held it there.
    const Plant& plant = sim.plant();
    const control::TankModel& m = plant.model();
    const double q_eq = -m.f(xref) / m.g(xref);
    const FaultSchedule schedule(run.scenario.faults);
    o.delta_on_m_s = plant.rate_m_s(xref, xref, q_eq, schedule.at(fault_from)) -
                     plant.rate_m_s(xref, xref, q_eq, FaultState{});
  }
  const std::size_t n_tau = sim.controller().input_delay_steps();
  std::vector<double> predictions;
  std::vector<double> levels;
  if (check_prediction) {
    predictions.reserve(sim.total_steps());
    levels.reserve(sim.total_steps());
  }
  bool was_detected = false;
  const Metrics m = sim.run([&](const SimSample& s) {
    const double t = s.t_s;
    if (t >= c.duration_s - 100.0 && s.control.saturated()) ++o.saturated_last_100s;
    if (s.control.fault_detected && !was_detected) {
      if (t >= fault_from && t <= fault_to) {
        if (std::isnan(o.detected_after_s)) {
          o.detected_after_s = t - fault_from;
          o.onset_after_s = s.control.fault_onset_s - fault_from;
        }
      } else {
        ++o.alarms_outside;
      }
    }
    was_detected = s.control.fault_detected;
    if (check_prediction) {
      predictions.push_back(s.control.prediction_m);
      levels.push_back(s.x_m);
    }
  });
  // The figures tank-sim prints (hil/sim/include/tank/hil/simulator.hpp's Metrics).
  o.max_fault_m = std::isnan(m.max_abs_error_fault_m) ? 0.0 : m.max_abs_error_fault_m;
  o.iae_fault_m_s = std::isnan(m.iae_fault_m_s) ? 0.0 : m.iae_fault_m_s;
  o.overshoot_m = m.overshoot_m;
  o.steady_m = m.steady_state_error_m;
  for (std::size_t k = 0; k + n_tau < levels.size(); ++k) {
    o.worst_prediction_error_m = std::max(o.worst_prediction_error_m, std::fabs(predictions[k] - levels[k + n_tau]));
  }
  return o;
}

std::string mm(double m) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f mm", m * 1e3);
  return buf;
}

// --- Paper scenarios without transport delay ---------------------------------

class PaperFaults : public ::testing::TestWithParam<std::string> {};

TEST_P(PaperFaults, FaultWindowErrorAndIaeAreAFractionOfThePaperFtcs) {
  // GIVEN loss of effectiveness and a leak for 80 s <= t < 90 s, tau = 0
  Case c;
  c.scenario = GetParam();
  // WHEN the three laws run it
  c.mode = ControlMode::active_ftc;
  const Outcome active = simulate(c);
  c.mode = ControlMode::ftc;
  const Outcome ftc = simulate(c);
  c.mode = ControlMode::nominal;
  const Outcome nominal = simulate(c);
  std::printf("%s: max|e| nominal %s, ftc %s, active %s; IAE %.1f / %.1f / %.2f mm s\n", c.scenario.c_str(),
              mm(nominal.max_fault_m).c_str(), mm(ftc.max_fault_m).c_str(), mm(active.max_fault_m).c_str(),
              nominal.iae_fault_m_s * 1e3, ftc.iae_fault_m_s * 1e3, active.iae_fault_m_s * 1e3);
  // THEN active FTC keeps |e| <= 2 mm and the IAE to 30 s after the fault <= 10 mm s
  EXPECT_LE(active.max_fault_m, 2e-3);
  EXPECT_LE(active.iae_fault_m_s, 10e-3);
  EXPECT_LT(active.max_fault_m, 0.4 * ftc.max_fault_m);
  EXPECT_LT(active.iae_fault_m_s, 0.2 * ftc.iae_fault_m_s);
  // AND the paper's FTC still beats the nominal law (nothing changed for it)
  EXPECT_LT(ftc.max_fault_m, nominal.max_fault_m);
}

INSTANTIATE_TEST_SUITE_P(Loe, PaperFaults, ::testing::Values("loe20-leak", "loe30-leak", "loe40-leak"),
                         [](const auto& param_info) { return param_info.param.substr(0, 5); });

TEST(ActiveFtcClosedLoop, PersistentFaultLeavesNoSteadyStateError) {
  // GIVEN loe30-leak from 80 s to the end
  Case c;
  c.persistent = true;
  const Outcome active = simulate(c);
  c.mode = ControlMode::ftc;
  const Outcome ftc = simulate(c);
  std::printf("persistent loe30-leak: steady |e| ftc %s, active %s\n", mm(ftc.steady_m).c_str(),
              mm(active.steady_m).c_str());
  // THEN the observer's fault estimate removes it (the paper's FTC keeps an offset)
  EXPECT_LE(active.steady_m, 0.1e-3);
  EXPECT_GT(ftc.steady_m, 1e-3);
}

// --- Transport delay: tau in {1, 2, 4, 8} s, tau_hat in {0.8, 1, 1.2} tau -------

struct DelayCase {
  double tau_s;
  double hat_factor;
};

class TransportDelay : public ::testing::TestWithParam<DelayCase> {};

TEST_P(TransportDelay, NoLimitCycleLittleOvershootAndFaultErrorNearTheCausalFloor) {
  // GIVEN loe30-leak in a 300 s run with a pipe of tau and a controller that believes tau_hat
  Case c;
  c.tau_s = GetParam().tau_s;
  c.tau_hat_s = GetParam().hat_factor * c.tau_s;
  c.duration_s = 300.0;
  // WHEN active FTC runs it
  const Outcome o = simulate(c);
  // The flow already in the pipe when the fault strikes cannot be undone: |delta_on| tau.
  const double floor_m = std::fabs(o.delta_on_m_s) * c.tau_s;
  std::printf("tau %.0f s, tau_hat %.1f s: max|e| %s (%.2f x |delta_on| tau), overshoot %s, last 10 s %s, "
              "saturated in the last 100 s %lu\n",
              c.tau_s, c.tau_hat_s, mm(o.max_fault_m).c_str(), o.max_fault_m / floor_m, mm(o.overshoot_m).c_str(),
              mm(o.steady_m).c_str(), static_cast<unsigned long>(o.saturated_last_100s));
  // THEN no limit cycle: mean |e| over the last 10 s <= 0.1 mm, no saturation in the last 100 s
  EXPECT_LE(o.steady_m, 0.1e-3);
  EXPECT_EQ(o.saturated_last_100s, 0U);
  // AND the rise overshoots <= 2 mm
  EXPECT_LE(o.overshoot_m, 2e-3);
  // AND max |e| from the fault to 30 s after it <= 1.5 |delta_on| tau + 1 mm
  EXPECT_NEAR(std::fabs(o.delta_on_m_s), 2.365e-3, 0.005e-3) << "loe30-leak's initial rate";
  EXPECT_LE(o.max_fault_m, 1.5 * floor_m + 1e-3);
  // AND the detector sees the fault, and nothing else: a delay off by 20 % is
  // covered by its delay-mismatch allowance
  EXPECT_FALSE(std::isnan(o.detected_after_s));
  EXPECT_EQ(o.alarms_outside, 0);
}

INSTANTIATE_TEST_SUITE_P(Grid, TransportDelay,
                         ::testing::Values(DelayCase{1, 0.8}, DelayCase{1, 1.0}, DelayCase{1, 1.2},
                                           DelayCase{2, 0.8}, DelayCase{2, 1.0}, DelayCase{2, 1.2},
                                           DelayCase{4, 0.8}, DelayCase{4, 1.0}, DelayCase{4, 1.2},
                                           DelayCase{8, 0.8}, DelayCase{8, 1.0}, DelayCase{8, 1.2}),
                         [](const auto& param_info) {
                           const DelayCase& d = param_info.param;
                           const char* hat = d.hat_factor < 0.9 ? "0p8" : d.hat_factor > 1.1 ? "1p2" : "1";
                           return "tau" + std::to_string(static_cast<int>(d.tau_s)) + "_hat" + hat;
                         });

TEST(ActiveFtcClosedLoop, PaperFtcLimitCyclesWithAFourSecondPipeWhereActiveFtcDoesNot) {
  // The motivation, kept as a regression check of the comparison.
  Case c;
  c.tau_s = 4.0;
  c.tau_hat_s = 4.0;
  c.duration_s = 300.0;
  const Outcome active = simulate(c);
  c.mode = ControlMode::ftc;
  const Outcome ftc = simulate(c);
  EXPECT_GT(ftc.steady_m, 10e-3);
  EXPECT_GT(ftc.saturated_last_100s, 10'000U);
  EXPECT_LE(active.steady_m, 0.1e-3);
}

// --- Model error, noise --------------------------------------------------------

class OutletMismatch : public ::testing::TestWithParam<double> {};

TEST_P(OutletMismatch, TenPercentLargerOutletInThePlantOnlyLeavesNoSteadyStateError) {
  // GIVEN a plant whose outlet is 10 % larger than the model's (no faults)
  Case c;
  c.scenario = "fault-free";
  c.tau_s = GetParam();
  c.tau_hat_s = GetParam();
  c.outlet_scale = 1.1;
  c.duration_s = 300.0;
  const Outcome active = simulate(c);
  c.mode = ControlMode::nominal;
  const Outcome nominal = simulate(c);
  std::printf("outlet +10 %%, tau %.0f s: steady |e| nominal %s, active %s\n", c.tau_s, mm(nominal.steady_m).c_str(),
              mm(active.steady_m).c_str());
  // THEN the lumped fault estimate absorbs the model error
  EXPECT_LE(active.steady_m, 0.1e-3);
  EXPECT_GT(nominal.steady_m, 1e-3) << "the nominal law cannot: e = model error / K";
}

INSTANTIATE_TEST_SUITE_P(Tau, OutletMismatch, ::testing::Values(0.0, 4.0),
                         [](const auto& param_info) { return "tau" + std::to_string(static_cast<int>(param_info.param)); });

class SensorNoise : public ::testing::TestWithParam<double> {};

TEST_P(SensorNoise, OneMillimetreOfNoiseLeavesAtMostATenthOfItInTheLevel) {
  // GIVEN 1 mm of white sensor noise on loe30-leak
  Case c;
  c.noise_m = 1e-3;
  c.tau_s = GetParam();
  c.tau_hat_s = GetParam();
  c.duration_s = c.tau_s > 0.0 ? 300.0 : 150.0;
  const Outcome o = simulate(c);
  std::printf("1 mm noise, tau %.0f s: steady |e| %s, max|e| in the fault window %s\n", c.tau_s,
              mm(o.steady_m).c_str(), mm(o.max_fault_m).c_str());
  // THEN the true level's steady error is <= 0.2 mm
  EXPECT_LE(o.steady_m, 0.2e-3);
}

INSTANTIATE_TEST_SUITE_P(Tau, SensorNoise, ::testing::Values(0.0, 4.0),
                         [](const auto& param_info) { return "tau" + std::to_string(static_cast<int>(param_info.param)); });

// --- Fault detection -------------------------------------------------------------

struct DetectionCase {
  std::uint64_t seed;
  double step_s;
};

class FaultDetection : public ::testing::TestWithParam<DetectionCase> {};

TEST_P(FaultDetection, NoFalseAlarmInAnHourWithOneMillimetreOfNoise) {
  // GIVEN an hour without faults, 1 mm of sensor noise
  Case c;
  c.scenario = "fault-free";
  c.duration_s = 3600.0;
  c.noise_m = 1e-3;
  c.seed = GetParam().seed;
  c.step_s = GetParam().step_s;
  // THEN the detector never fires
  EXPECT_EQ(simulate(c).alarms_outside, 0);
}

TEST_P(FaultDetection, Loe20LeakIsDetectedWithinTwoSecondsWithOneMillimetreOfNoise) {
  Case c;
  c.scenario = "loe20-leak";
  c.noise_m = 1e-3;
  c.seed = GetParam().seed;
  c.step_s = GetParam().step_s;
  const Outcome o = simulate(c);
  std::printf("loe20-leak, seed %lu, h %.0f ms: detected %.3f s after the onset, onset estimated at +%.3f s\n",
              static_cast<unsigned long>(c.seed), c.step_s * 1e3, o.detected_after_s, o.onset_after_s);
  ASSERT_FALSE(std::isnan(o.detected_after_s));
  EXPECT_LE(o.detected_after_s, 2.0);
  EXPECT_GE(o.onset_after_s, 0.0);
  EXPECT_LE(o.onset_after_s, o.detected_after_s);
  EXPECT_EQ(o.alarms_outside, 0);
}

// 1 ms (tank-sim) and 10 ms (tankd's loop.period_ms): the detector's design follows the step.
INSTANTIATE_TEST_SUITE_P(Seeds, FaultDetection,
                         ::testing::Values(DetectionCase{1, 1e-3}, DetectionCase{2, 1e-3}, DetectionCase{3, 1e-3},
                                           DetectionCase{1, 1e-2}, DetectionCase{2, 1e-2}, DetectionCase{3, 1e-2}),
                         [](const auto& param_info) {
                           return "seed" + std::to_string(param_info.param.seed) +
                                  (param_info.param.step_s < 5e-3 ? "_1ms" : "_10ms");
                         });

TEST(FaultDetectionWithAPipe, NoFalseAlarmInAnHourWhenTheDelayIsTwentyPercentOff) {
  // At tankd's 10 ms (a tenth of the CPU time of 1 ms; the design follows the step).
  for (double hat : {0.8, 1.2}) {
    Case c;
    c.scenario = "fault-free";
    c.duration_s = 3600.0;
    c.step_s = 1e-2;
    c.noise_m = 1e-3;
    c.tau_s = 4.0;
    c.tau_hat_s = hat * c.tau_s;
    EXPECT_EQ(simulate(c).alarms_outside, 0) << "tau_hat " << c.tau_hat_s;
  }
}

// --- The predictor against the real plant ----------------------------------------

class PredictionExactness : public ::testing::TestWithParam<double> {};

TEST_P(PredictionExactness, PredictionIsThePlantsLevelOneDelayAheadWithoutFault) {
  // GIVEN the fault-free plant with a pipe of tau and a controller that knows it
  // (1 s: the pipe shorter than the coil's 2 s; 4 s: longer, the predictor uses its own past)
  Case c;
  c.scenario = "fault-free";
  c.tau_s = GetParam();
  c.tau_hat_s = GetParam();
  c.duration_s = 120.0;
  const Outcome o = simulate(c, true);
  // THEN P_k is the plant's x_{k + n_tau} to rounding, through the rise and the settling
  EXPECT_LT(o.worst_prediction_error_m, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Tau, PredictionExactness, ::testing::Values(1.0, 4.0),
                         [](const auto& param_info) { return "tau" + std::to_string(static_cast<int>(param_info.param)); });

// --- Bumpless mode changes ---------------------------------------------------------

struct SwitchRun {
  double e_at_switch_m{0.0};
  double min_e_m{std::numeric_limits<double>::infinity()};   // e = x - x_ref after the switch
  double max_e_m{-std::numeric_limits<double>::infinity()};
  double final_e_m{0.0};
};

SwitchRun switch_modes(const std::string& scenario, ControlMode from, ControlMode to, double at_s, double tau_s,
                       double noise_m, bool persistent) {
  Case c;
  c.scenario = scenario;
  c.mode = from;
  c.tau_s = tau_s;
  c.tau_hat_s = tau_s;
  c.duration_s = at_s + 60.0;
  c.noise_m = noise_m;
  c.seed = 5;
  c.persistent = persistent;
  const config::Run run = configure(c);
  Simulator sim(run.config, run.scenario);
  SwitchRun r;
  const double xref = run.config.control.setpoint_m;
  const auto switch_step = static_cast<std::uint64_t>(std::llround(at_s / c.step_s));
  for (std::uint64_t k = 0; !sim.done(); ++k) {
    if (k == switch_step) sim.controller().set_mode(to);
    const SimSample s = sim.step();
    if (k == switch_step) r.e_at_switch_m = s.x_m - xref;
    if (k >= switch_step) {
      r.min_e_m = std::min(r.min_e_m, s.x_m - xref);
      r.max_e_m = std::max(r.max_e_m, s.x_m - xref);
    }
  }
  r.final_e_m = sim.plant().level_m() - xref;
  return r;
}

constexpr ControlMode kModes[] = {ControlMode::nominal, ControlMode::ftc, ControlMode::active_ftc};

TEST(BumplessSwitch, AtTheSetpointNoSwitchMovesTheLevelMoreThanHalfAMillimetre) {
  for (double noise_m : {0.0, 1e-3}) {
    for (ControlMode from : kModes) {
      for (ControlMode to : kModes) {
        if (from == to) continue;
        // GIVEN the level at rest at the setpoint (60 s after the rise), no fault
        // WHEN the mode changes
        const SwitchRun r = switch_modes("fault-free", from, to, 60.0, 0.0, noise_m, false);
        // THEN for the next 60 s the level stays within 0.5 mm of the setpoint
        EXPECT_LE(std::max(-r.min_e_m, r.max_e_m), 0.5e-3)
            << control::to_string(from) << " -> " << control::to_string(to) << ", noise " << noise_m;
      }
    }
  }
}

TEST(BumplessSwitch, WithAFourSecondPipeTheNominalAndActiveLawsSwitchWithoutABump) {
  // (the paper's FTC limit-cycles with this pipe: there is no rest to switch from)
  for (auto [from, to] : {std::pair{ControlMode::nominal, ControlMode::active_ftc},
                          std::pair{ControlMode::active_ftc, ControlMode::nominal}}) {
    const SwitchRun r = switch_modes("fault-free", from, to, 100.0, 4.0, 0.0, false);
    EXPECT_LE(std::max(-r.min_e_m, r.max_e_m), 0.5e-3) << control::to_string(from) << " -> " << control::to_string(to);
  }
}

TEST(BumplessSwitch, UnderAPersistentFaultTheLevelMovesFromOneLawsOffsetToTheOthersWithoutOvershoot) {
  for (ControlMode from : kModes) {
    for (ControlMode to : kModes) {
      if (from == to) continue;
      // GIVEN loe30-leak for good, each law at its own steady offset 40 s into the fault
      const SwitchRun r = switch_modes("loe30-leak", from, to, 120.0, 0.0, 0.0, true);
      // THEN after the switch the level stays between the old law's offset and the new one's, +-0.5 mm
      const double lo = std::min(r.e_at_switch_m, r.final_e_m);
      const double hi = std::max(r.e_at_switch_m, r.final_e_m);
      EXPECT_GE(r.min_e_m, lo - 0.5e-3) << control::to_string(from) << " -> " << control::to_string(to);
      EXPECT_LE(r.max_e_m, hi + 0.5e-3) << control::to_string(from) << " -> " << control::to_string(to);
    }
  }
}

}  // namespace
}  // namespace tank::hil
