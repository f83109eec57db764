// The tank's level controller. Three laws, saturated to what the pump can
// deliver:
//   nominal     eq. 37;
//   ftc         eq. 37 plus the paper's additive Lyapunov-redesign term (eqs. 9, 39);
//   active_ftc  the law of laws.hpp (active_ftc_law) on the level predicted
//               one transport delay ahead (predictor.hpp) with the lumped
//               fault estimated by an extended-state observer (observer.hpp)
//               and watched by a fault detector (fault_detector.hpp).
// Observer, predictor and detector run in every mode, on the flow that was
// actually applied, so that a mode change finds them current; the output
// fades from one law to the other over mode_blend_s (bumpless).
//
// Time: one step per cycle of a fixed sampling grid of period step_s. The
// histories are in time, not in samples: a cycle without a usable sample
// (NaN) and cycles that were skipped (overruns, step's elapsed_cycles) still
// enter them, with the observer's dead-reckoned level, so that x(t - d) stays
// d seconds behind.
//
// Applied flow: the law's saturated output is assumed to be what reached the
// pump unless record_applied() says otherwise before the next step (tankd's
// safety layer may force 0 after the law).
//
// step() allocates nothing and never throws; the histories are views over
// storage the caller allocates (storage_capacity()). One cycle's work (step()
// and what it calls) is in controller_cycle.hpp, which this header includes.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>

#include "tank/control/active_ftc.hpp"
#include "tank/control/control_mode.hpp"
#include "tank/control/delay_line.hpp"
#include "tank/control/fault_detector.hpp"
#include "tank/control/laws.hpp"
#include "tank/control/observer.hpp"
#include "tank/control/predictor.hpp"
#include "tank/control/ring.hpp"
#include "tank/control/tank_model.hpp"

namespace tank::control {

struct ControllerParams {
  ControlMode mode{ControlMode::active_ftc};
  double setpoint_m{0.4};        // x_ref
  double gain_k{0.2};            // K of eq. 35 [1/s] (nominal and ftc)
  double gamma_gain{1.0};        // k_gamma of gamma(V) = k_gamma e^2 (eq. 39) [m^2/s]
  double pump_max_m3_s{2.0e-4};  // q_max: the pump cannot deliver more, nor pump backwards
  // A mode change fades the output from the old law to the new one linearly
  // over this time, so that a switch with a large error does not step the
  // pump command (bumpless).
  double mode_blend_s{1.0};
  // tau_hat: the controller's belief about the pipe's dead time between pump
  // command and inflow (the plant's own is sim.input_delay_s). It sizes the
  // histories, so it is fixed at construction: set_params cannot change it.
  double input_delay_s{0.0};
  ActiveFtcParams active{};      // active_ftc only
};

struct ControlOutput {
  double x_m{0.0};      // measurement used
  double xd_m{0.0};     // x(t - d) from the controller's own history
  double xref_m{0.0};   // setpoint
  double u_nom{0.0};    // eq. 37 [m^3/s]
  double u_add{0.0};    // eq. 9 [m^3/s], 0 in nominal mode
  double u_active{0.0};  // active FTC law before blending and saturation [m^3/s]
  double u{0.0};        // saturated command [m^3/s]
  double v{0.0};        // V = e^2/2 [m^2]
  double vdot{0.0};     // dV/dt predicted by the model with the saturated u [m^2/s]
  // Estimators (every mode).
  double level_estimate_m{0.0};  // xhat_k, the observer's level before this sample
  double innovation_m{0.0};      // eps_k = x_k - xhat_k (0 without a sample)
  double fault_rate_m_s{0.0};    // deltahat_k, the lumped fault as a level rate
  double prediction_m{0.0};      // P_k, the level one tau_hat ahead
  // Fault detection (every mode).
  bool fault_detected{false};
  // Onset of the detected fault in controller time (grid cycles since
  // construction times step_s); NaN while none is detected.
  double fault_onset_s{std::numeric_limits<double>::quiet_NaN()};
  // While a fault is detected (else 0): the residual as a lost flow
  // (positive: flow that does not arrive) and as an apparent loss of
  // effectiveness of the arriving flow (1 - alpha).
  double fault_flow_m3_s{0.0};
  double fault_loe{0.0};
  ControlStatus status{ControlStatus::ok};

  bool saturated() const noexcept {
    return status == ControlStatus::saturated_low || status == ControlStatus::saturated_high;
  }
};

class TankController {
 public:
  using History = DelayLine<1>;
  using Observer = ExtendedStateObserver<1>;
  using Predictor = DeadTimePredictor<1>;

  // Longest tau_hat accepted [s] (it sizes the histories).
  static constexpr double kMaxInputDelay_s = 600.0;

  // Slots of Vec<1> the caller must provide: the level history (d), the
  // applied-flow history, the predictor's rings and the detector's
  // delay-mismatch allowance (tau_hat).
  static std::size_t storage_capacity(const ControllerParams& p, double delay_s, double step_s) {
    return make_layout(p, delay_s, step_s).total;
  }

  // Throws std::invalid_argument naming the offending parameter.
  // `pump_timeout_s`: how long the pump holds its last command when commands
  // stop (its own fail-safe, docs/protocols.md); what a catch-up over skipped
  // cycles assumes it delivered. Infinite: it holds until the next command.
  TankController(const TankModel& model, const ControllerParams& params, std::span<Vec<1>> storage, double delay_s,
                 double step_s, double pump_timeout_s = std::numeric_limits<double>::infinity())
      : layout_(checked_layout(params, delay_s, step_s, storage.size())),
        model_(model),
        params_(params),
        history_(storage.first(layout_.history), delay_s, step_s),
        flow_(storage.subspan(layout_.history, layout_.flow), layout_.input_delay_steps),
        predictor_(storage.subspan(layout_.history + layout_.flow, layout_.predictor), layout_.input_delay_steps,
                   history_.whole_steps(), step_s),
        allowance_(storage.subspan(layout_.history + layout_.flow + layout_.predictor, layout_.allowance),
                   layout_.input_delay_steps),
        step_s_(step_s),
        ftc_weight_(params.mode == ControlMode::ftc ? 1.0 : 0.0),
        active_weight_(params.mode == ControlMode::active_ftc ? 1.0 : 0.0) {
    validate_on_grid(params, step_s);
    const Resolved r = resolve(params, step_s);
    observer_ = Observer(r.tuning.observer_bandwidth_rad_s, step_s);
    detector_ = FaultDetector(r.detector, step_s);
    apply(r);
    max_catch_up_ = history_.whole_steps() + layout_.input_delay_steps + 2U;
    if (!(pump_timeout_s > 0.0)) {
      throw std::invalid_argument("controller: pump_timeout_s must be > 0, got " + std::to_string(pump_timeout_s));
    }
    pump_hold_cycles_ = pump_timeout_s / step_s;
    // The phantom a delay error makes is g(xd) times a flow difference, with
    // g at the time the flows arrived: bound it by the largest |g| the model
    // has over the levels the tank can hold.
    for (int i = 0; i <= 100; ++i) max_g_ = std::max(max_g_, std::fabs(model_.g(0.01 * i)));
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
    require(input_delay_ok(p.input_delay_s), "input_delay_s must be >= 0 and <= 600", p.input_delay_s);
    const ActiveFtcParams& a = p.active;
    auto optional = [&](const std::optional<double>& v, bool (*ok)(double), const char* what) {
      if (v) require(ok(*v), what, *v);
    };
    optional(a.gain_k, positive, "active.gain_k must be > 0");
    optional(a.observer_bandwidth_rad_s, positive, "active.observer_bandwidth_rad_s must be > 0");
    optional(a.filter_s, non_negative, "active.filter_s must be >= 0");
    optional(a.detect_threshold_m_s, positive, "active.detect_threshold_m_s must be > 0");
    optional(a.detect_hold_s, non_negative, "active.detect_hold_s must be >= 0");
    require(positive(a.sensor_noise_m), "active.sensor_noise_m must be > 0", a.sensor_noise_m);
  }

  // The same checks as validate(), without exceptions (for the RT path).
  static bool params_ok(const ControllerParams& p) noexcept {
    const ActiveFtcParams& a = p.active;
    auto optional = [](const std::optional<double>& v, bool (*ok)(double)) { return !v || ok(*v); };
    return std::isfinite(p.gain_k) && p.gain_k > 0.0 && std::isfinite(p.gamma_gain) && p.gamma_gain >= 0.0 &&
           std::isfinite(p.pump_max_m3_s) && p.pump_max_m3_s > 0.0 && std::isfinite(p.setpoint_m) &&
           std::isfinite(p.mode_blend_s) && p.mode_blend_s >= 0.0 && input_delay_ok(p.input_delay_s) &&
           optional(a.gain_k, positive) && optional(a.observer_bandwidth_rad_s, positive) &&
           optional(a.filter_s, non_negative) && optional(a.detect_threshold_m_s, positive) &&
           optional(a.detect_hold_s, non_negative) && positive(a.sensor_noise_m);
  }

  // What the parameters must meet on a grid of step_s beyond validate(): the
  // observer's w h < 1 (observer.hpp) for the tuned w (the rule from tau_hat
  // or control.active.observer_bandwidth_rad_s), and a detector whose derived
  // design, with the overrides, is valid (fault_detector.hpp). The one check
  // the constructor, set_params, try_set_params and the config reader make.
  struct GridCheck {
    double observer_bandwidth_rad_s{0.0};  // the tuned w
    bool observer_ok{false};
    FaultDetectorParams detector{};        // the resolved detector
    bool detector_ok{false};
    bool ok() const noexcept { return observer_ok && detector_ok; }
  };
  static GridCheck grid_check(const ControllerParams& p, double step_s) noexcept {
    GridCheck g;
    g.observer_bandwidth_rad_s = active_tuning(p).observer_bandwidth_rad_s;
    g.observer_ok = std::isfinite(step_s) && step_s > 0.0 && Observer::bandwidth_ok(g.observer_bandwidth_rad_s, step_s);
    if (g.observer_ok) {
      g.detector = resolve(p, step_s).detector;
      g.detector_ok = detector_params_ok(g.detector);
    }
    return g;
  }
  // validate() and grid_check() as one throwing check: std::invalid_argument
  // naming the parameter and its value.
  static void validate_on_grid(const ControllerParams& p, double step_s) {
    validate(p);
    const GridCheck g = grid_check(p, step_s);
    if (!g.observer_ok) Observer::validate(g.observer_bandwidth_rad_s, step_s);  // throws, naming w and 1/h
    if (!g.detector_ok) {
      throw std::invalid_argument("controller: active.detect_* gives an invalid detector, threshold " +
                                  std::to_string(g.detector.threshold_m_s) + " m/s, hold " +
                                  std::to_string(g.detector.hold_s) + " s, warm-up " +
                                  std::to_string(g.detector.warmup_s) + " s");
    }
  }
  // Whether a controller running `running` on a grid of step_s takes `next`
  // (try_set_params' verdict, without a controller): what the I/O thread
  // checks before it answers a reload is what the loop then checks.
  static bool accepts_change(const ControllerParams& running, const ControllerParams& next, double step_s) noexcept {
    return params_ok(next) && next.input_delay_s == running.input_delay_s && grid_check(next, step_s).ok();
  }

  // The active law's gains for these parameters (rule and overrides).
  static ActiveFtcTuning active_tuning(const ControllerParams& p) noexcept {
    return tune_active_ftc(p.input_delay_s, p.active);
  }
  // The detector's design for these parameters at this grid (before overrides).
  static FaultDetectorDesign detector_design(const ControllerParams& p, double step_s) noexcept {
    const ActiveFtcTuning t = active_tuning(p);
    return design_fault_detector(p.active.sensor_noise_m, t.observer_bandwidth_rad_s, step_s,
                                 residual_filter_s(t.observer_bandwidth_rad_s));
  }

  const ControllerParams& params() const noexcept { return params_; }
  const ActiveFtcTuning& tuning() const noexcept { return tuning_; }
  const FaultDetectorParams& detector_params() const noexcept { return detector_.params(); }
  // The detector's state (residual, baseline, allowance), for tests and telemetry.
  const FaultDetector& detector() const noexcept { return detector_; }
  std::size_t input_delay_steps() const noexcept { return layout_.input_delay_steps; }
  std::size_t delay_steps() const noexcept { return history_.whole_steps(); }
  // Grid cycles accounted for since construction (the elapsed_cycles of every step).
  std::uint64_t grid_cycles() const noexcept { return grid_cycles_; }

  // Takes effect from the next step, faded over mode_blend_s. Observer,
  // predictor and detector run in every mode: a mode change finds them current.
  void set_mode(ControlMode mode) noexcept { params_.mode = mode; }
  // 0 = nominal, 1 = full FTC term; in between while a mode change fades
  // (frozen while in active_ftc, whose own weight is active_weight()).
  double ftc_weight() const noexcept { return ftc_weight_; }
  // 0 = the paper's laws, 1 = active FTC; in between while a mode change fades.
  double active_weight() const noexcept { return active_weight_; }
  void set_setpoint(double setpoint_m) noexcept { params_.setpoint_m = setpoint_m; }
  // Replaces gains and limits; throws (and changes nothing) when invalid.
  // input_delay_s must stay what it was at construction.
  void set_params(const ControllerParams& p) {
    validate_on_grid(p, step_s_);
    if (p.input_delay_s != params_.input_delay_s) {
      throw std::invalid_argument("controller: input_delay_s cannot change after construction (it sizes the "
                                  "histories), got " + std::to_string(p.input_delay_s) + " instead of " +
                                  std::to_string(params_.input_delay_s));
    }
    params_ = p;
    apply(resolve(p, step_s_));
  }
  // As set_params, for the RT path: false (and nothing changes) when invalid
  // (accepts_change, the check the I/O thread makes first).
  bool try_set_params(const ControllerParams& p) noexcept {
    if (!accepts_change(params_, p, step_s_)) return false;
    params_ = p;
    apply(resolve(p, step_s_));
    return true;
  }

  // Forget everything measured and estimated: the next sample becomes phi
  // again (the mode and its blend are kept).
  void reset() noexcept {
    history_.reset();
    primed_ = false;
  }

  // One cycle of the grid. `elapsed_cycles`: grid periods since the previous
  // call (1 normally; 1 + n after n skipped cycles, e.g. overruns; 0 counts
  // as 1). Each skipped cycle enters the histories with the observer's
  // dead-reckoned level and the flow that was applied before it (the pump
  // holds its last command); a gap longer than every history restarts the
  // controller as reset() does. `fresh`: the sample is new this cycle; a
  // held one (no new sample from the driver) still feeds the laws but not the
  // observer, which coasts on its model through it: learning from a held
  // sample would read the level's standstill as a fault.
  ControlOutput step(double level_m, std::uint32_t elapsed_cycles = 1, bool fresh = true) noexcept;

  // The flow that actually reached the pump for the latest step's command
  // (e.g. 0 when a safety layer overrode the law). Clamped to [0, q_max]
  // (NaN counts as 0); the observer and the predictor use it from the next
  // step on. Without a call, the law's own saturated output is what was sent.
  void record_applied(double flow_m3_s) noexcept {
    pending_.q = std::isfinite(flow_m3_s) ? std::clamp(flow_m3_s, 0.0, params_.pump_max_m3_s) : 0.0;
  }

 private:
  struct Layout {
    std::size_t history{0};
    std::size_t flow{0};
    std::size_t predictor{0};
    std::size_t allowance{0};
    std::size_t total{0};
    std::size_t input_delay_steps{0};
  };

  // What the previous cycle left for this one to finish: the flow it sent
  // (final once the next step starts) and the model terms it was computed with.
  struct Pending {
    double q{0.0};
    double f_z{0.0};
    double g_z{0.0};
    double f_xd{0.0};
    double g_xd{0.0};
    double y{0.0};
    bool measured{false};
  };

  struct Resolved {
    ActiveFtcTuning tuning{};
    FaultDetectorParams detector{};
  };

  struct Cycle {
    double xd_m{0.0};
    double prediction_m{0.0};
  };

  static bool positive(double v) { return std::isfinite(v) && v > 0.0; }
  static bool non_negative(double v) { return std::isfinite(v) && v >= 0.0; }
  static bool input_delay_ok(double v) noexcept { return std::isfinite(v) && v >= 0.0 && v <= kMaxInputDelay_s; }

  // The residual filter of the detector: the observer's own time scale.
  static double residual_filter_s(double observer_bandwidth_rad_s) noexcept { return 1.0 / observer_bandwidth_rad_s; }

  static Layout make_layout(const ControllerParams& p, double delay_s, double step_s) {
    validate(p);
    Layout l;
    l.history = History::required_capacity(delay_s, step_s);
    l.input_delay_steps = static_cast<std::size_t>(std::llround(p.input_delay_s / step_s));
    const std::size_t n_d = l.history - 2U;  // floor(d / h), as the DelayLine counts it
    l.flow = Ring<1>::required_capacity(l.input_delay_steps);
    l.predictor = Predictor::required_capacity(l.input_delay_steps, n_d);
    l.allowance = DelayMismatchAllowance::required_capacity(l.input_delay_steps);
    l.total = l.history + l.flow + l.predictor + l.allowance;
    return l;
  }

  static Layout checked_layout(const ControllerParams& p, double delay_s, double step_s, std::size_t slots) {
    const Layout l = make_layout(p, delay_s, step_s);
    if (slots < l.total) {
      throw std::invalid_argument("controller: storage has " + std::to_string(slots) + " slots, needs " +
                                  std::to_string(l.total));
    }
    return l;
  }

  static Resolved resolve(const ControllerParams& p, double step_s) noexcept {
    Resolved r;
    r.tuning = active_tuning(p);
    r.detector = detector_design(p, step_s).params;
    if (p.active.detect_threshold_m_s) r.detector.threshold_m_s = *p.active.detect_threshold_m_s;
    if (p.active.detect_hold_s) r.detector.hold_s = *p.active.detect_hold_s;
    return r;
  }

  void apply(const Resolved& r) noexcept {
    tuning_ = r.tuning;
    observer_.set_bandwidth(r.tuning.observer_bandwidth_rad_s, step_s_);
    detector_.set_params(r.detector, step_s_);
    allowance_.set_filters(r.tuning.observer_bandwidth_rad_s, step_s_, r.detector.filter_s);
    filter_coeff_ = r.tuning.filter_s > 0.0 ? std::exp(-step_s_ / r.tuning.filter_s) : 0.0;
  }

  // The first sample: the initial function phi is that level on [-d, 0]
  // with the pump off before it.
  void prime(double level_m) noexcept;

  // Finishes the previous cycle now that its flow is final: the flow and the
  // predictor term enter their histories, the observer and the detector
  // advance to this cycle.
  void close_cycle() noexcept;

  // A cycle without a sample: the observer's level stands in for it.
  Cycle dead_reckon_cycle(double q_sent) noexcept;

  void catch_up(std::uint32_t missed) noexcept;

  // f and g at z_k = x(t_k + tau_hat - d): the state delay's argument of the
  // level one tau_hat ahead (predictor.hpp). Call after predictor_.predict.
  AffineTerms<1, 1> z_terms(double f_xd, double g_xd) const noexcept;

  void estimator_outputs(ControlOutput& out) const noexcept;

  void advance_blend() noexcept;

  Layout layout_;
  TankModel model_;
  ControllerParams params_;
  History history_;
  Ring<1> flow_;  // applied flow q_k; at(n_tau) is the flow arriving now
  Predictor predictor_;
  DelayMismatchAllowance allowance_;  // what a tau_hat off by +-20 % can fake in the detector's residual
  Observer observer_{};
  FaultDetector detector_{};
  ActiveFtcTuning tuning_{};
  double step_s_;
  double ftc_weight_;
  double active_weight_;
  double filter_coeff_{0.0};  // exp(-h / T_f) of deltabar
  double max_g_{0.0};         // max |g(x)| for 0 <= x <= 1 m
  double delta_bar_{0.0};     // deltahat through the first-order filter T_f
  Pending pending_{};
  bool primed_{false};
  std::uint64_t grid_cycles_{0};
  std::uint64_t detector_base_cycle_{0};  // the grid cycle before the detector's cycle 0 (its last restart)
  std::size_t max_catch_up_{0};
  // The pump's timeout in grid cycles (catch_up: the flow it held, then 0).
  double pump_hold_cycles_{std::numeric_limits<double>::infinity()};
};

}  // namespace tank::control

#include "tank/control/controller_cycle.hpp"
