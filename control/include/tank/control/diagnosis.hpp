// Fault diagnosis: structured residuals over the level reading and, where the
// pump reports it, the delivered flow; isolation into one FaultClass; the
// sensor verdicts the safety layer acts on. docs/control.md ("Diagnosis")
// derives the thresholds and says what is isolable with which signals.
//
// Residuals, once per cycle of period h:
//   pump    r_p = LP(q_reported) - LP(q_commanded)            (at the pump, no pipe)
//   mass    r_m = deltahat_m - baseline, deltahat_m from an extended-state
//                 observer on x' = f(x_d) + g(x_d) q_in(t - tau_hat) + delta,
//                 q_in the reported flow (else the commanded one)
//   jump    r_j = mean(y, last n samples) - mean(y, the n before)
//                 against the most the level can move in that time
//   flat    n_f consecutive samples within the sensor's resolution,
//                 although it is declared noisy
//
// Isolation (with PumpStatus): a jump, a flatline or r_m > 0 (the level rises
// faster than the delivered flow can fill the tank) is the sensor; r_p is the
// pump; r_m < 0 with r_p quiet is a leak. Without PumpStatus r_m < 0 is
// pump_or_leak. What one level sensor cannot tell apart: a slow downward
// drift from a slowly growing leak (both are r_m < 0 with no jump).
//
// The twin: from an isolated lost flow on, the nominal model integrates the
// flow that was delivered. It is the level the tank would have were the loss a
// sensor error instead; once it reaches safety.level_high_high_m -
// diagnosis.twin_margin_m, accommodation stops (accommodation_limit). So a
// reading that drifts low cannot make the active law overfill the tank.
//
// Pure math over caller-owned storage: O(1) per cycle, no allocation, no
// clock, never throws after construction.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <span>
#include <stdexcept>
#include <string>

#include "tank/control/delay_line.hpp"
#include "tank/control/diagnosis_types.hpp"
#include "tank/control/fault_detector.hpp"
#include "tank/control/observer.hpp"
#include "tank/control/tank_model.hpp"
#include "tank/control/types.hpp"

namespace tank::control {

// The diagnosis's design: what the rig declares plus what the loop is.
struct DiagnosisParams {
  DiagnosisConfig rig{};
  // The noise the detectors are designed for (control.active.sensor_noise_m,
  // as the law's detector): the jump test and the mass balance use the larger
  // of it and the declared noise, so an undeclared noise cannot make them fire.
  double design_noise_m{1.0e-3};
  double step_s{0.01};             // h: the cycle period
  double delay_s{2.0};             // d: the coil's state delay (the twin's)
  double input_delay_s{0.0};       // tau_hat: the pipe's dead time
  double pump_max_m3_s{2.0e-4};    // q_max
  double level_high_high_m{0.6};
  double observer_bandwidth_rad_s{1.0};  // the mass-balance observer
  double pump_filter_s{0.5};             // LP of the pump residual
  double pump_hold_s{0.5};               // r_p above its threshold for this long
  double pump_relative_tolerance{0.05};  // |r_p| <= this share of the command is no fault
  double jump_sigmas{6.0};               // the jump threshold's noise term, in sigmas of r_j
  double flatline_false_per_sample{1.0e-12};  // chance a noisy sensor shows a flatline, per sample
  double impossible_hold_s{5.0};         // at q_max and below the setpoint for this long
  double model_tolerance{0.25};          // a rise beyond the model by this share of its rates is no model error
  double implausible_hold_s{10.0};       // a smaller rise, lasting this long, condemns the sensor too
  double resync_gap_s{0.1};              // no fresh sample for longer (safety.sensor_timeout_ms): the mass balance restarts
  double unknown_after_s{5.0};           // the lumped detector alone, this long after tau_hat: unknown
  friend bool operator==(const DiagnosisParams&, const DiagnosisParams&) = default;
};

// The diagnosis's thresholds as derived from DiagnosisParams (for the record:
// tests, docs, the report).
struct DiagnosisDesign {
  std::uint32_t jump_window{1};          // n: samples per window
  double jump_rate_bound_m_s{0.0};       // R: the most the level can move, either way
  double jump_noise_m{0.0};              // the noise term of the jump threshold
  std::uint32_t flatline_samples{0};     // n_f; 0: the check is off
  FaultDetectorParams mass{};            // the mass-balance residual's detector
};

struct DiagnosisInput {
  double t_s{0.0};            // the cycle's time on the caller's clock: onsets and isolations are stamped with it
  bool fresh_level{false};    // a new sample the safety layer trusts (valid, finite, not timed out)
  double level_m{0.0};
  double level_delayed_m{0.0};  // x(t - d) from the controller's history
  double commanded_flow_m3_s{0.0};  // what the pump was told this cycle (after the safety layer)
  bool flow_fresh{false};           // a PumpStatus no older than the sensor timeout
  double reported_flow_m3_s{0.0};   // its delivered flow
  bool lumped_fault{false};         // the law's own detector (controller.hpp) sees a fault
  double lumped_lost_flow_m3_s{0.0};
  double setpoint_m{0.0};
};

class Diagnoser {
 public:
  static constexpr std::uint32_t kMaxJumpWindow = 128;

  // The storage the caller provides: the flow's (its delay line over tau_hat
  // and the delay-mismatch allowance's ring) and the twin's (its delay line
  // over d).
  static std::size_t flow_storage(const DiagnosisParams& p) {
    return DelayLine<1>::required_capacity(p.input_delay_s, p.step_s) +
           DelayMismatchAllowance::required_capacity(input_delay_steps(p));
  }
  static std::size_t input_delay_steps(const DiagnosisParams& p) noexcept {
    return static_cast<std::size_t>(std::llround(std::max(p.input_delay_s, 0.0) / p.step_s));
  }
  static std::size_t twin_storage(const DiagnosisParams& p) {
    return DelayLine<1>::required_capacity(p.delay_s, p.step_s);
  }

  // Throws std::invalid_argument naming the offending value.
  static DiagnosisDesign design(const TankModel& model, const DiagnosisParams& p) {
    if (!(p.step_s > 0.0 && std::isfinite(p.step_s))) {
      throw std::invalid_argument("diagnosis: step_s must be > 0, got " + std::to_string(p.step_s));
    }
    if (!(p.rig.sensor_noise_m >= 0.0 && p.rig.sensor_resolution_m > 0.0 && p.rig.flow_noise_m3_s >= 0.0 &&
          p.design_noise_m > 0.0)) {
      throw std::invalid_argument("diagnosis: sensor_noise_m and flow_noise_m3_s must be >= 0, "
                                  "sensor_resolution_m and the design noise > 0");
    }
    ExtendedStateObserver<1>::validate(p.observer_bandwidth_rad_s, p.step_s);
    DiagnosisDesign d;
    // R: the fastest the true level can rise (q_max in, nothing out) or fall
    // (the outlet at high-high with the pump off), with 25 % margin for the
    // model's error; a reading that moves more than R t in t jumped.
    const double rise = max_g(model, p) * p.pump_max_m3_s;
    const double fall = std::fabs(model.f(p.level_high_high_m));
    d.jump_rate_bound_m_s = 1.25 * std::max(rise, fall);
    // n minimising R n h + k sigma sqrt(2/n) (the rate term against the noise of two window means).
    const double sigma = std::max({p.rig.sensor_noise_m, p.design_noise_m, p.rig.sensor_resolution_m});
    const double n_star =
        std::pow(p.jump_sigmas * sigma / (std::sqrt(2.0) * d.jump_rate_bound_m_s * p.step_s), 2.0 / 3.0);
    d.jump_window = static_cast<std::uint32_t>(std::clamp(std::round(n_star), 1.0, double{kMaxJumpWindow}));
    d.jump_noise_m = p.jump_sigmas * sigma * std::sqrt(2.0 / d.jump_window) + p.rig.sensor_resolution_m;
    // Flatline: two noisy samples fall within one resolution step of each
    // other with probability p1 ~ 2 res / (2 sigma sqrt(pi)) (the density of
    // their difference at 0); n_f in a row with p1^n_f below the target.
    if (p.rig.sensor_noise_m > 0.0) {
      const double p1 = 2.0 * p.rig.sensor_resolution_m / (2.0 * p.rig.sensor_noise_m * std::sqrt(std::numbers::pi));
      if (p1 < 0.5) {
        d.flatline_samples = static_cast<std::uint32_t>(
            std::max(3.0, std::ceil(std::log(p.flatline_false_per_sample) / std::log(p1))));
      }
    }
    // The mass balance's detector, designed like the law's (fault_detector.hpp).
    const FaultDetectorDesign m = design_fault_detector(sigma, p.observer_bandwidth_rad_s, p.step_s, 0.5, 100.0);
    d.mass = m.params;
    d.mass.warmup_s = std::max(d.mass.warmup_s, 4.0 / p.observer_bandwidth_rad_s + p.delay_s + p.input_delay_s);
    // The constructor's FaultDetector takes d.mass: checked here, so that a
    // design() that returns is one the constructor accepts (the config reader
    // calls design() to judge a file as tankd would).
    if (!detector_params_ok(d.mass)) {
      throw std::invalid_argument("diagnosis: the mass balance's detector comes out invalid, threshold " +
                                  std::to_string(d.mass.threshold_m_s) + " m/s, warm-up " +
                                  std::to_string(d.mass.warmup_s) + " s");
    }
    return d;
  }

  // Throws std::invalid_argument (design(), or storage too small).
  Diagnoser(const TankModel& model, const DiagnosisParams& p, std::span<Vec<1>> flow_storage,
            std::span<Vec<1>> twin_storage)
      : model_(model),
        p_(p),
        d_(design(model, p)),
        flow_line_(flow_storage.first(DelayLine<1>::required_capacity(p.input_delay_s, p.step_s)), p.input_delay_s,
                   p.step_s),
        // What a tau_hat off by +-20 % fakes in the mass balance, as for the law's detector.
        allowance_(flow_storage.subspan(DelayLine<1>::required_capacity(p.input_delay_s, p.step_s)),
                   input_delay_steps(p)),
        twin_line_(twin_storage, p.delay_s, p.step_s),
        observer_(p.observer_bandwidth_rad_s, p.step_s),
        mass_(d_.mass, p.step_s),
        a_pump_(std::exp(-p.step_s / p.pump_filter_s)),
        pump_hold_cycles_(cycles(p.pump_hold_s)),
        impossible_hold_cycles_(cycles(p.impossible_hold_s)),
        implausible_hold_cycles_(std::max<std::uint64_t>(cycles(p.implausible_hold_s), 1U)),
        unknown_cycles_(cycles(p.input_delay_s + p.unknown_after_s)) {
    allowance_.set_filters(p.observer_bandwidth_rad_s, p.step_s, d_.mass.filter_s);
    allowance_.reset();
  }

  // The largest inlet gain g(x) over [0, high-high] (21 points).
  static double max_g(const TankModel& model, const DiagnosisParams& p) noexcept {
    double g = 0.0;
    for (int i = 0; i <= 20; ++i) g = std::max(g, model.g(p.level_high_high_m * i / 20.0));
    return g;
  }

  // The values a reload may change while the diagnosis runs (they come from
  // reloadable keys: control.active.sensor_noise_m, control.pump_max_m3_s,
  // safety.level_high_high_m, safety.sensor_timeout_ms); the rest shapes its
  // storage or is restart-only.
  static bool reloadable_change_only(const DiagnosisParams& from, const DiagnosisParams& to) noexcept {
    DiagnosisParams shape = to;
    shape.design_noise_m = from.design_noise_m;
    shape.pump_max_m3_s = from.pump_max_m3_s;
    shape.level_high_high_m = from.level_high_high_m;
    shape.resync_gap_s = from.resync_gap_s;
    return shape == from;
  }

  // A reload: takes `p` when it differs from the running parameters in
  // reloadable values only and its design is valid (the reload's rules judged
  // it so before sending it), re-derives the thresholds and restarts the
  // residuals from the next sample, as after a gap; latched verdicts stay.
  // False, and nothing changed, otherwise. No allocation.
  bool retune(const DiagnosisParams& p) noexcept {
    if (p == p_) return true;
    if (!reloadable_change_only(p_, p)) return false;
    DiagnosisDesign d;
    try {
      d = design(model_, p);
    } catch (...) {  // only for a design the reload's rules would have refused
      return false;
    }
    p_ = p;
    d_ = d;
    max_g_ = max_g(model_, p_);
    mass_ = FaultDetector(d_.mass, p_.step_s);
    allowance_.set_filters(p_.observer_bandwidth_rad_s, p_.step_s, d_.mass.filter_s);
    primed_ = false;
    have_fresh_ = false;
    flat_count_ = 0;
    rise_count_ = 0;
    return true;
  }

  const DiagnosisDesign& design() const noexcept { return d_; }
  const DiagnosisParams& params() const noexcept { return p_; }
  void set_reactions(FaultReaction on_pump, FaultReaction on_leak) noexcept {
    p_.rig.on_pump_fault = on_pump;
    p_.rig.on_leak = on_leak;
  }

  // The operator acknowledged: everything latched is forgotten, the residuals
  // start afresh (a cause still present is found again).
  void acknowledge() noexcept {
    const double keep_level = observer_.level()(0);
    out_ = DiagnosisOutput{};
    primed_ = false;
    last_level_ = keep_level;
    flat_count_ = 0;
    pump_over_ = 0;
    pump_q_cmd_ = pump_q_rep_ = 0.0;
    impossible_count_ = 0;
    lumped_count_ = 0;
    rise_count_ = 0;
    twin_active_ = false;
  }

  DiagnosisOutput step(const DiagnosisInput& in) noexcept {
    const double t_s = in.t_s;
    now_s_ = t_s;
    DiagnosisOutput& o = out_;
    const double q_cmd = finite_or(in.commanded_flow_m3_s, 0.0);
    const bool use_report = in.flow_fresh && std::isfinite(in.reported_flow_m3_s);
    const double q_in = use_report ? in.reported_flow_m3_s : q_cmd;
    const double q_arriving = flow_line_.push(Vec<1>{q_in})(0);

    // Pump residual: at the pump, no pipe between command and report.
    if (use_report) {
      pump_q_cmd_ = a_pump_ * pump_q_cmd_ + (1.0 - a_pump_) * q_cmd;
      pump_q_rep_ = a_pump_ * pump_q_rep_ + (1.0 - a_pump_) * in.reported_flow_m3_s;
      o.residual_pump_m3_s = pump_q_rep_ - pump_q_cmd_;
      const double tol = p_.pump_relative_tolerance * std::max(pump_q_cmd_, pump_q_rep_) +
                         4.0 * p_.rig.flow_noise_m3_s * std::sqrt((1.0 - a_pump_) / (1.0 + a_pump_)) +
                         1.0e-3 * p_.pump_max_m3_s;
      pump_over_ = std::fabs(o.residual_pump_m3_s) > tol ? pump_over_ + 1U : 0U;
      if (pump_over_ == 1U) pump_onset_s_ = t_s;
    } else {
      o.residual_pump_m3_s = 0.0;
      pump_over_ = 0;
    }

    if (!std::isfinite(in.level_m) || !std::isfinite(in.level_delayed_m)) {
      // The safety layer stops the pump; nothing here learns from it.
      return o;
    }
    if (!primed_) prime(in.level_m);
    if (in.fresh_level) {
      // After a gap without fresh samples (the sensor timed out, the rig was
      // unreachable) nobody knows what the plant did meanwhile: the mass
      // balance starts afresh from the new sample (warm-up again) instead of
      // judging the gap. Latched verdicts stay.
      if (have_fresh_ && t_s - last_fresh_s_ > p_.resync_gap_s) {
        observer_.reset(Vec<1>{in.level_m});
        mass_.reset();
        rise_count_ = 0;
      }
      have_fresh_ = true;
      last_fresh_s_ = t_s;
    }
    // The fastest rise physics allows now: the pump at q_max, or more when the
    // pump reports more arriving (an inflow beyond the pump's range is still
    // water, not a sensor fault).
    jump_rate_bound_m_s_ =
        std::max(d_.jump_rate_bound_m_s, 1.25 * max_g_ * (use_report ? std::max(in.reported_flow_m3_s, 0.0) : 0.0));

    // Mass balance: the observer coasts on its model through a held sample.
    const double xd = in.level_delayed_m;
    // f and g once (a square root each): the cycle's cost is the loop's.
    const double f_xd = model_.f(xd);
    const double g_xd = model_.g(xd);
    const double rate = f_xd + g_xd * q_arriving;
    const Vec<1> bound{std::fabs(g_xd) * p_.pump_max_m3_s + std::fabs(f_xd) + 1.0};
    const bool ok = in.fresh_level ? observer_.update(Vec<1>{rate}, Vec<1>{in.level_m}, bound)
                                   : observer_.predict(Vec<1>{rate}, bound);
    if (!ok) observer_.reset(Vec<1>{in.level_m});
    allowance_.push(q_in);
    mass_.update(observer_.fault_rate()(0), g_xd, q_arriving, allowance_.allowance_m_s(max_g_));
    model_rate_scale_m_s_ = std::fabs(f_xd) + std::fabs(g_xd * q_arriving);
    estimated_rate_m_s_ = rate + observer_.fault_rate()(0);
    o.residual_mass_m_s = mass_.residual_m_s();

    if (in.fresh_level) level_checks(in.level_m, t_s);
    twin_step(q_arriving, in.level_m);
    isolate(in, t_s);
    return o;
  }

  const DiagnosisOutput& output() const noexcept { return out_; }

 private:
  std::uint64_t cycles(double s) const noexcept {
    return static_cast<std::uint64_t>(std::ceil(std::max(s, 0.0) / p_.step_s - 1e-9));
  }
  static double finite_or(double v, double fallback) noexcept { return std::isfinite(v) ? v : fallback; }

  void prime(double level_m) noexcept {
    observer_.reset(Vec<1>{level_m});
    mass_.reset();
    window_count_ = 0;
    window_head_ = 0;
    older_ = older_t_ = recent_ = recent_t_ = 0.0;
    last_level_ = level_m;
    primed_ = true;
  }

  // The jump and flatline checks, on fresh samples only (a held sample is not
  // evidence of a flatline, and its gap is not a jump).
  void level_checks(double y, double t_s) noexcept {
    const std::uint32_t n = d_.jump_window;
    const std::uint32_t ring = 2U * n;
    // Two windows of n samples in one ring of 2n, with running sums of the
    // levels and their times (a gap between samples widens what the level
    // may have moved). The sums are recomputed exactly once per ring turn,
    // so rounding cannot accumulate.
    if (window_count_ == ring) {
      const std::uint32_t leaving_older = window_head_;          // age 2n: leaves the older window
      const std::uint32_t moving = (window_head_ + n) % ring;     // age n: recent -> older
      older_ += window_[moving] - window_[leaving_older];
      older_t_ += window_t_[moving] - window_t_[leaving_older];
      recent_ += y - window_[moving];
      recent_t_ += t_s - window_t_[moving];
    } else {
      // Filling: the first n samples are the older window, the next n the recent one.
      if (window_count_ < n) {
        older_ += y;
        older_t_ += t_s;
      } else {
        recent_ += y;
        recent_t_ += t_s;
      }
      ++window_count_;
    }
    window_[window_head_] = y;
    window_t_[window_head_] = t_s;
    window_head_ = (window_head_ + 1U) % ring;
    if (window_count_ == ring) {
      if (window_head_ == 0U) resum(n);
      const double dn = static_cast<double>(n);
      const double jump = (recent_ - older_) / dn;
      const double allowed = jump_rate_bound_m_s_ * (recent_t_ - older_t_) / dn + d_.jump_noise_m;
      judge_jump(jump, allowed, t_s);
    }
    // Flatline.
    if (d_.flatline_samples > 0U) {
      const bool same = std::fabs(y - last_level_) <= p_.rig.sensor_resolution_m * 1.000001;
      // A reading at the floor of its range may sit there legitimately (an
      // empty tank clamps the encoding at 0).
      const bool at_floor = y <= 2.0 * p_.rig.sensor_resolution_m;
      flat_count_ = same && !at_floor ? flat_count_ + 1U : 0U;
      if (flat_count_ + 1U >= d_.flatline_samples && out_.sensor == SensorVerdict::ok) {
        condemn(SensorVerdict::flatline, t_s - static_cast<double>(flat_count_) * p_.step_s,
                y - observer_.level()(0), t_s);
      }
    }
    last_level_ = y;
  }

  // Exact sums of both windows (the head is at the oldest sample).
  void resum(std::uint32_t n) noexcept {
    older_ = older_t_ = recent_ = recent_t_ = 0.0;
    for (std::uint32_t i = 0; i < n; ++i) {
      const std::uint32_t o = (window_head_ + i) % (2U * n);
      const std::uint32_t r = (window_head_ + n + i) % (2U * n);
      older_ += window_[o];
      older_t_ += window_t_[o];
      recent_ += window_[r];
      recent_t_ += window_t_[r];
    }
  }

  void judge_jump(double jump, double allowed, double t_s) noexcept {
    out_.residual_jump_m = jump;
    if (std::fabs(jump) > allowed && out_.sensor == SensorVerdict::ok) {
      condemn(SensorVerdict::jump, t_s - static_cast<double>(d_.jump_window) * p_.step_s, jump, t_s);
    }
  }

  void condemn(SensorVerdict v, double onset_s, double offset_m, double t_s) noexcept {
    out_.sensor = v;
    out_.fault_class = FaultClass::sensor;
    out_.onset_s = onset_s;
    out_.isolated_s = t_s;
    out_.sensor_offset_m = offset_m;
    out_.alpha = std::numeric_limits<double>::quiet_NaN();
    out_.leak_flow_m3_s = std::numeric_limits<double>::quiet_NaN();
  }

  void twin_step(double q_arriving, double level_m) noexcept {
    if (!twin_active_) {
      twin_x_ = level_m;
      twin_line_.push(Vec<1>{level_m});
      out_.twin_level_m = std::numeric_limits<double>::quiet_NaN();
      return;
    }
    const double xd = twin_line_.delayed()(0);
    twin_x_ = std::max(twin_x_ + p_.step_s * (model_.f(xd) + model_.g(xd) * q_arriving), 0.0);
    twin_line_.push(Vec<1>{twin_x_});
    out_.twin_level_m = twin_x_;
    if (twin_x_ >= p_.level_high_high_m - p_.rig.twin_margin_m) out_.accommodation_limit = true;
  }

  void isolate(const DiagnosisInput& in, double t_s) noexcept {
    DiagnosisOutput& o = out_;
    if (o.sensor != SensorVerdict::ok) {
      o.stop_requested = false;
      return;  // latched: the sensor is condemned until acknowledged
    }
    const bool mass = mass_.detected();
    const double r_m = mass_.residual_m_s();
    const bool pump = pump_over_ >= pump_hold_cycles_ && pump_over_ > 0U;
    const bool with_report = in.flow_fresh;
    FaultClass c = FaultClass::none;
    if (mass && r_m > 0.0 && with_report) {
      // The level rose faster than the delivered flow can fill the tank: no
      // leak or weak pump does that, so it is the sensor. Condemned (flow 0)
      // at once beyond what a model error could explain too
      // (model_tolerance of the model's rates), else once it has lasted
      // implausible_hold_s (a constant model error is learnt into the
      // baseline while all is quiet; a new, lasting rise is not). Until then
      // the reading is above the true level, which errs on the safe side.
      const double onset = onset_of_mass();
      rise_count_ = std::min(rise_count_ + 1U, implausible_hold_cycles_);
      if (r_m > d_.mass.threshold_m_s + mass_.allowance_m_s() + p_.model_tolerance * model_rate_scale_m_s_ ||
          rise_count_ >= implausible_hold_cycles_) {
        condemn(SensorVerdict::implausible, onset, r_m * std::max(t_s - onset, 0.0), t_s);
        return;
      }
      c = FaultClass::sensor;
    } else if (pump) {
      c = FaultClass::pump;
    } else if (mass) {
      // Without the report the sign says nothing: a pump that delivers more
      // or less than told, a leak, an extra inflow all look alike.
      c = with_report ? FaultClass::leak : FaultClass::pump_or_leak;
    } else if (in.lumped_fault) {
      lumped_count_ = std::min(lumped_count_ + 1U, unknown_cycles_ + 1U);
      if (lumped_count_ > unknown_cycles_) c = FaultClass::unknown;
    }
    if (!in.lumped_fault) lumped_count_ = 0;
    if (!(mass && r_m > 0.0 && with_report)) rise_count_ = 0;
    if (c != o.fault_class) {
      if (c != FaultClass::none) {
        o.isolated_s = t_s;
        o.onset_s = c == FaultClass::pump ? pump_onset_s_ : onset_of_mass();
        if (!twin_active_) {
          // The twin starts from the level at isolation: conservative, the
          // flow spent between onset and isolation is small next to the margin.
          twin_active_ = true;
        }
      } else {
        o.onset_s = o.isolated_s = std::numeric_limits<double>::quiet_NaN();
        twin_active_ = o.accommodation_limit;  // a reached limit stays until acknowledged
      }
      o.fault_class = c;
    }
    o.alpha = std::numeric_limits<double>::quiet_NaN();
    o.leak_flow_m3_s = std::numeric_limits<double>::quiet_NaN();
    o.sensor_offset_m = std::numeric_limits<double>::quiet_NaN();
    if (c == FaultClass::pump) {
      o.alpha = pump_q_cmd_ > 1e-3 * p_.pump_max_m3_s ? pump_q_rep_ / pump_q_cmd_ : 0.0;
    } else if (c == FaultClass::leak) {
      o.leak_flow_m3_s = std::max(-r_m * model_.params().tank_area_m2, 0.0);
    } else if (c == FaultClass::pump_or_leak) {
      o.leak_flow_m3_s = -r_m * model_.params().tank_area_m2;  // negative: more arrives than was told
    } else if (c == FaultClass::sensor) {
      o.sensor_offset_m = r_m * std::max(t_s - o.onset_s, 0.0);
    } else if (c == FaultClass::unknown) {
      o.leak_flow_m3_s = in.lumped_lost_flow_m3_s;
    }
    // Accommodation impossible: a lost flow, the pump at q_max, the level still short of the setpoint.
    const bool lost = c == FaultClass::pump || c == FaultClass::leak || c == FaultClass::pump_or_leak;
    const bool at_max = in.commanded_flow_m3_s >= 0.999 * p_.pump_max_m3_s;
    const bool short_of = in.setpoint_m - in.level_m > std::max(3.0 * p_.rig.sensor_noise_m, 1.0e-3);
    // Not while the level still gains at q_max (a fill from low): only a loss
    // the pump's full flow cannot make up.
    const bool not_gaining = estimated_rate_m_s_ <= 0.0;
    impossible_count_ = lost && at_max && short_of && not_gaining ? impossible_count_ + 1U : 0U;
    o.accommodation_impossible = impossible_count_ >= std::max<std::uint64_t>(impossible_hold_cycles_, 1U);
    o.stop_requested = (c == FaultClass::pump && p_.rig.on_pump_fault == FaultReaction::stop) ||
                       ((c == FaultClass::leak || c == FaultClass::pump_or_leak) &&
                        p_.rig.on_leak == FaultReaction::stop);
  }

  double onset_of_mass() const noexcept {
    return now_s_ - static_cast<double>(mass_.cycle() - mass_.onset_cycle()) * p_.step_s;
  }

  TankModel model_;
  DiagnosisParams p_;
  DiagnosisDesign d_;
  DelayLine<1> flow_line_;
  DelayMismatchAllowance allowance_;
  DelayLine<1> twin_line_;
  ExtendedStateObserver<1> observer_;
  FaultDetector mass_;
  double a_pump_;
  std::uint64_t pump_hold_cycles_;
  std::uint64_t impossible_hold_cycles_;
  std::uint64_t implausible_hold_cycles_;
  std::uint64_t unknown_cycles_;

  DiagnosisOutput out_{};
  double now_s_{0.0};
  double max_g_{max_g(model_, p_)};
  double jump_rate_bound_m_s_{0.0};  // this cycle's R (design.jump_rate_bound_m_s, or more with a larger inflow)
  bool have_fresh_{false};
  double last_fresh_s_{0.0};
  double model_rate_scale_m_s_{0.0};  // |f| + |g q_in| of the latest cycle
  double estimated_rate_m_s_{0.0};    // the observer's level rate: the model's plus deltahat
  bool primed_{false};
  std::array<double, 2 * kMaxJumpWindow> window_{};
  std::array<double, 2 * kMaxJumpWindow> window_t_{};
  std::uint32_t window_head_{0};
  std::uint32_t window_count_{0};
  double older_{0.0};
  double older_t_{0.0};
  double recent_{0.0};
  double recent_t_{0.0};
  double last_level_{0.0};
  std::uint32_t flat_count_{0};
  double pump_q_cmd_{0.0};
  double pump_q_rep_{0.0};
  std::uint64_t pump_over_{0};
  double pump_onset_s_{0.0};
  std::uint64_t impossible_count_{0};
  std::uint64_t lumped_count_{0};
  std::uint64_t rise_count_{0};
  bool twin_active_{false};
  double twin_x_{0.0};
};

}  // namespace tank::control
