// The command log (CommandDispatcher): a flood of commands from one user is
// cut at its budget, with a summary, and other users' commands still log.
#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include "command_dispatch.hpp"
#include "tank/config/config.hpp"
#include "tank/daemon/rate_limit.hpp"
#include "tank/sys/clock.hpp"

namespace {

using tank::daemon::CommandDispatcher;
using tank::daemon::kCommandLogBurst;
using tank::daemon::kCommandLogWindowNs;

// Captures what the default logger says, restoring it afterwards.
class CapturedLog {
 public:
  CapturedLog() : previous_(spdlog::default_logger()) {
    sink_ = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(4096);
    auto logger = std::make_shared<spdlog::logger>("test", sink_);
    logger->set_pattern("%v");
    logger->set_level(spdlog::level::debug);
    spdlog::set_default_logger(logger);
  }
  ~CapturedLog() { spdlog::set_default_logger(previous_); }
  std::vector<std::string> lines() const { return sink_->last_formatted(); }
  std::size_t count(const std::string& part) const {
    const auto l = lines();
    return static_cast<std::size_t>(std::count_if(l.begin(), l.end(), [&](const std::string& s) {
      return s.find(part) != std::string::npos;
    }));
  }

 private:
  std::shared_ptr<spdlog::logger> previous_;
  std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt> sink_;
};

TEST(CommandLog, AFloodFromOneUserIsCutWithASummaryAndOtherUsersStillLog) {
  CapturedLog log;
  const tank::config::Config config{};
  tank::ipc::PeerCredentials peer{4242, 1000, 1000};
  CommandDispatcher d(config, true,
                      CommandDispatcher::Hooks{[] { return nlohmann::json::object(); },
                                               [](const std::string&) { return tank::daemon::ReloadResult{}; },
                                               [&peer]() -> const tank::ipc::PeerCredentials* { return &peer; },
                                               {}, {}, {}});
  const std::int64_t t0 = tank::sys::monotonic_ns();
  for (int i = 0; i < 500; ++i) {
    EXPECT_TRUE(d.handle(R"({"cmd":"set_setpoint","value":0.3})").ok);
  }
  EXPECT_EQ(log.count("from uid 1000 pid 4242"), kCommandLogBurst);
  // Another user's command in the same window is logged.
  peer = {4343, 1001, 1001};
  d.handle(R"({"cmd":"set_setpoint","value":0.3})");
  EXPECT_EQ(log.count("command set_setpoint from uid 1001 pid 4343: accepted"), 1U);
  // When the window is over: one summary with the count.
  d.poll_log(t0 + kCommandLogWindowNs / 2);
  EXPECT_EQ(log.count("not logged"), 0U);
  d.poll_log(tank::sys::monotonic_ns() + kCommandLogWindowNs);
  EXPECT_EQ(log.count("command log: " + std::to_string(500 - kCommandLogBurst) + " entries from uid 1000 not logged"),
            1U);
  EXPECT_EQ(log.count("not logged"), 1U);
}

}  // namespace
