#include "tank/hil/sim_driver.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>


namespace tank::hil {

using drivers::DriverError;
using drivers::DriverStatus;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Tolerance when turning elapsed time into whole steps: 10 ms / 1 ms must be
// 10 steps, not 9.999... -> 9.
constexpr double kStepEpsilon = 1.0e-6;

// "p1; p2", without a leading "<file>: " the message already starts with
// (the file is named once, in front).
std::string describe_problems(const config::ConfigError& e, const std::string& file) {
  const std::string prefix = file + ": ";
  std::string s;
  for (const std::string& p : e.problems()) {
    if (!s.empty()) s += "; ";
    s += p.starts_with(prefix) ? p.substr(prefix.size()) : p;
  }
  return s.empty() ? std::string(e.what()) : s;
}

// The scenario named by sim.scenario. Its overrides cannot be honoured: the
// daemon's config (and so the controller's parameters) is fixed before the
// driver exists, and applying part of it to the plant only would make plant
// and controller disagree silently. A scenario with overrides is an error.
config::Scenario load_scenario(const std::filesystem::path& path) {
  const std::string file = path.string();
  try {
    // The base "{}" only gives the overrides something to apply to: the
    // scenario's own keys are validated exactly as tank-sim does.
    config::Run run = config::parse_run("{}", "sim driver", config::read_text_file(path), file);
    if (run.scenario.has_overrides) {
      throw DriverError("sim.scenario " + file +
                        ": overrides are not applied by the sim driver (the daemon's config is fixed); "
                        "set those keys in the config file instead");
    }
    if (run.scenario.name.empty()) run.scenario.name = path.stem().string();
    return std::move(run.scenario);
  } catch (const config::ConfigError& e) {
    throw DriverError("sim.scenario " + file + ": " + describe_problems(e, file));
  }
}

}  // namespace

SimDriverParams sim_driver_params_from(const config::Config& c) {
  SimDriverParams p;
  p.plant = plant_params_from(c);
  p.sensor = sensor_params_from(c);
  p.pump = pump_params_from(c);
  if (!c.sim.scenario.empty()) p.scenario_path = config::resolve_path(c, c.sim.scenario);
  p.pump_timeout_s = c.plant.pump_timeout_ms * 1e-3;
  return p;
}

SimDriver::SimDriver(SimDriverParams params) : params_(std::move(params)) {}

void SimDriver::configure() {
  if (active_) throw DriverError("sim driver: configure() while active; deactivate() first");

  config::Scenario scenario;
  if (params_.scenario) {
    scenario = *params_.scenario;
  } else if (!params_.scenario_path.empty()) {
    scenario = load_scenario(params_.scenario_path);
  }
  FaultSchedule schedule;
  try {
    schedule = FaultSchedule(scenario.faults);
  } catch (const std::invalid_argument& e) {
    throw DriverError("sim driver: scenario " + scenario.name + ": " + e.what());
  }

  // From here on the old plant is gone: a failure leaves the driver unconfigured.
  plant_.reset();
  try {
    plant_.emplace(params_.plant);
  } catch (const std::invalid_argument& e) {
    throw DriverError(std::string("sim driver: ") + e.what());
  }

  scenario_faults_ = schedule;
  injected_.clear();
  step_s_ = plant_->params().step_s;
  max_steps_per_read_ =
      std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::floor(kMaxCatchUpS / step_s_ + kStepEpsilon)));
  sensor_.emplace(params_.sensor);
  pump_.emplace(params_.pump);
  pump_status_ = drivers::PumpStatusSample{};
  pump_status_new_ = false;

  t0_ns_ = 0;
  base_steps_ = 0;
  steps_ = 0;
  dropped_steps_ = 0;
  total_dropped_steps_ = 0;
  lag_events_ = 0;
  commanded_flow_m3_s_ = 0.0;
  pump_flow_m3_s_ = 0.0;
  {
    const double hold = params_.pump_timeout_s / step_s_;
    pump_hold_steps_ = hold >= 1.0e18 ? std::numeric_limits<std::uint64_t>::max() / 2U
                                      : std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(hold - kStepEpsilon)));
  }
  sequence_ = 0;
  counters_ = drivers::DriverCounters{};
}

void SimDriver::activate(std::int64_t now_ns) {
  if (!plant_) throw DriverError("sim driver: activate() before configure()");
  if (active_) return;
  // Plant time continues where it stopped (0 the first time).
  t0_ns_ = now_ns;
  base_steps_ = steps_;
  dropped_steps_ = 0;
  pump_hold_until_ = pump_hold_steps_;
  active_ = true;
}

void SimDriver::deactivate(std::int64_t now_ns) noexcept {
  if (!active_) return;
  drivers::PumpCommand off;
  off.flow_m3_s = 0.0;
  off.enable = false;
  off.safe_state = true;
  (void)write(now_ns, off);
  active_ = false;
}

void SimDriver::advance_to(std::int64_t now_ns) noexcept {
  if (now_ns <= t0_ns_) return;
  const double elapsed_s = static_cast<double>(now_ns - t0_ns_) * 1.0e-9;
  const auto wall_steps = static_cast<std::uint64_t>(std::floor(elapsed_s / step_s_ + kStepEpsilon));
  const std::uint64_t done = steps_ - base_steps_ + dropped_steps_;
  if (wall_steps <= done) return;
  std::uint64_t n = wall_steps - done;
  if (n > max_steps_per_read_) {
    const std::uint64_t skipped = n - max_steps_per_read_;
    dropped_steps_ += skipped;
    total_dropped_steps_ += skipped;
    ++lag_events_;
    n = max_steps_per_read_;
  }
  Plant& plant = *plant_;
  const std::uint64_t first = wall_steps - n;  // the wall step of the first one done here
  for (std::uint64_t i = 0; i < n; ++i) {
    // No command for pump_timeout_s: the pump's own fail-safe stops it.
    if (first + i >= pump_hold_until_) pump_flow_m3_s_ = 0.0;
    // Faults at the start of the step, as in the offline simulator.
    plant.step(pump_flow_m3_s_, faults_at(static_cast<double>(steps_) * step_s_));
    ++steps_;
  }
}

DriverStatus SimDriver::read(std::int64_t now_ns, drivers::LevelSample& out) noexcept {
  if (!active_) return DriverStatus::unavailable;
  advance_to(now_ns);
  const FaultState faults = faults_at(plant_time_s());
  if (pump_->reports()) {
    // The pump is measured with the level, at the same plant time: told the
    // last write's flow, under the faults of now.
    const PumpReport p = pump_->report(pump_flow_m3_s_, faults);
    pump_status_.delivered_flow_m3_s = p.reported_m3_s;
    pump_status_.fault_bits = p.fault_bits;
    pump_status_.stamp_ns = now_ns;
    ++pump_status_.sequence;
    pump_status_new_ = true;
  }
  const SensorReading r = sensor_->sample(plant_->level_m(), faults);
  if (!r.present) return DriverStatus::no_new_sample;
  out.level_m = r.value_m();
  out.stamp_ns = now_ns;
  out.valid = r.valid;
  out.sequence = ++sequence_;
  ++counters_.samples;
  return DriverStatus::ok;
}

DriverStatus SimDriver::write(std::int64_t /*now_ns*/, const drivers::PumpCommand& cmd) noexcept {
  if (!active_) return DriverStatus::unavailable;
  commanded_flow_m3_s_ = cmd.flow_m3_s;
  const bool on = cmd.enable && !cmd.safe_state && std::isfinite(cmd.flow_m3_s);
  pump_flow_m3_s_ = on ? std::clamp(cmd.flow_m3_s, 0.0, plant_->params().pump_max_m3_s) : 0.0;
  pump_hold_until_ = steps_ - base_steps_ + dropped_steps_ + pump_hold_steps_;
  ++counters_.commands;
  return DriverStatus::ok;
}

DriverStatus SimDriver::read_pump_status(std::int64_t /*now_ns*/, drivers::PumpStatusSample& out) noexcept {
  if (!active_) return DriverStatus::unavailable;
  if (!pump_status_new_) return DriverStatus::no_new_sample;
  out = pump_status_;
  pump_status_new_ = false;
  return DriverStatus::ok;
}

bool SimDriver::inject_fault(std::int64_t /*now_ns*/, const config::FaultSpec& fault) noexcept {
  // NaN fails both comparisons; end_s may be +inf (until cleared).
  if (!(fault.start_s >= 0.0) || !(fault.end_s > fault.start_s)) return false;
  config::FaultSpec f = fault;
  const double t_s = plant_time_s();
  f.start_s += t_s;
  f.end_s += t_s;
  return injected_.add(f);
}

drivers::FaultMask SimDriver::active_faults() const noexcept { return faults_at(plant_time_s()).active; }

double SimDriver::true_level_m() const noexcept { return plant_ ? plant_->level_m() : kNaN; }

double SimDriver::inflow_m3_s() const noexcept { return plant_ ? plant_->delivered_flow_m3_s() : 0.0; }

double SimDriver::plant_time_s() const noexcept { return static_cast<double>(steps_) * step_s_; }

double SimDriver::plant_lag_s() const noexcept { return static_cast<double>(total_dropped_steps_) * step_s_; }

}  // namespace tank::hil
