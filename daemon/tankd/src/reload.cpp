#include "reload.hpp"

#include <utility>

#include <spdlog/spdlog.h>

#include "tank/config/keys.hpp"
#include "tank/config/supervision.hpp"
#include "tank/daemon/journal.hpp"
#include "tank/daemon/rt_loop.hpp"

namespace tank::daemon {

namespace {

namespace lvl = spdlog::level;

// What a reload may change without a restart (the key table's `reloadable`),
// and what it may not: every other changed key is named.
void warn_unreloadable(const std::vector<config::KeyChange>& changes) {
  for (const config::KeyChange& c : changes) {
    if (c.reloadable) continue;
    journal::Fields f;
    f.event = journal::kReload;
    f.extra = {{"KEY", c.key}};
    journal::log_event(lvl::warn, f, fmt::format("reload: {} changed; it takes effect only after a restart", c.key));
  }
}

}  // namespace

Reloader::Reloader(std::filesystem::path config_path, config::Config& running,
                   std::function<bool(const RtCommand&)> push)
    : config_path_(std::move(config_path)), running_(running), push_(std::move(push)) {}

ReloadResult Reloader::reload(const std::string& origin) {
  ReloadResult r;
  r.config_path = config_path_.string();
  journal::Fields f;
  f.event = journal::kReload;
  journal::log_event(lvl::info, f, fmt::format("{}: reloading {}", origin, r.config_path));
  config::Config next;
  try {
    next = config::load_config(config_path_);
  } catch (const config::ConfigError& e) {
    r.problems = e.problems();
    if (r.problems.empty()) r.problems.push_back(e.what());
  }
  // What runs after the reload: the running restart-only keys with the file's
  // reloadable ones. The file is valid on its own; this mix must be too (e.g.
  // a new safety.sensor_timeout_ms against the running loop.period_ms).
  config::Config applied = running_;
  if (r.ok()) {
    applied = config::with_reloadable(running_, next);
    for (const std::string& p : config::rule_problems(applied)) {
      r.problems.push_back(p + " (with the running values of the keys that need a restart)");
    }
  }
  // The loop's own verdict (TankController::try_set_params), made here with
  // the same function on the same values: the loop applies what we accept.
  if (r.ok() && !control::TankController::accepts_change(running_.control, applied.control,
                                                         running_.loop.period_ms * 1e-3)) {
    r.problems.push_back("the controller refuses the new control.* parameters on the running loop's grid");
  }
  if (r.ok()) {
    RtCommand cmd;
    cmd.type = RtCommand::Type::set_params;
    cmd.law = applied.control;
    cmd.safety = config::safety_params_from(applied);
    // The loop keeps its rig's pump_status mode (the driver's) over this one.
    cmd.diagnosis = config::diagnosis_params_from(applied, applied.loop.period_ms * 1e-3, control::PumpStatusMode::optional);
    if (!push_(cmd)) r.problems.push_back("the RT command queue is full; try again");
  }
  if (!r.ok()) {
    f.result = "rejected";
    for (const auto& p : r.problems) journal::log_event(lvl::err, f, fmt::format("reload rejected: {}", p));
    journal::log_event(lvl::err, f, "reload rejected: keeping the running configuration");
    return r;
  }
  r.changes = config::changed_keys(running_, next);
  warn_unreloadable(r.changes);
  // The daemon's view stays the running configuration: the reloadable keys
  // the loop now runs, the restart-only ones as started.
  running_ = applied;
  f.result = "applied";
  journal::log_event(lvl::info, f,
                     fmt::format("reload applied: setpoint {} m, mode {}, K {}, k_gamma {}, high-high {} m",
                                 applied.control.setpoint_m, control::to_string(applied.control.mode),
                                 applied.control.gain_k, applied.control.gamma_gain,
                                 applied.safety.level_high_high_m));
  return r;
}

}  // namespace tank::daemon
