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
  if (r.ok()) {
    r.changes = config::changed_keys(running_, next);
    RtCommand cmd;
    cmd.type = RtCommand::Type::set_params;
    cmd.law = next.control;
    cmd.safety = config::safety_params_from(next);
    if (!push_(cmd)) r.problems.push_back("the RT command queue is full; try again");
  }
  if (!r.ok()) {
    f.result = "rejected";
    for (const auto& p : r.problems) journal::log_event(lvl::err, f, fmt::format("reload rejected: {}", p));
    journal::log_event(lvl::err, f, "reload rejected: keeping the running configuration");
    return r;
  }
  warn_unreloadable(r.changes);
  // Keep what cannot change at run time; take the rest.
  running_.control = next.control;
  running_.safety = next.safety;
  running_.commands.setpoint_min_m = next.commands.setpoint_min_m;
  running_.commands.setpoint_max_m = next.commands.setpoint_max_m;
  f.result = "applied";
  journal::log_event(lvl::info, f,
                     fmt::format("reload applied: setpoint {} m, mode {}, K {}, k_gamma {}, high-high {} m",
                                 next.control.setpoint_m, control::to_string(next.control.mode), next.control.gain_k,
                                 next.control.gamma_gain, next.safety.level_high_high_m));
  return r;
}

}  // namespace tank::daemon
