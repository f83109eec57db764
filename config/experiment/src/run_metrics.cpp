#include "tank/experiment/run_metrics.hpp"

#include <algorithm>

namespace tank::experiment {

namespace {
constexpr double kSettlingBand = 0.02;  // the 2 % band of a step's size
}  // namespace

FaultBits effective_faults(std::span<const config::FaultSpec> faults, double t_s, config::FaultMask active) noexcept {
  FaultBits bits = 0;
  for (std::size_t i = 0; i < faults.size() && i < config::kMaxFaults; ++i) {
    if (faults[i].active_at(t_s) && (active & config::fault_bit(faults[i].type)) != 0) bits |= FaultBits{1} << i;
  }
  return bits;
}

RunMetrics::RunMetrics(const config::Scenario& scenario, const config::Experiment& experiment,
                       double initial_setpoint_m, double period_s)
    : period_s_(period_s) {
  const double end_s = scenario.duration_s;
  const auto entries = experiment.setpoints();
  std::size_t n = 0;
  if (entries.empty() || entries.front().at_s > 0.0) {
    sp_[n].m.from_s = 0.0;
    sp_[n].m.target_m = initial_setpoint_m;
    ++n;
  }
  for (const auto& e : entries) {
    sp_[n].m.from_s = e.at_s;
    sp_[n].m.target_m = e.m;
    ++n;
  }
  for (std::size_t i = 0; i < n; ++i) {
    sp_[i].m.to_s = i + 1 < n ? sp_[i + 1].m.from_s : end_s;
    // A step starts from the previous window's target; the first from the
    // first usable reading (set in add()).
    if (i > 0) sp_[i].m.start_m = sp_[i - 1].m.target_m;
  }
  r_.setpoint_window_count = n;
  r_.fault_count = std::min(scenario.faults.size(), config::kMaxFaults);
  for (std::size_t i = 0; i < r_.fault_count; ++i) {
    fw_[i].m.from_s = scenario.faults[i].start_s;
    fw_[i].m.to_s = std::min(scenario.faults[i].end_s, end_s);
  }
  whole_.m.from_s = 0.0;
  whole_.m.to_s = end_s;
}

void RunMetrics::accumulate(Accumulating& a, const RunSample& s, double dt_s, bool setpoint_window) noexcept {
  WindowMetrics& m = a.m;
  ++m.samples;
  if (s.saturated) m.saturated_s += dt_s;
  if (!std::isfinite(s.level_m)) {
    ++m.missing_samples;
    return;
  }
  const double e = s.setpoint_m - s.level_m;
  m.max_abs_error_m = std::max(m.max_abs_error_m, std::fabs(e));
  m.iae_m_s += std::fabs(e) * dt_s;
  m.ise_m2_s += e * e * dt_s;
  if (!setpoint_window) return;
  const double step_m = m.target_m - m.start_m;
  const double past_m = step_m >= 0.0 ? s.level_m - m.target_m : m.target_m - s.level_m;
  m.overshoot_m = std::max(m.overshoot_m, past_m);
  // A step that starts inside the target's own 2 % band (a hold, or a first
  // reading a noise step away from the setpoint) is judged on that band: 2 %
  // of its own size would be a band of the sensor's noise.
  const bool hold = std::fabs(step_m) <= kSettlingBand * std::fabs(m.target_m);
  const double band_m = kSettlingBand * (hold ? std::fabs(m.target_m) : std::fabs(step_m));
  if (std::fabs(s.level_m - m.target_m) <= band_m) {
    if (std::isnan(a.inside_since_s)) a.inside_since_s = s.t_s;
  } else {
    a.inside_since_s = std::numeric_limits<double>::quiet_NaN();
  }
}

void RunMetrics::add(const RunSample& s) noexcept {
  const double dt_s = std::isfinite(previous_t_s_) && s.t_s > previous_t_s_ ? s.t_s - previous_t_s_ : period_s_;
  previous_t_s_ = s.t_s;
  ++r_.samples;
  while (window_ + 1 < r_.setpoint_window_count && s.t_s >= sp_[window_ + 1].m.from_s) ++window_;
  if (r_.setpoint_window_count > 0 && s.t_s >= sp_[window_].m.from_s && s.t_s < sp_[window_].m.to_s) {
    Accumulating& w = sp_[window_];
    if (window_ == 0 && std::isnan(w.m.start_m) && std::isfinite(s.level_m)) w.m.start_m = s.level_m;
    if (!std::isnan(w.m.start_m)) accumulate(w, s, dt_s, true);
  }
  for (std::size_t i = 0; i < r_.fault_count; ++i) {
    if (s.t_s >= fw_[i].m.from_s && s.t_s < fw_[i].m.to_s) accumulate(fw_[i], s, dt_s, false);
    if ((s.faults >> i) & 1U) {
      FaultEvidence& ev = r_.evidence[i];
      if (!ev.took_effect()) {
        ev.first_cycle = s.cycle;
        ev.first_t_s = s.t_s;
      }
      ev.last_cycle = s.cycle;
      ev.last_t_s = s.t_s;
      ++ev.cycles;
    }
  }
  if (s.t_s < whole_.m.to_s) accumulate(whole_, s, dt_s, false);
}

WindowMetrics RunMetrics::finish(const Accumulating& a, bool setpoint_window) noexcept {
  WindowMetrics m = a.m;
  if (setpoint_window && !std::isnan(a.inside_since_s)) m.settling_2pct_s = a.inside_since_s - m.from_s;
  return m;
}

RunMetricsResult RunMetrics::result() const noexcept {
  RunMetricsResult r = r_;
  for (std::size_t i = 0; i < r.setpoint_window_count; ++i) r.setpoint_windows[i] = finish(sp_[i], true);
  for (std::size_t i = 0; i < r.fault_count; ++i) r.fault_windows[i] = finish(fw_[i], false);
  r.whole = finish(whole_, false);
  return r;
}

}  // namespace tank::experiment
