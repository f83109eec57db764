// One cycle of TankController (controller.hpp, which includes this header at
// its end): the law's output from a sample, closing the previous cycle once
// its flow is final, dead reckoning through a cycle without a sample or a
// skipped one, the prediction's state-delay terms and the mode blend. Inline,
// so that a step inlines into the loop that schedules it.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "tank/control/controller.hpp"

namespace tank::control {

inline ControlOutput TankController::step(double level_m, std::uint32_t elapsed_cycles, bool fresh) noexcept {
  ControlOutput out;
  out.x_m = level_m;
  out.xref_m = params_.setpoint_m;
  const std::uint32_t elapsed = std::max<std::uint32_t>(elapsed_cycles, 1U);
  grid_cycles_ += elapsed;
  if (primed_ && elapsed > 1U) catch_up(elapsed - 1U);
  if (!std::isfinite(level_m)) {
    out.status = ControlStatus::non_finite_input;
    if (!primed_) {
      out.xd_m = level_m;
      return out;
    }
    // A NaN must not enter any history: the observer's level does, so that
    // x(t - d) keeps its place on the grid. The law commands 0.
    close_cycle();
    const Cycle c = dead_reckon_cycle(0.0);
    out.xd_m = c.xd_m;
    out.prediction_m = c.prediction_m;
    estimator_outputs(out);
    advance_blend();
    return out;
  }
  const bool was_primed = primed_;
  if (primed_) {
    close_cycle();
  } else {
    prime(level_m);
  }
  const double xhat = observer_.level()(0);
  const double xd = history_.push(Vec<1>{level_m})(0);
  out.xd_m = xd;
  out.innovation_m = level_m - xhat;

  const double f_xd = model_.f(xd);
  const double g_xd = model_.g(xd);
  const AffineTerms<1, 1> terms{Vec<1>{f_xd}, Eigen::Matrix<double, 1, 1>{g_xd}};
  const Vec<1> e{params_.setpoint_m - level_m};
  out.u_nom = nominal_law<1, 1>(terms, e, Eigen::Matrix<double, 1, 1>{params_.gain_k})(0);
  advance_blend();
  out.u_add = ftc_weight_ > 0.0 ? ftc_weight_ * additive_ftc_law<1, 1>(terms, e, params_.gamma_gain)(0) : 0.0;

  // The active law on the prediction: u = [K (x_ref - P) - f(z) - deltahat] / g(z).
  const double p = predictor_.predict(Vec<1>{level_m}, Vec<1>{delta_bar_})(0);
  out.prediction_m = p;
  const AffineTerms<1, 1> terms_z = z_terms(f_xd, g_xd);
  out.u_active = active_ftc_law<1, 1>(terms_z, Vec<1>{params_.setpoint_m - p}, observer_.fault_rate(),
                                      Eigen::Matrix<double, 1, 1>{tuning_.gain_k})(0);

  // Exactly the paper's laws while the active weight is 0 (their outputs
  // stay bit-identical, and a NaN of the unused law cannot leak in).
  double u_raw = out.u_nom + out.u_add;
  if (active_weight_ == 1.0) {
    u_raw = out.u_active;
  } else if (active_weight_ > 0.0) {
    u_raw = (1.0 - active_weight_) * u_raw + active_weight_ * out.u_active;
  }
  out.v = TrackingLyapunov<1>::value(e);

  if (!std::isfinite(u_raw)) {
    out.u = 0.0;
    out.status = ControlStatus::non_finite_output;
  } else if (u_raw < 0.0) {
    out.u = 0.0;
    out.status = ControlStatus::saturated_low;
  } else if (u_raw > params_.pump_max_m3_s) {
    out.u = params_.pump_max_m3_s;
    out.status = ControlStatus::saturated_high;
  } else {
    out.u = u_raw;
  }
  out.vdot = lyapunov_rate<1, 1>(terms, e, Vec<1>{out.u});

  // The first sample always primes: there is nothing to coast on before it.
  pending_ = Pending{out.u, terms_z.f(0), terms_z.g(0, 0), f_xd, g_xd, level_m, fresh || !was_primed};
  out.level_estimate_m = xhat;
  estimator_outputs(out);
  return out;
}

inline void TankController::prime(double level_m) noexcept {
  flow_.fill(Vec<1>{0.0});
  predictor_.prime(Vec<1>{level_m}, Vec<1>{model_.f(level_m)});
  observer_.reset(Vec<1>{level_m});
  detector_.reset();
  allowance_.reset();
  delta_bar_ = 0.0;
  detector_base_cycle_ = grid_cycles_ - 1U;
  primed_ = true;
}

inline void TankController::close_cycle() noexcept {
  const Pending& pc = pending_;
  flow_.push(Vec<1>{pc.q});
  predictor_.commit(Vec<1>{pc.f_z + pc.g_z * pc.q});
  // Without a pipe the flow arriving is the one just sent: taken directly,
  // not through the ring (a store-to-load round trip on the loop's critical path).
  const double q_arriving = layout_.input_delay_steps == 0U ? pc.q : flow_.at(layout_.input_delay_steps)(0);
  const Vec<1> rate{pc.f_xd + pc.g_xd * q_arriving};
  // |deltahat| within the rates the plant can have: g q_max + |f|.
  const Vec<1> bound{std::fabs(pc.g_xd) * params_.pump_max_m3_s + std::fabs(pc.f_xd)};
  const bool ok = pc.measured ? observer_.update(rate, Vec<1>{pc.y}, bound) : observer_.predict(rate, bound);
  if (!ok) observer_.reset(Vec<1>{pc.measured ? pc.y : observer_.level()(0)});
  const double delta_hat = observer_.fault_rate()(0);
  delta_bar_ = filter_coeff_ * delta_bar_ + (1.0 - filter_coeff_) * delta_hat;
  allowance_.push(pc.q);
  detector_.update(delta_hat, pc.g_xd, q_arriving, allowance_.allowance_m_s(max_g_));
}

inline TankController::Cycle TankController::dead_reckon_cycle(double q_sent) noexcept {
  Cycle c;
  const double x = std::max(observer_.level()(0), 0.0);
  c.xd_m = history_.push(Vec<1>{x})(0);
  const double f_xd = model_.f(c.xd_m);
  const double g_xd = model_.g(c.xd_m);
  c.prediction_m = predictor_.predict(Vec<1>{x}, Vec<1>{delta_bar_})(0);
  const AffineTerms<1, 1> tz = z_terms(f_xd, g_xd);
  pending_ = Pending{q_sent, tz.f(0), tz.g(0, 0), f_xd, g_xd, 0.0, false};
  return c;
}

inline void TankController::catch_up(std::uint32_t missed) noexcept {
  if (missed > max_catch_up_) {
    reset();
    return;
  }
  // The missed cycles are dead-reckoned with what the pump delivered: the
  // last command while the pump holds it, then 0, once its own timeout has
  // stopped it (it saw no command for pump_hold_cycles_). Taking the command
  // as held for the whole gap would make the flow the pump no longer gave a
  // phantom loss, and the detector report a fault after every long stall.
  const double commanded = pending_.q;
  bool timed_out = false;
  for (std::uint32_t i = 0; i < missed; ++i) {
    // Cycle i + 1 after the last command starts (i + 1) periods after it.
    timed_out = timed_out || static_cast<double>(i + 1U) >= pump_hold_cycles_;
    close_cycle();
    dead_reckon_cycle(timed_out ? 0.0 : commanded);
    advance_blend();
  }
  // When the pump stopped within the gap nobody saw it stop: its moment is
  // known to a cycle and a frame, not exactly, and the detector's statistics
  // restart (as the diagnosis's do after a gap) rather than judge that edge.
  if (timed_out) {
    detector_.reset();
    // Its next update is this step's close_cycle, in grid cycle grid_cycles_ - 1.
    detector_base_cycle_ = grid_cycles_ - 2U;
  }
}

inline AffineTerms<1, 1> TankController::z_terms(double f_xd, double g_xd) const noexcept {
  if (layout_.input_delay_steps == 0U) {
    return AffineTerms<1, 1>{Vec<1>{f_xd}, Eigen::Matrix<double, 1, 1>{g_xd}};
  }
  double z = 0.0;
  if (predictor_.uses_predictions()) {
    z = predictor_.z_prediction()(0);
  } else {
    // Interpolated between samples like x(t - d) itself.
    const std::size_t age = predictor_.level_age();
    const double frac = history_.fraction();
    z = frac == 0.0 ? history_.at(age)(0) : (1.0 - frac) * history_.at(age)(0) + frac * history_.at(age + 1U)(0);
  }
  return AffineTerms<1, 1>{Vec<1>{model_.f(z)}, Eigen::Matrix<double, 1, 1>{model_.g(z)}};
}

inline void TankController::estimator_outputs(ControlOutput& out) const noexcept {
  if (out.status == ControlStatus::non_finite_input) out.level_estimate_m = observer_.level()(0);
  out.fault_rate_m_s = observer_.fault_rate()(0);
  out.fault_detected = detector_.detected();
  if (out.fault_detected) {
    out.fault_onset_s = static_cast<double>(detector_base_cycle_ + 1U + detector_.onset_cycle()) * step_s_;
    out.fault_flow_m3_s = detector_.lost_flow_m3_s();
    out.fault_loe = detector_.loss_of_effectiveness();
  }
}

inline void TankController::advance_blend() noexcept {
  const double rate = params_.mode_blend_s > 0.0 ? step_s_ / params_.mode_blend_s : 1.0;
  auto toward = [rate](double& w, double target) {
    if (w == target) return;
    w = target > w ? std::min(target, w + rate) : std::max(target, w - rate);
  };
  // In active_ftc the paper's term keeps its weight: it only matters again
  // when the active weight fades back out.
  if (params_.mode != ControlMode::active_ftc) toward(ftc_weight_, params_.mode == ControlMode::ftc ? 1.0 : 0.0);
  toward(active_weight_, params_.mode == ControlMode::active_ftc ? 1.0 : 0.0);
}

}  // namespace tank::control
