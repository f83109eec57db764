// The diagnosis's residuals and its isolation, each on a small closed loop in
// simulated time: the tank model with a leak, a pump that may deliver less
// than told, and a level sensor that may lie.
#include "tank/control/diagnosis.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <optional>
#include <random>
#include <vector>

namespace tank::control {
namespace {

constexpr double kStep = 0.01;

struct Faults {
  double alpha{1.0};          // the pump delivers alpha q
  double leak_area_m2{0.0};
  double sensor_offset_m{0.0};
  bool sensor_stuck{false};
  double drift_m_s{0.0};
};

// The tank (eq. 40 without the pipe), a proportional controller around the
// equilibrium flow, and the diagnosis watching.
struct Loop {
  explicit Loop(DiagnosisConfig rig = default_rig(), bool report = true, double setpoint = 0.4)
      : rig_(rig), report_(report), setpoint_(setpoint) {
    p_.rig = rig;
    p_.step_s = kStep;
    p_.delay_s = 2.0;
    p_.input_delay_s = 0.0;
    flow_.resize(Diagnoser::flow_storage(p_));
    twin_.resize(Diagnoser::twin_storage(p_));
    history_.resize(DelayLine<1>::required_capacity(2.0, kStep));
    diag_.emplace(model_, p_, flow_, twin_);
    line_.emplace(history_, 2.0, kStep);
    x_ = setpoint;
    line_->push(Vec<1>{x_});
  }
  static DiagnosisConfig default_rig() {
    DiagnosisConfig r;
    r.sensor_noise_m = 1e-3;
    r.flow_noise_m3_s = 1e-7;
    return r;
  }

  // One cycle; returns the diagnosis.
  DiagnosisOutput cycle(const Faults& f = {}) {
    ++k_;
    const double t = static_cast<double>(k_) * kStep;
    // Sensor.
    double y = x_ + noise_(rng_) * rig_.sensor_noise_m + f.sensor_offset_m + f.drift_m_s * drift_t_;
    if (f.drift_m_s != 0.0) drift_t_ += kStep;
    if (f.sensor_stuck) {
      if (!stuck_) held_ = last_y_;
      stuck_ = true;
      y = held_;
    }
    last_y_ = y;
    // A P controller on the reading around the model's equilibrium flow.
    const double q_eq = -model_.f(setpoint_) / model_.g(setpoint_);
    q_ = stop_ ? 0.0 : std::clamp(q_eq + 2e-3 * (setpoint_ - y), 0.0, 2e-4);
    const double delivered = f.alpha * q_;
    DiagnosisInput in;
    in.t_s = t;
    in.fresh_level = true;
    in.level_m = y;
    in.level_delayed_m = yd_.empty() ? y : yd_.front();
    in.commanded_flow_m3_s = q_;
    in.flow_fresh = report_;
    in.reported_flow_m3_s = delivered + noise_(rng_) * rig_.flow_noise_m3_s;
    in.setpoint_m = setpoint_;
    const DiagnosisOutput out = diag_->step(in);
    // The plant.
    const double xd = line_->delayed()(0);
    const double leak = model_.orifice_flow_m3_s(f.leak_area_m2, x_) / model_.params().tank_area_m2;
    x_ = std::max(x_ + kStep * (model_.f(xd) + model_.g(xd) * delivered - leak), 0.0);
    line_->push(Vec<1>{x_});
    // The controller's x(t - d) of the reading (what rt_loop passes).
    yd_.push_back(y);
    if (yd_.size() > static_cast<std::size_t>(2.0 / kStep)) yd_.erase(yd_.begin());
    return out;
  }
  DiagnosisOutput run(double seconds, const Faults& f = {}) {
    DiagnosisOutput out;
    const int n = static_cast<int>(std::lround(seconds / kStep));
    for (int i = 0; i < n; ++i) out = cycle(f);
    return out;
  }
  double time_s() const { return static_cast<double>(k_) * kStep; }

  DiagnosisConfig rig_;
  bool report_;
  double setpoint_;
  bool stop_{false};
  TankModel model_{TankModelParams{}};
  DiagnosisParams p_;
  std::vector<Vec<1>> flow_, twin_, history_;
  std::optional<Diagnoser> diag_;
  std::optional<DelayLine<1>> line_;
  std::vector<double> yd_;
  std::mt19937_64 rng_{7};
  std::normal_distribution<double> noise_{0.0, 1.0};
  double x_{0.0}, q_{0.0}, last_y_{0.0}, held_{0.0}, drift_t_{0.0};
  bool stuck_{false};
  long k_{0};
};

TEST(Diagnosis, AFaultFreeLoopIsolatesNothingForTenMinutes) {
  Loop loop;
  for (int i = 0; i < 60'000; ++i) {
    const auto out = loop.cycle();
    ASSERT_EQ(out.fault_class, FaultClass::none) << "at " << loop.time_s() << " s";
    ASSERT_EQ(out.sensor, SensorVerdict::ok);
  }
}

TEST(Diagnosis, TheJumpWindowMinimisesTheThresholdAndTheFlatlineNeedsADeclaredNoise) {
  Loop loop;
  const DiagnosisDesign& d = loop.diag_->design();
  // The figures docs/control.md quotes for the shipped model at 1 mm noise, 10 ms.
  EXPECT_EQ(d.jump_window, 6U);
  EXPECT_NEAR(d.jump_rate_bound_m_s, 0.0273, 0.0005);
  EXPECT_EQ(d.flatline_samples, 4U);
  // The threshold beats a 10 mm offset by a margin at 1 mm noise, 10 ms.
  EXPECT_LT(d.jump_rate_bound_m_s * d.jump_window * kStep + d.jump_noise_m, 6e-3);
  DiagnosisConfig quiet = Loop::default_rig();
  quiet.sensor_noise_m = 0.0;
  Loop noiseless(quiet);
  EXPECT_EQ(noiseless.diag_->design().flatline_samples, 0U) << "no declared noise: no flatline check";
}

TEST(Diagnosis, AReloadRetunesTheReloadableValuesAndRefusesTheRest) {
  Loop loop;
  loop.run(30.0);
  const DiagnosisDesign before = loop.diag_->design();
  // A reload halves q_max and lowers high-high (control.pump_max_m3_s,
  // safety.level_high_high_m): the jump bound follows them.
  DiagnosisParams p = loop.diag_->params();
  p.pump_max_m3_s = 1.0e-4;
  p.level_high_high_m = 0.55;
  ASSERT_TRUE(loop.diag_->retune(p));
  EXPECT_EQ(loop.diag_->params(), p);
  EXPECT_EQ(loop.diag_->design().jump_rate_bound_m_s, Diagnoser::design(loop.model_, p).jump_rate_bound_m_s);
  EXPECT_LT(loop.diag_->design().jump_rate_bound_m_s, before.jump_rate_bound_m_s);
  // It runs on, fault-free, from the next sample.
  for (int i = 0; i < 6000; ++i) ASSERT_EQ(loop.cycle().fault_class, FaultClass::none) << i;
  // What shapes the storage, or is restart-only, is refused, and nothing changes.
  for (auto change : {+[](DiagnosisParams& q) { q.step_s = 0.005; }, +[](DiagnosisParams& q) { q.delay_s = 1.0; },
                      +[](DiagnosisParams& q) { q.input_delay_s = 0.5; },
                      +[](DiagnosisParams& q) { q.rig.on_leak = FaultReaction::stop; }}) {
    DiagnosisParams bad = p;
    change(bad);
    EXPECT_FALSE(Diagnoser::reloadable_change_only(p, bad));
    EXPECT_FALSE(loop.diag_->retune(bad));
    EXPECT_EQ(loop.diag_->params(), p);
  }
  // A design that is invalid is refused too.
  DiagnosisParams invalid = p;
  invalid.design_noise_m = 0.0;
  EXPECT_FALSE(loop.diag_->retune(invalid));
  EXPECT_EQ(loop.diag_->params(), p);
}

TEST(Diagnosis, AReadingThatJumpsToZeroIsASensorJumpWithinAWindow) {
  Loop loop;
  loop.run(30.0);
  Faults f;
  f.sensor_offset_m = -0.4;
  const double onset = loop.time_s();
  DiagnosisOutput out;
  for (int i = 0; i < 50 && out.sensor == SensorVerdict::ok; ++i) out = loop.cycle(f);
  EXPECT_EQ(out.sensor, SensorVerdict::jump);
  EXPECT_EQ(out.fault_class, FaultClass::sensor);
  EXPECT_LT(out.isolated_s - onset, 0.2);
  EXPECT_LT(out.sensor_offset_m, -0.01);
  // Latched: the reading now sits at 0, steadily, and the verdict stays.
  out = loop.run(5.0, f);
  EXPECT_EQ(out.sensor, SensorVerdict::jump);
}

TEST(Diagnosis, ABiasOfTenMillimetresIsAJump) {
  Loop loop;
  loop.run(30.0);
  Faults f;
  f.sensor_offset_m = 0.010;
  const auto out = loop.run(1.0, f);
  EXPECT_EQ(out.sensor, SensorVerdict::jump);
  EXPECT_NEAR(out.sensor_offset_m, 0.010, 0.004);
}

TEST(Diagnosis, AStuckReadingOfANoisySensorIsAFlatline) {
  Loop loop;
  loop.run(30.0);
  Faults f;
  f.sensor_stuck = true;
  const double onset = loop.time_s();
  DiagnosisOutput out;
  for (int i = 0; i < 500 && out.sensor == SensorVerdict::ok; ++i) out = loop.cycle(f);
  EXPECT_EQ(out.sensor, SensorVerdict::flatline);
  EXPECT_LT(out.isolated_s - onset, 0.1);
}

TEST(Diagnosis, AcknowledgingClearsTheVerdictAndAStuckSensorIsFoundAgain) {
  Loop loop;
  loop.run(30.0);
  Faults f;
  f.sensor_stuck = true;
  EXPECT_EQ(loop.run(1.0, f).sensor, SensorVerdict::flatline);
  loop.diag_->acknowledge();
  EXPECT_EQ(loop.diag_->output().sensor, SensorVerdict::ok);
  EXPECT_EQ(loop.run(1.0, f).sensor, SensorVerdict::flatline);
}

TEST(Diagnosis, APumpThatDeliversHalfIsAPumpFaultWithItsAlpha) {
  Loop loop;
  loop.run(30.0);
  Faults f;
  f.alpha = 0.5;
  const double onset = loop.time_s();
  const auto out = loop.run(5.0, f);
  EXPECT_EQ(out.fault_class, FaultClass::pump);
  EXPECT_NEAR(out.alpha, 0.5, 0.05);
  EXPECT_GE(out.onset_s, onset - 0.1);
  EXPECT_LT(out.isolated_s - onset, 2.0);
}

TEST(Diagnosis, ALeakWithAnHonestPumpIsALeakWithItsFlow) {
  Loop loop;
  loop.run(30.0);
  Faults f;
  f.leak_area_m2 = 1.0e-5;
  const auto out = loop.run(8.0, f);
  EXPECT_EQ(out.fault_class, FaultClass::leak);
  const double leak = TankModel(TankModelParams{}).orifice_flow_m3_s(1.0e-5, 0.4);
  EXPECT_NEAR(out.leak_flow_m3_s, leak, 0.35 * leak);
}

TEST(Diagnosis, WithoutThePumpsReportPumpAndLeakAreOneClass) {
  for (const bool leak : {false, true}) {
    Loop loop(Loop::default_rig(), /*report=*/false);
    loop.run(30.0);
    Faults f;
    if (leak) {
      f.leak_area_m2 = 1.0e-5;
    } else {
      f.alpha = 0.5;
    }
    EXPECT_EQ(loop.run(8.0, f).fault_class, FaultClass::pump_or_leak) << (leak ? "leak" : "pump");
  }
}

TEST(Diagnosis, AReadingThatRisesWithoutInflowIsImplausible) {
  Loop loop;
  loop.run(30.0);
  Faults f;
  f.drift_m_s = 3e-3;  // reads rising at 3 mm/s: no inflow explains it
  const auto out = loop.run(10.0, f);
  EXPECT_EQ(out.sensor, SensorVerdict::implausible);
}

TEST(Diagnosis, AReadingThatDriftsLowLooksLikeALeakAndTheTwinStopsTheAccommodation) {
  Loop loop;
  loop.run(30.0);
  Faults f;
  f.drift_m_s = -2e-3;
  DiagnosisOutput out;
  for (int i = 0; i < 30'000 && !out.accommodation_limit; ++i) out = loop.cycle(f);
  EXPECT_EQ(out.fault_class, FaultClass::leak) << "one level sensor cannot tell a low drift from a leak";
  ASSERT_TRUE(out.accommodation_limit);
  EXPECT_GE(out.twin_level_m, 0.6 - 0.05);
  EXPECT_LT(loop.x_, 0.6) << "the true level stayed below high-high until the limit";
}

TEST(Diagnosis, ASmallLeakIsAccommodatedWithoutReachingTheLimit) {
  Loop loop;
  loop.run(30.0);
  Faults f;
  f.leak_area_m2 = 0.3e-5;
  const auto out = loop.run(120.0, f);
  EXPECT_EQ(out.fault_class, FaultClass::leak);
  EXPECT_FALSE(out.accommodation_limit);
}

TEST(Diagnosis, TheReactionStopIsRequestedForItsClass) {
  DiagnosisConfig rig = Loop::default_rig();
  rig.on_pump_fault = FaultReaction::stop;
  Loop loop(rig);
  loop.run(30.0);
  Faults f;
  f.alpha = 0.5;
  const auto out = loop.run(5.0, f);
  EXPECT_EQ(out.fault_class, FaultClass::pump);
  EXPECT_TRUE(out.stop_requested);
}

}  // namespace
}  // namespace tank::control
