// Reloading the configuration file (SIGHUP or {"cmd":"reload"}): re-read and
// validate it, hand the reloadable keys (the key table's `reloadable`: the
// law's parameters, safety.*, the setpoint limits) to the RT loop for its next
// cycle, name every other changed key as needing a restart, and log it all.
//
// All or nothing: the reload is refused (nothing changes) unless the file is
// valid, the running restart-only keys with the file's reloadable ones pass
// every config rule, and the controller accepts the change
// (TankController::accepts_change, the very check the loop's try_set_params
// makes on the same values). So the answer is given before the loop applies
// the change, and what it reports as changed now is what the loop runs from
// its next cycle; a refused reload leaves the running configuration as it
// was, so it never blocks the next one.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "tank/config/config.hpp"
#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/rt_types.hpp"

namespace tank::daemon {

class Reloader {
 public:
  // `running` is the daemon's configuration; an applied reload updates its
  // reloadable keys (its restart-only ones stay as the daemon started). `push` queues a command for the RT loop (false: full).
  Reloader(std::filesystem::path config_path, config::Config& running, std::function<bool(const RtCommand&)> push);

  // `origin` says who asked, for the log. A rejected file changes nothing.
  ReloadResult reload(const std::string& origin);

 private:
  std::filesystem::path config_path_;
  config::Config& running_;
  std::function<bool(const RtCommand&)> push_;
};

}  // namespace tank::daemon
