// The metrics of one experiment run, per setpoint step and per fault window,
// and the evidence of when each fault took effect: accumulated sample by
// sample from what either runner sees (tank-sim's simulated loop, tankd's
// telemetry), so that the twin and the rig are judged by the same code.
//
// add() does not allocate: the windows are fixed arrays sized by the
// experiment's limits (kMaxSetpointSteps, kMaxFaults).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

#include "tank/config/config.hpp"
#include "tank/config/experiment.hpp"
#include "tank/config/faults.hpp"

namespace tank::experiment {

// Which of the experiment's faults (bit i: faults[i]) took effect in a
// sample: a fault the runner applied in that cycle, on the plant or emulated.
using FaultBits = std::uint32_t;
static_assert(config::kMaxFaults <= 8 * sizeof(FaultBits), "a bit per fault of an experiment");

// The faults of `faults` whose window holds t_s and whose type is active in
// `active` (a FaultMask of types, as the plant or the emulation reports
// them): what "took effect" means for a runner that knows active types only.
FaultBits effective_faults(std::span<const config::FaultSpec> faults, double t_s, config::FaultMask active) noexcept;

// One cycle of a run, as the runner saw it.
struct RunSample {
  std::uint64_t cycle{0};
  double t_s{0.0};      // since the experiment's start
  double level_m{std::numeric_limits<double>::quiet_NaN()};  // the reading; NaN: none usable this cycle
  double setpoint_m{0.0};                                    // the setpoint in effect (a ramp's value)
  bool saturated{false};                                     // the law's command hit a limit
  FaultBits faults{0};                                       // the experiment's faults in effect
};

// Metrics over one window of the run; e = setpoint - level.
struct WindowMetrics {
  double from_s{0.0};
  double to_s{0.0};  // the window is [from_s, to_s)
  double target_m{0.0};  // setpoint windows: the entry's m; fault windows: unused (0)
  double start_m{std::numeric_limits<double>::quiet_NaN()};  // what the step starts from (below)
  double max_abs_error_m{0.0};
  double iae_m_s{0.0};
  double ise_m2_s{0.0};
  // Setpoint windows: the largest excursion past target_m in the step's
  // direction (an upward step: max(level - target, 0)).
  double overshoot_m{0.0};
  // Setpoint windows: from from_s until the level last enters, and then stays
  // in, the band |level - target| <= 2 % of |target - start| (2 % of target
  // for a step that starts within 2 % of the target: a hold); NaN when the
  // window ends outside the band.
  double settling_2pct_s{std::numeric_limits<double>::quiet_NaN()};
  double saturated_s{0.0};
  std::uint64_t samples{0};
  std::uint64_t missing_samples{0};  // samples without a usable reading (left out of the integrals)
};

// When one fault first and last took effect (cycles of the run); never:
// first_cycle stays at kNever.
struct FaultEvidence {
  static constexpr std::uint64_t kNever = std::numeric_limits<std::uint64_t>::max();
  std::uint64_t first_cycle{kNever};
  std::uint64_t last_cycle{kNever};
  double first_t_s{std::numeric_limits<double>::quiet_NaN()};
  double last_t_s{std::numeric_limits<double>::quiet_NaN()};
  std::uint64_t cycles{0};  // cycles in which it took effect
  bool took_effect() const noexcept { return first_cycle != kNever; }
};

struct RunMetricsResult {
  // The setpoint windows partition [0, duration_s): one before the first
  // entry when it starts after 0 (or the whole run without entries), whose
  // target is the config's setpoint, then one per entry.
  std::array<WindowMetrics, config::kMaxSetpointSteps + 1> setpoint_windows{};
  std::size_t setpoint_window_count{0};
  // faults[i]'s window: [start_s, min(end_s, duration_s)).
  std::array<WindowMetrics, config::kMaxFaults> fault_windows{};
  std::array<FaultEvidence, config::kMaxFaults> evidence{};
  std::size_t fault_count{0};
  WindowMetrics whole{};  // the whole run
  std::uint64_t samples{0};

  std::span<const WindowMetrics> setpoints() const noexcept { return {setpoint_windows.data(), setpoint_window_count}; }
  std::span<const WindowMetrics> faults() const noexcept { return {fault_windows.data(), fault_count}; }
};

class RunMetrics {
 public:
  // The windows come from the experiment's schedule and faults; a step's
  // start value is the previous entry's m (the first window's: the first
  // usable reading). period_s is the first sample's weight in the integrals
  // (the others weigh their time since the previous sample).
  RunMetrics(const config::Scenario& scenario, const config::Experiment& experiment, double initial_setpoint_m,
             double period_s);

  void add(const RunSample& s) noexcept;
  RunMetricsResult result() const noexcept;

 private:
  struct Accumulating {
    WindowMetrics m{};
    // Settling: when the run of samples inside the band that the last
    // usable sample belongs to began (NaN: the last one was outside).
    double inside_since_s{std::numeric_limits<double>::quiet_NaN()};
  };
  static void accumulate(Accumulating& a, const RunSample& s, double dt_s, bool setpoint_window) noexcept;
  static WindowMetrics finish(const Accumulating& a, bool setpoint_window) noexcept;

  RunMetricsResult r_{};
  std::array<Accumulating, config::kMaxSetpointSteps + 1> sp_{};
  std::array<Accumulating, config::kMaxFaults> fw_{};
  Accumulating whole_{};
  double period_s_;
  double previous_t_s_{std::numeric_limits<double>::quiet_NaN()};
  std::size_t window_{0};  // the setpoint window of the last sample
};

}  // namespace tank::experiment
