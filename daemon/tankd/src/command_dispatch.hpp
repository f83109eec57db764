// The control socket's requests, as the daemon answers them: each line goes to
// handle_command() with what the daemon knows (its configuration, the driver's
// kind, the status object, the reload), and the command log records who sent
// what and the answer.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "tank/config/config.hpp"
#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/rate_limit.hpp"
#include "tank/ipc/unix_socket.hpp"

namespace tank::daemon {

class CommandDispatcher {
 public:
  struct Hooks {
    std::function<nlohmann::json()> status;                      // the status object
    std::function<ReloadResult(const std::string& origin)> reload;  // reload the config file
    std::function<const ipc::PeerCredentials*()> peer;           // who sent the line being handled
    // experiment_start / experiment_abort, and the experiment running now (CommandContext's).
    std::function<CommandResult(const config::LiveExperiment&, const std::string& origin)> start_experiment;
    std::function<CommandResult()> abort_experiment;
    std::function<std::optional<std::string>()> running_experiment;
  };

  // `config` is the running configuration (a reload changes it in place).
  CommandDispatcher(const config::Config& config, bool sim_driver, Hooks hooks);

  CommandResult handle(std::string_view line);

  // The command log is rate-limited per peer uid (SourceLogLimiter,
  // kCommandLogBurst per kCommandLogWindowNs): poll() logs the summaries of
  // windows that ended with entries suppressed (on the I/O tick), flush()
  // what is held (at the stop).
  void poll_log(std::int64_t now_ns);
  void flush_log(std::int64_t now_ns);

 private:
  void log_suppressed(const SourceLogLimiter::Suppressed& s);

  const config::Config& config_;
  bool sim_driver_;
  Hooks hooks_;
  SourceLogLimiter log_limit_{kCommandLogBurst, kCommandLogWindowNs, kCommandLogSources};
};

}  // namespace tank::daemon
