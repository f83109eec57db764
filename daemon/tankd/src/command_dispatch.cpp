#include "command_dispatch.hpp"

#include <utility>

#include <spdlog/spdlog.h>

#include "tank/daemon/journal.hpp"
#include "tank/sys/clock.hpp"

namespace tank::daemon {

namespace {

namespace lvl = spdlog::level;

// The "cmd" of a request line, for the command log ("?" when there is none).
std::string command_of(std::string_view line) {
  const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
  if (j.is_object() && j.contains("cmd") && j["cmd"].is_string()) return j["cmd"].get<std::string>();
  return "?";
}

std::string error_of(const std::string& response) {
  const nlohmann::json j = nlohmann::json::parse(response, nullptr, false);
  if (j.is_object() && j.contains("error") && j["error"].is_string()) return j["error"].get<std::string>();
  return response;
}

}  // namespace

CommandDispatcher::CommandDispatcher(const config::Config& config, bool sim_driver, Hooks hooks)
    : config_(config), sim_driver_(sim_driver), hooks_(std::move(hooks)) {}

CommandResult CommandDispatcher::handle(std::string_view line) {
  CommandContext ctx;
  ctx.config = &config_;
  ctx.sim_driver = sim_driver_;
  ctx.test_hooks = config_.loop.test_hooks;
  ctx.status = hooks_.status;
  ctx.start_experiment = hooks_.start_experiment;
  ctx.abort_experiment = hooks_.abort_experiment;
  ctx.running_experiment = hooks_.running_experiment;
  const ipc::PeerCredentials* peer = hooks_.peer ? hooks_.peer() : nullptr;
  const std::string who =
      peer != nullptr ? fmt::format("uid {} pid {}", peer->uid, peer->pid) : std::string("an unknown peer");
  ctx.reload = [this, &who] { return hooks_.reload("reload command from " + who); };
  CommandResult result = handle_command(line, ctx);
  // The command log: who sent what, and the answer (an RtCommand is logged
  // again when the RT loop has applied it). status is polled: debug only.
  const std::string cmd = command_of(line);
  journal::Fields f;
  f.event = journal::kCommand;
  f.command = cmd;
  f.result = result.ok ? "accepted" : "rejected";
  if (peer != nullptr) {
    f.peer_uid = peer->uid;
    f.peer_pid = peer->pid;
  }
  // Per source: a flood from one user must not push the safety log out of the journal.
  std::optional<SourceLogLimiter::Suppressed> ended;
  const std::uint64_t source = peer != nullptr ? peer->uid : SourceLogLimiter::kOtherSources;
  const bool log = log_limit_.admit(source, sys::monotonic_ns(), ended);
  if (ended) log_suppressed(*ended);
  if (!log) return result;
  if (result.ok) {
    journal::log_event(cmd == "status" ? lvl::debug : lvl::info, f, fmt::format("command {} from {}: accepted", cmd, who));
  } else {
    journal::log_event(lvl::warn, f, fmt::format("command {} from {}: rejected: {}", cmd, who, error_of(result.response)));
  }
  return result;
}

void CommandDispatcher::log_suppressed(const SourceLogLimiter::Suppressed& s) {
  journal::Fields f;
  f.event = journal::kCommand;
  f.result = "suppressed";
  const std::string who =
      s.key == SourceLogLimiter::kOtherSources ? std::string("other peers") : fmt::format("uid {}", s.key);
  if (s.key != SourceLogLimiter::kOtherSources) f.peer_uid = static_cast<uid_t>(s.key);
  f.extra = {{"SUPPRESSED", std::to_string(s.count)}};
  journal::log_event(lvl::warn, f,
                     fmt::format("command log: {} entries from {} not logged in the last {:.1f} s (more than {} per "
                                 "{} s)",
                                 s.count, who, static_cast<double>(s.window_ns) * 1e-9, log_limit_.burst(),
                                 log_limit_.window_ns() / 1'000'000'000));
}

void CommandDispatcher::poll_log(std::int64_t now_ns) {
  log_limit_.poll(now_ns, [this](const SourceLogLimiter::Suppressed& s) { log_suppressed(s); });
}

void CommandDispatcher::flush_log(std::int64_t now_ns) {
  log_limit_.flush(now_ns, [this](const SourceLogLimiter::Suppressed& s) { log_suppressed(s); });
}

}  // namespace tank::daemon
