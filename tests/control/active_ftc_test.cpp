// The active FTC law inside TankController: tuning, law, anti-windup, NaN,
// cycles in time (elapsed cycles, dropped samples), bumpless mode changes,
// and that the paper's two laws are unchanged.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "tank/control/controller.hpp"

namespace tank::control {
namespace {

using M11 = Eigen::Matrix<double, 1, 1>;
constexpr double kH = 0.01;
constexpr double kD = 2.0;
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// The plant of eq. 40 without faults, plus a constant lumped fault rate,
// stepped exactly as hil::Plant steps it (Euler, level >= 0).
class EulerPlant {
 public:
  EulerPlant(double x0_m, double input_delay_s)
      : level_storage_(DelayLine<1>::required_capacity(kD, kH)),
        flow_storage_(DelayLine<1>::required_capacity(input_delay_s, kH)),
        level_(level_storage_, kD, kH),
        flow_(flow_storage_, input_delay_s, kH),
        x_(x0_m),
        xd_(x0_m) {
    level_.push(Vec<1>{x0_m});
    flow_.push(Vec<1>{0.0});
  }
  void step(double u_m3_s) {
    const double q = std::clamp(u_m3_s, 0.0, 2.0e-4);
    const double q_arriving = flow_.push(Vec<1>{q})(0);
    x_ = std::max(x_ + kH * (model_.f(xd_) + model_.g(xd_) * q_arriving + fault_m_s), 0.0);
    xd_ = level_.push(Vec<1>{x_})(0);
  }
  double level_m() const { return x_; }
  double delayed_level_m() const { return xd_; }
  double fault_m_s{0.0};

 private:
  TankModel model_{TankModelParams{}};
  std::vector<Vec<1>> level_storage_;
  std::vector<Vec<1>> flow_storage_;
  DelayLine<1> level_;
  DelayLine<1> flow_;
  double x_;
  double xd_;
};

struct Rig {
  std::vector<Vec<1>> storage;
  TankController controller;
  Rig(const ControllerParams& p, double delay_s = kD, double step_s = kH,
      double pump_timeout_s = std::numeric_limits<double>::infinity())
      : storage(TankController::storage_capacity(p, delay_s, step_s)),
        controller(TankModel(TankModelParams{}), p, storage, delay_s, step_s, pump_timeout_s) {}
};

ControllerParams active(double input_delay_s = 0.0) {
  ControllerParams p;
  p.mode = ControlMode::active_ftc;
  p.input_delay_s = input_delay_s;
  return p;
}

TEST(ActiveFtcTuning, RuleTunesForTheBelievedDelayPlusTwentyFivePercent) {
  const ActiveFtcTuning t0 = active_ftc_rule(0.0);
  EXPECT_DOUBLE_EQ(t0.gain_k, 0.5);
  EXPECT_DOUBLE_EQ(t0.observer_bandwidth_rad_s, 4.0);
  EXPECT_DOUBLE_EQ(t0.filter_s, 0.0);
  const ActiveFtcTuning t08 = active_ftc_rule(0.8);  // tau_t = 1 s
  EXPECT_DOUBLE_EQ(t08.gain_k, 0.5);
  EXPECT_DOUBLE_EQ(t08.observer_bandwidth_rad_s, 4.0);
  EXPECT_DOUBLE_EQ(t08.filter_s, 0.0);
  const ActiveFtcTuning t4 = active_ftc_rule(4.0);  // tau_t = 5 s
  EXPECT_DOUBLE_EQ(t4.gain_k, 0.16);
  EXPECT_DOUBLE_EQ(t4.observer_bandwidth_rad_s, 32.0 / 25.0);
  EXPECT_DOUBLE_EQ(t4.filter_s, 5.0);
  const ActiveFtcTuning t2 = active_ftc_rule(2.0);  // tau_t = 2.5 s: 8 / tau_t < 32 / tau_t^2
  EXPECT_DOUBLE_EQ(t2.observer_bandwidth_rad_s, 3.2);
  ActiveFtcParams overrides;
  overrides.gain_k = 0.3;
  overrides.filter_s = 1.0;
  const ActiveFtcTuning o = tune_active_ftc(4.0, overrides);
  EXPECT_DOUBLE_EQ(o.gain_k, 0.3);
  EXPECT_DOUBLE_EQ(o.observer_bandwidth_rad_s, 32.0 / 25.0);
  EXPECT_DOUBLE_EQ(o.filter_s, 1.0);
}

TEST(ActiveFtcLaw, ClosesTheModelOnThePredictionWithTheFaultRemoved) {
  const TankModel m{TankModelParams{}};
  const AffineTerms<1, 1> t{Vec<1>{m.f(0.38)}, M11{m.g(0.38)}};
  const Vec<1> e_pred{0.004};
  const Vec<1> delta_hat{-0.0021};
  const double u = active_ftc_law(t, e_pred, delta_hat, M11{0.5})(0);
  EXPECT_NEAR(t.f(0) + t.g(0, 0) * u + delta_hat(0), 0.5 * e_pred(0), 1e-15);
}

TEST(ActiveFtcController, WithoutDelayOrFaultItIsTheNominalLawWithGainK) {
  Rig rig(active());
  EulerPlant plant(0.35, 0.0);
  for (int k = 0; k < 1000; ++k) {
    const auto out = rig.controller.step(plant.level_m());
    EXPECT_EQ(out.prediction_m, out.x_m);
    EXPECT_NEAR(out.fault_rate_m_s, 0.0, 1e-12) << "exact model: no fault, ever";
    const TankModel m{TankModelParams{}};
    const double want = (0.5 * (0.4 - out.x_m) - m.f(out.xd_m) - out.fault_rate_m_s) / m.g(out.xd_m);
    EXPECT_NEAR(out.u_active, want, 1e-14 * std::fabs(want));
    plant.step(out.u);
  }
}

TEST(ActiveFtcController, FeedsTheAppliedFlowToTheObserverSoSaturationAndSafetyOverridesCauseNoWindup) {
  Rig rig(active());
  EulerPlant plant(0.0, 0.0);
  int saturated = 0;
  // An empty tank: the law asks for far more than q_max for ~20 s.
  for (int k = 0; k < 3000; ++k) {
    const auto out = rig.controller.step(plant.level_m());
    saturated += out.status == ControlStatus::saturated_high;
    ASSERT_NEAR(out.fault_rate_m_s, 0.0, 1e-12) << "the saturated flow is what the observer integrates";
    plant.step(out.u);
  }
  EXPECT_GT(saturated, 1000);
  // A safety layer forces flow 0 for 5 s and says so.
  for (int k = 0; k < 500; ++k) {
    const auto out = rig.controller.step(plant.level_m());
    EXPECT_GT(out.u, 0.0);
    rig.controller.record_applied(0.0);
    plant.step(0.0);
    ASSERT_NEAR(out.fault_rate_m_s, 0.0, 1e-12);
  }
  // Released: the level settles without the overshoot a wound-up estimate would cause.
  double worst_above = 0.0;
  for (int k = 0; k < 12000; ++k) {
    const auto out = rig.controller.step(plant.level_m());
    plant.step(out.u);
    worst_above = std::max(worst_above, plant.level_m() - 0.4);
  }
  EXPECT_LT(worst_above, 1e-4);
  EXPECT_NEAR(plant.level_m(), 0.4, 1e-6);
}

TEST(ActiveFtcController, NotBeingToldOfTheOverrideWouldShowAsAFault) {
  // The counterpart of the test above: why record_applied() exists.
  Rig rig(active());
  EulerPlant plant(0.4, 0.0);
  double worst = 0.0;
  for (int k = 0; k < 500; ++k) {
    const auto out = rig.controller.step(plant.level_m());
    plant.step(0.0);  // the pump got 0, the controller believes it got out.u
    worst = std::max(worst, std::fabs(out.fault_rate_m_s));
  }
  EXPECT_GT(worst, 1e-3);
}

// A sensor that stops delivering (timeout, a stalled bus) leaves the loop a
// held sample: learning from it would read the level's standstill under an
// inflow as a fault. Marked as not fresh, the observer coasts on its model.
TEST(ActiveFtcController, AHeldSampleIsNotLearntFrom) {
  for (const bool fresh : {true, false}) {
    Rig rig(active());
    EulerPlant plant(0.2, 0.0);
    for (int k = 0; k < 300; ++k) {
      const auto out = rig.controller.step(plant.level_m());
      plant.step(out.u);
    }
    const double held = plant.level_m();
    double worst = 0.0;
    for (int k = 0; k < 100; ++k) {  // 1 s of the same, held sample while the tank fills
      const auto out = rig.controller.step(held, 1, fresh);
      plant.step(out.u);
      worst = std::max(worst, std::fabs(out.fault_rate_m_s));
    }
    if (fresh) {
      EXPECT_GT(worst, 1e-3) << "learning from the held sample shows as a fault";
    } else {
      EXPECT_LT(worst, 2e-4) << "coasting on the model";
    }
  }
}

TEST(ActiveFtcController, RecordAppliedClampsToThePumpRange) {
  Rig rig(active());
  EulerPlant plant(0.39, 0.0);
  for (double applied : {-1.0, 1.0, kNan}) {
    rig.controller.step(plant.level_m());
    rig.controller.record_applied(applied);
    const double q = std::isfinite(applied) ? std::clamp(applied, 0.0, 2.0e-4) : 0.0;
    plant.step(q);
  }
  const auto out = rig.controller.step(plant.level_m());
  EXPECT_NEAR(out.fault_rate_m_s, 0.0, 1e-12) << "the observer integrated the clamped flows";
}

TEST(ActiveFtcController, EstimatorsRunInEveryModeAndDetectAFault) {
  for (ControlMode mode : {ControlMode::nominal, ControlMode::ftc, ControlMode::active_ftc}) {
    ControllerParams p = active();
    p.mode = mode;
    Rig rig(p);
    EulerPlant plant(0.4, 0.0);
    double detected_at = -1.0;
    ControlOutput out;
    for (int k = 0; k < 3000; ++k) {
      const double t = k * kH;
      plant.fault_m_s = t >= 10.0 ? -2.2e-3 : 0.0;
      out = rig.controller.step(plant.level_m());
      if (detected_at < 0.0 && out.fault_detected) detected_at = t;
      plant.step(out.u);
    }
    EXPECT_NEAR(out.fault_rate_m_s, -2.2e-3, 1e-5) << to_string(mode);
    EXPECT_GT(detected_at, 10.0) << to_string(mode);
    EXPECT_LT(detected_at, 12.0) << to_string(mode);
    EXPECT_GE(out.fault_onset_s, 10.0) << to_string(mode);
    EXPECT_LT(out.fault_onset_s, detected_at) << to_string(mode);
    EXPECT_NEAR(out.fault_flow_m3_s, 2.2e-3 / TankModel{TankModelParams{}}.g(0.4), 1e-6) << to_string(mode);
  }
}

// Item 7: the histories are in time. With an exact model the observer's dead
// reckoning is the plant itself, so x(t - d) must equal the plant's own.
TEST(ActiveFtcController, DroppedSamplesKeepTheDelayedLevelDSecondsBehind) {
  for (ControlMode mode : {ControlMode::nominal, ControlMode::ftc, ControlMode::active_ftc}) {
    ControllerParams p = active(0.5);
    p.mode = mode;
    Rig rig(p);
    EulerPlant plant(0.1, 0.5);
    double worst = 0.0;
    for (int k = 0; k < 6000; ++k) {
      const bool dropped = (k >= 1000 && k < 1050) || (k % 97 == 13);
      const auto out = rig.controller.step(dropped ? kNan : plant.level_m());
      ASSERT_TRUE(std::isfinite(out.xd_m) && std::isfinite(out.u) && std::isfinite(out.fault_rate_m_s));
      if (dropped) {
        ASSERT_EQ(out.status, ControlStatus::non_finite_input);
        ASSERT_EQ(out.u, 0.0);
      }
      // The plant's x(t - d) for this step (it pushes x as it steps).
      worst = std::max(worst, std::fabs(out.xd_m - plant.delayed_level_m()));
      ASSERT_NEAR(out.fault_rate_m_s, 0.0, 1e-12) << "k=" << k;
      plant.step(out.u);
    }
    EXPECT_LT(worst, 1e-12) << to_string(mode);
  }
}

TEST(ActiveFtcController, SkippedCyclesKeepTheDelayedLevelDSecondsBehind) {
  ControllerParams p = active(0.5);
  Rig rig(p);
  EulerPlant plant(0.1, 0.5);
  double worst = 0.0;
  double last_u = 0.0;
  for (int k = 0; k < 6000; ++k) {
    // Every 50th cycle is late by 1..4 cycles: the pump held the last command meanwhile.
    const std::uint32_t skipped = k % 50 == 49 ? static_cast<std::uint32_t>(1 + (k / 50) % 4) : 0U;
    for (std::uint32_t i = 0; i < skipped; ++i) plant.step(last_u);
    const auto out = rig.controller.step(plant.level_m(), 1U + skipped);
    worst = std::max(worst, std::fabs(out.xd_m - plant.delayed_level_m()));
    ASSERT_NEAR(out.fault_rate_m_s, 0.0, 1e-12) << "k=" << k;
    plant.step(out.u);
    last_u = out.u;
  }
  EXPECT_LT(worst, 1e-12);
  EXPECT_EQ(rig.controller.grid_cycles(), 6000U + 120U * 5U / 2U);
}

TEST(ActiveFtcController, WithoutBeingToldOfSkippedCyclesTheDelayedLevelWouldLag) {
  // What elapsed_cycles fixes: calling step() once per late cycle shifts x(t - d).
  Rig rig(active());
  EulerPlant plant(0.0, 0.0);
  double worst = 0.0;
  double last_u = 0.0;
  for (int k = 0; k < 3000; ++k) {
    if (k % 10 == 9) plant.step(last_u);  // a skipped cycle nobody reports
    const auto out = rig.controller.step(plant.level_m());
    worst = std::max(worst, std::fabs(out.xd_m - plant.delayed_level_m()));
    plant.step(out.u);
    last_u = out.u;
  }
  EXPECT_GT(worst, 1e-3);
}

TEST(ActiveFtcController, AGapLongerThanEveryHistoryRestartsFromTheNextSample) {
  Rig rig(active(1.0));
  rig.controller.step(0.2);
  rig.controller.step(0.21);
  const auto out = rig.controller.step(0.3, 1000);  // 10 s: d = 2 s, tau_hat = 1 s
  EXPECT_EQ(out.xd_m, 0.3) << "the new sample is phi again";
  EXPECT_EQ(out.fault_rate_m_s, 0.0);
  EXPECT_EQ(rig.controller.grid_cycles(), 1002U);
}

// A stall of the loop (SIGSTOP, a starved CPU) shorter than the histories:
// the pump saw no command and its own timeout stopped it. Returns whether
// the detector reported a fault from the stall on, and the highest level.
struct StallRun {
  bool detected{false};
  double max_level_m{0.0};
  double level_after_m{0.0};
};
StallRun run_stall(double assumed_pump_timeout_s, std::uint32_t stall_cycles) {
  constexpr double kTau = 0.5;
  constexpr double kPumpTimeout = 0.25;  // the plant's pump
  Rig rig(active(kTau), kD, kH, assumed_pump_timeout_s);
  EulerPlant plant(0.4, kTau);
  double u = 0.0;
  for (int k = 0; k < 6000; ++k) {  // 60 s at the setpoint
    u = rig.controller.step(plant.level_m()).u;
    plant.step(u);
  }
  for (std::uint32_t i = 0; i < stall_cycles; ++i) plant.step(i * kH < kPumpTimeout ? u : 0.0);
  StallRun r;
  ControlOutput out = rig.controller.step(plant.level_m(), 1U + stall_cycles);
  for (int k = 0; k < 3000; ++k) {  // 30 s after it
    r.detected = r.detected || out.fault_detected;
    r.max_level_m = std::max(r.max_level_m, plant.level_m());
    plant.step(out.u);
    out = rig.controller.step(plant.level_m());
  }
  r.level_after_m = plant.level_m();
  return r;
}

TEST(ActiveFtcController, AStallWhoseCatchUpTakesThePumpAsStoppedByItsTimeoutRaisesNoFault) {
  for (std::uint32_t stall : {60U, 150U, 230U}) {  // 0.6 s, 1.5 s, 2.3 s (the histories hold 2 + 0.5 s)
    const StallRun r = run_stall(0.25, stall);
    EXPECT_FALSE(r.detected) << stall << " cycles";
    EXPECT_LE(r.max_level_m, 0.4 + 0.002) << stall << " cycles";
    EXPECT_NEAR(r.level_after_m, 0.4, 0.002) << stall << " cycles";
  }
}

TEST(ActiveFtcController, AStallWhoseCatchUpTookTheCommandAsHeldWouldRaiseAFault) {
  // What the timeout fixes: the flow the stopped pump no longer gave is a phantom loss.
  EXPECT_TRUE(run_stall(std::numeric_limits<double>::infinity(), 150U).detected);
}

TEST(ActiveFtcController, ModeChangesFadeLinearlyFromOneLawToTheOther) {
  ControllerParams p = active();
  p.mode = ControlMode::nominal;
  p.mode_blend_s = 0.1;  // 10 steps
  Rig rig(p);
  rig.controller.step(0.395);
  rig.controller.set_mode(ControlMode::active_ftc);
  for (int k = 1; k <= 12; ++k) {
    const auto out = rig.controller.step(0.395);
    const double w = std::min(1.0, k / 10.0);
    EXPECT_NEAR(rig.controller.active_weight(), w, 1e-12);
    EXPECT_NEAR(out.u, (1.0 - w) * (out.u_nom + out.u_add) + w * out.u_active, 1e-18) << k;
  }
  // active -> ftc: the paper's FTC weight fades in together with the active weight fading out.
  rig.controller.set_mode(ControlMode::ftc);
  for (int k = 1; k <= 12; ++k) {
    const auto out = rig.controller.step(0.395);
    const double w = std::max(0.0, 1.0 - k / 10.0);
    EXPECT_NEAR(rig.controller.active_weight(), w, 1e-12);
    EXPECT_NEAR(rig.controller.ftc_weight(), std::min(1.0, k / 10.0), 1e-12);
    EXPECT_NEAR(out.u, (1.0 - w) * (out.u_nom + out.u_add) + w * out.u_active, 1e-18) << k;
  }
}

TEST(ActiveFtcController, ASwitchAtRestAtTheSetpointDoesNotMoveTheLevel) {
  const ControlMode modes[] = {ControlMode::nominal, ControlMode::ftc, ControlMode::active_ftc};
  for (ControlMode from : modes) {
    for (ControlMode to : modes) {
      if (from == to) continue;
      ControllerParams p = active();
      p.mode = from;
      Rig rig(p);
      EulerPlant plant(0.4, 0.0);
      for (int k = 0; k < 500; ++k) plant.step(rig.controller.step(plant.level_m()).u);
      rig.controller.set_mode(to);
      double worst = 0.0;
      for (int k = 0; k < 1000; ++k) {
        plant.step(rig.controller.step(plant.level_m()).u);
        worst = std::max(worst, std::fabs(plant.level_m() - 0.4));
      }
      EXPECT_LT(worst, 1e-6) << to_string(from) << " -> " << to_string(to);
    }
  }
}

// The paper's laws as they were before the active law existed (eqs. 37, 9):
// their outputs must not change, whatever tau_hat and the estimators do.
TEST(ActiveFtcController, NominalAndFtcOutputsAreBitIdenticalToTheLawsAlone) {
  for (ControlMode mode : {ControlMode::nominal, ControlMode::ftc}) {
    for (double tau_hat : {0.0, 3.0}) {
      ControllerParams p = active(tau_hat);
      p.mode = mode;
      Rig rig(p);
      const TankModel m{TankModelParams{}};
      std::vector<double> seen;
      for (int k = 0; k < 2000; ++k) {
        const double x = 0.3 + 0.1 * std::sin(0.003 * k);
        const auto out = rig.controller.step(x);
        seen.push_back(x);
        const double xd = seen[static_cast<std::size_t>(std::max(0, k - 200))];
        const AffineTerms<1, 1> t{Vec<1>{m.f(xd)}, M11{m.g(xd)}};
        const Vec<1> e{0.4 - x};
        const double u_nom = nominal_law(t, e, M11{0.2})(0);
        const double u_add = mode == ControlMode::ftc ? 1.0 * additive_ftc_law(t, e, 1.0)(0) : 0.0;
        const double u = std::clamp(u_nom + u_add, 0.0, 2.0e-4);
        ASSERT_EQ(out.xd_m, xd) << k;
        ASSERT_EQ(out.u_nom, u_nom) << k;
        ASSERT_EQ(out.u_add, u_add) << k;
        ASSERT_EQ(out.u, u) << k;
      }
    }
  }
}

TEST(ActiveFtcController, NonFiniteMeasurementsNeverReachAnEstimate) {
  Rig rig(active(1.0));
  EulerPlant plant(0.2, 1.0);
  for (int k = 0; k < 5000; ++k) {
    // The first sample is good: before it there is nothing to estimate from.
    const double y = k % 3 == 1 ? kNan : (k % 7 == 3 ? std::numeric_limits<double>::infinity() : plant.level_m());
    const auto out = rig.controller.step(y);
    ASSERT_TRUE(std::isfinite(out.prediction_m) && std::isfinite(out.fault_rate_m_s) &&
                std::isfinite(out.level_estimate_m) && std::isfinite(out.xd_m) && std::isfinite(out.u))
        << k;
    plant.step(out.u);
  }
}

TEST(ActiveFtcController, ValidatesItsParametersNamingThem) {
  ControllerParams p = active();
  p.active.gain_k = -1.0;
  try {
    Rig rig(p);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "controller: active.gain_k must be > 0, got -1.000000");
  }
  p = active();
  p.input_delay_s = -0.5;
  EXPECT_THROW(Rig{p}, std::invalid_argument);
  p = active();
  p.active.observer_bandwidth_rad_s = 200.0;  // w h = 2 at 10 ms
  EXPECT_THROW(Rig{p}, std::invalid_argument);
  Rig rig(active(1.0));
  ControllerParams other = active(2.0);
  EXPECT_THROW(rig.controller.set_params(other), std::invalid_argument) << "tau_hat sizes the histories";
  EXPECT_FALSE(rig.controller.try_set_params(other));
  other = active(1.0);
  other.active.observer_bandwidth_rad_s = 200.0;
  EXPECT_FALSE(rig.controller.try_set_params(other));
  other.active.observer_bandwidth_rad_s = 2.0;
  other.active.detect_threshold_m_s = 1e-3;
  EXPECT_TRUE(rig.controller.try_set_params(other));
  EXPECT_DOUBLE_EQ(rig.controller.tuning().observer_bandwidth_rad_s, 2.0);
  EXPECT_DOUBLE_EQ(rig.controller.detector_params().threshold_m_s, 1e-3);
}

TEST(ActiveFtcController, StorageCoversTheDelayAndThePipe) {
  // d = 2 s, tau_hat = 3 s at 10 ms: level history 202, flows 301, predictor 300 + 201,
  // the detector's delay-mismatch allowance 1.25 * 300 + 1.
  EXPECT_EQ(TankController::storage_capacity(active(3.0), 2.0, 0.01), 202U + 301U + 300U + 201U + 376U);
  EXPECT_EQ(TankController::storage_capacity(active(0.0), 2.0, 0.01), 202U + 1U);
  ControllerParams p = active(3.0);
  std::vector<Vec<1>> small(500);
  EXPECT_THROW(TankController(TankModel{}, p, small, 2.0, 0.01), std::invalid_argument);
}

}  // namespace
}  // namespace tank::control
