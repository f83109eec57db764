// The tank's level controller: nominal law (eq. 37) plus, in FTC mode, the
// additive Lyapunov-redesign term (eqs. 9 and 39), saturated to what the pump
// can deliver. One `step` per sample; it allocates nothing and never throws.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>

#include "tank/control/delay_line.hpp"
#include "tank/control/laws.hpp"
#include "tank/control/tank_model.hpp"

namespace tank::control {

enum class ControlMode : std::uint8_t { nominal, ftc };

inline const char* to_string(ControlMode m) noexcept { return m == ControlMode::ftc ? "ftc" : "nominal"; }

struct ControllerParams {
  ControlMode mode{ControlMode::ftc};
  double setpoint_m{0.4};        // x_ref
  double gain_k{0.2};            // K of eq. 35 [1/s]
  double gamma_gain{1.0};        // k_gamma of gamma(V) = k_gamma e^2 (eq. 39) [m^2/s]
  double pump_max_m3_s{2.0e-4};  // q_max: the pump cannot deliver more, nor pump backwards
  // A mode change fades u_add in or out linearly over this time, so that a
  // switch with a large error does not step the pump command (bumpless).
  double mode_blend_s{1.0};
};

enum class ControlStatus : std::uint8_t {
  ok,                 // unsaturated
  saturated_low,      // the law asked for less than 0: clamped to 0
  saturated_high,     // the law asked for more than q_max: clamped to q_max
  non_finite_input,   // the measurement was NaN/inf: u = 0, history untouched
  non_finite_output,  // the law produced NaN/inf (e.g. g = 0): u = 0
};

inline const char* to_string(ControlStatus s) noexcept {
  switch (s) {
    case ControlStatus::ok: return "ok";
    case ControlStatus::saturated_low: return "saturated_low";
    case ControlStatus::saturated_high: return "saturated_high";
    case ControlStatus::non_finite_input: return "non_finite_input";
    case ControlStatus::non_finite_output: return "non_finite_output";
  }
  return "unknown";
}

struct ControlOutput {
  double x_m{0.0};      // measurement used
  double xd_m{0.0};     // x(t - d) from the controller's own history
  double xref_m{0.0};   // setpoint
  double u_nom{0.0};    // eq. 37 [m^3/s]
  double u_add{0.0};    // eq. 9 [m^3/s], 0 in nominal mode
  double u{0.0};        // saturated command [m^3/s]
  double v{0.0};        // V = e^2/2 [m^2]
  double vdot{0.0};     // dV/dt predicted by the model with the saturated u [m^2/s]
  ControlStatus status{ControlStatus::ok};

  bool saturated() const noexcept {
    return status == ControlStatus::saturated_low || status == ControlStatus::saturated_high;
  }
};

class TankController {
 public:
  using History = DelayLine<1>;

  // Slots the caller must provide for the measurement history.
  static std::size_t history_capacity(double delay_s, double step_s) {
    return History::required_capacity(delay_s, step_s);
  }

  // Throws std::invalid_argument naming the offending parameter.
  TankController(const TankModel& model, const ControllerParams& params, std::span<Vec<1>> history_storage,
                 double delay_s, double step_s)
      : model_(model),
        params_(params),
        history_(history_storage, delay_s, step_s),
        step_s_(step_s),
        ftc_weight_(params.mode == ControlMode::ftc ? 1.0 : 0.0) {
    validate(params);
  }

  static void validate(const ControllerParams& p) {
    auto require = [](bool ok, const char* what, double v) {
      if (!ok) {
        throw std::invalid_argument(std::string("controller: ") + what + ", got " + std::to_string(v));
      }
    };
    require(std::isfinite(p.gain_k) && p.gain_k > 0.0, "gain_k must be > 0", p.gain_k);
    require(std::isfinite(p.gamma_gain) && p.gamma_gain >= 0.0, "gamma_gain must be >= 0", p.gamma_gain);
    require(std::isfinite(p.pump_max_m3_s) && p.pump_max_m3_s > 0.0, "pump_max_m3_s must be > 0",
            p.pump_max_m3_s);
    require(std::isfinite(p.setpoint_m), "setpoint_m must be finite", p.setpoint_m);
    require(std::isfinite(p.mode_blend_s) && p.mode_blend_s >= 0.0, "mode_blend_s must be >= 0", p.mode_blend_s);
  }

  // The same checks as validate(), without exceptions (for the RT path).
  static bool params_ok(const ControllerParams& p) noexcept {
    return std::isfinite(p.gain_k) && p.gain_k > 0.0 && std::isfinite(p.gamma_gain) && p.gamma_gain >= 0.0 &&
           std::isfinite(p.pump_max_m3_s) && p.pump_max_m3_s > 0.0 && std::isfinite(p.setpoint_m) &&
           std::isfinite(p.mode_blend_s) && p.mode_blend_s >= 0.0;
  }

  const ControllerParams& params() const noexcept { return params_; }

  // Takes effect from the next step, faded over mode_blend_s. The FTC term
  // is memoryless, so a mode change leaves no state behind (no windup).
  void set_mode(ControlMode mode) noexcept { params_.mode = mode; }
  // 0 = nominal, 1 = full FTC; in between while a mode change fades.
  double ftc_weight() const noexcept { return ftc_weight_; }
  void set_setpoint(double setpoint_m) noexcept { params_.setpoint_m = setpoint_m; }
  // Replaces gains and limits; throws (and changes nothing) when invalid.
  void set_params(const ControllerParams& p) {
    validate(p);
    params_ = p;
  }
  // As set_params, for the RT path: false (and nothing changes) when invalid.
  bool try_set_params(const ControllerParams& p) noexcept {
    if (!params_ok(p)) return false;
    params_ = p;
    return true;
  }

  // Forget the measurement history: the next sample becomes phi again.
  void reset() noexcept { history_.reset(); }

  ControlOutput step(double level_m) noexcept {
    ControlOutput out;
    out.x_m = level_m;
    out.xref_m = params_.setpoint_m;
    if (!std::isfinite(level_m)) {
      // A NaN must not enter the history: it would poison x(t - d) for d seconds.
      out.xd_m = history_.primed() ? history_.delayed()(0) : level_m;
      out.status = ControlStatus::non_finite_input;
      return out;
    }
    const double xd = history_.push(Vec<1>{level_m})(0);
    out.xd_m = xd;

    const AffineTerms<1, 1> terms{Vec<1>{model_.f(xd)}, Eigen::Matrix<double, 1, 1>{model_.g(xd)}};
    const Vec<1> e{params_.setpoint_m - level_m};
    out.u_nom = nominal_law<1, 1>(terms, e, Eigen::Matrix<double, 1, 1>{params_.gain_k})(0);
    advance_blend();
    out.u_add = ftc_weight_ > 0.0 ? ftc_weight_ * additive_ftc_law<1, 1>(terms, e, params_.gamma_gain)(0) : 0.0;
    const double u_raw = out.u_nom + out.u_add;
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
    return out;
  }

 private:
  void advance_blend() noexcept {
    const double target = params_.mode == ControlMode::ftc ? 1.0 : 0.0;
    if (ftc_weight_ == target) return;
    const double rate = params_.mode_blend_s > 0.0 ? step_s_ / params_.mode_blend_s : 1.0;
    ftc_weight_ = target > ftc_weight_ ? std::min(target, ftc_weight_ + rate) : std::max(target, ftc_weight_ - rate);
  }

  TankModel model_;
  ControllerParams params_;
  History history_;
  double step_s_;
  double ftc_weight_;
};

}  // namespace tank::control
