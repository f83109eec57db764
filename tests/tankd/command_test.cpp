// The control socket: the protocol (handle_command, a table of requests with
// their exact responses and RtCommands) and the server (framing, limits,
// backpressure, authorization) over a real AF_UNIX socket driven by an epoll
// loop in the test.
#include <fcntl.h>
#include <grp.h>
#include <poll.h>
#include <pwd.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tank/config/config.hpp"
#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/command_server.hpp"
#include "tank/ipc/client.hpp"
#include "tank/ipc/line_reader.hpp"
#include "tank/ipc/unix_socket.hpp"
#include "temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using tank::config::Config;
using tank::config::DriverType;
using tank::daemon::CommandContext;
using tank::daemon::CommandResult;
using tank::daemon::CommandServer;
using tank::sys::Fd;
using tank::daemon::handle_command;
using tank::daemon::RtCommand;

// ---------------------------------------------------------------------------
// handle_command

// Shortest round-trip text of a double: equal text <=> equal value.
std::string num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// The fields of an RtCommand that its type uses, as text, so that a table
// can state the expected command exactly.
std::string describe_rt(const std::optional<RtCommand>& rt) {
  if (!rt) return "none";
  switch (rt->type) {
    case RtCommand::Type::set_setpoint: return "set_setpoint " + num(rt->setpoint_m);
    case RtCommand::Type::set_mode: return std::string("set_mode ") + tank::control::to_string(rt->mode);
    case RtCommand::Type::set_params: return "set_params";
    case RtCommand::Type::inject_fault: {
      const auto& f = rt->fault;
      return std::string("inject_fault ") + tank::config::to_string(f.type) + " start=" + num(f.start_s) +
             " end=" + num(f.end_s) + " alpha=" + num(f.alpha) + " area=" + num(f.area_m2) +
             " amplitude=" + num(f.amplitude_m3_s) + " period=" + num(f.period_s);
    }
    case RtCommand::Type::clear_faults: return "clear_faults";
    case RtCommand::Type::stall_loop: return "stall_loop " + std::to_string(rt->stall_ns);
  }
  return "unknown";
}

enum class Ctx { sim, socketcan, hooks };

struct Case {
  const char* name;  // test name suffix
  Ctx ctx;
  std::string request;
  std::string response;  // exact
  std::string rt;        // describe_rt of the expected command; "none" for errors and status
};

std::ostream& operator<<(std::ostream& os, const Case& c) { return os << c.name << ": " << c.request; }

const Config& default_config() {
  static const Config c{};
  return c;
}

const Config& socketcan_config() {
  static const Config c = [] {
    Config x{};
    x.driver.type = DriverType::socketcan;
    return x;
  }();
  return c;
}

nlohmann::json test_status() { return nlohmann::json{{"state", "running"}, {"cycle", 42}}; }

CommandContext context(Ctx which) {
  CommandContext ctx;
  ctx.config = which == Ctx::socketcan ? &socketcan_config() : &default_config();
  ctx.sim_driver = which != Ctx::socketcan;
  ctx.test_hooks = which == Ctx::hooks;
  ctx.status = test_status;
  return ctx;
}

const std::string kKnown = "set_setpoint, set_mode, status, reload, inject_fault, clear_faults";
const std::string kFaultTypes = "loss_of_effectiveness, leak, additive, sensor_silence, sensor_invalid, sensor_nan";
constexpr const char* kNoRt = "none";

std::string err(const std::string& message) { return tank::daemon::error_response(message); }

const std::vector<Case>& cases() {
  static const std::vector<Case> list = {
      // set_setpoint
      {"setpoint_ok", Ctx::sim, R"({"cmd":"set_setpoint","value":0.35})",
       R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.35})", "set_setpoint 0.35"},
      {"setpoint_at_min", Ctx::sim, R"({"cmd":"set_setpoint","value":0.05})",
       R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.05})", "set_setpoint 0.05"},
      {"setpoint_at_max_key_order_free", Ctx::sim, R"( { "value" : 0.55 , "cmd" : "set_setpoint" } )",
       R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.55})", "set_setpoint 0.55"},
      {"setpoint_above_max", Ctx::sim, R"({"cmd":"set_setpoint","value":0.9})",
       err("value must be in [0.05, 0.55], got 0.9"), kNoRt},
      {"setpoint_below_min", Ctx::sim, R"({"cmd":"set_setpoint","value":0.049})",
       err("value must be in [0.05, 0.55], got 0.049"), kNoRt},
      {"setpoint_negative", Ctx::sim, R"({"cmd":"set_setpoint","value":-1})",
       err("value must be in [0.05, 0.55], got -1"), kNoRt},
      {"setpoint_huge", Ctx::sim, R"({"cmd":"set_setpoint","value":1e300})",
       err("value must be in [0.05, 0.55], got 1e+300"), kNoRt},
      {"setpoint_overflow", Ctx::sim, R"({"cmd":"set_setpoint","value":1e400})",
       err("invalid JSON: number overflow parsing '1e400'"), kNoRt},
      {"setpoint_nan_literal", Ctx::sim, R"({"cmd":"set_setpoint","value":NaN})",
       err("invalid JSON: parse error at line 1, column 31: syntax error while parsing value - invalid literal; "
           "last read: '\"value\":N'"),
       kNoRt},
      {"setpoint_string", Ctx::sim, R"({"cmd":"set_setpoint","value":"high"})",
       err(R"(value must be a number, got "high")"), kNoRt},
      {"setpoint_null", Ctx::sim, R"({"cmd":"set_setpoint","value":null})",
       err("value must be a number, got null"), kNoRt},
      {"setpoint_missing", Ctx::sim, R"({"cmd":"set_setpoint"})",
       err("value is required (a number in [0.05, 0.55])"), kNoRt},
      {"setpoint_typo_key", Ctx::sim, R"({"cmd":"set_setpoint","valeu":0.3})",
       err("value is required (a number in [0.05, 0.55]); valeu is not a known key (did you mean value?)"), kNoRt},
      {"setpoint_wrong_key", Ctx::sim, R"({"cmd":"set_setpoint","setpoint":0.3})",
       err("value is required (a number in [0.05, 0.55]); setpoint is not a known key (known here: cmd, value)"),
       kNoRt},
      {"setpoint_extra_key", Ctx::sim, R"({"cmd":"set_setpoint","value":0.3,"force":true})",
       err("force is not a known key (known here: cmd, value)"), kNoRt},
      {"setpoint_duplicate_key", Ctx::sim, R"({"cmd":"set_setpoint","value":0.3,"value":0.5})",
       err(R"(duplicate key "value")"), kNoRt},
      // set_mode
      {"mode_ftc", Ctx::sim, R"({"cmd":"set_mode","value":"ftc"})", R"({"ok":true,"cmd":"set_mode","mode":"ftc"})",
       "set_mode ftc"},
      {"mode_nominal", Ctx::socketcan, R"({"cmd":"set_mode","value":"nominal"})",
       R"({"ok":true,"cmd":"set_mode","mode":"nominal"})", "set_mode nominal"},
      {"mode_unknown", Ctx::sim, R"({"cmd":"set_mode","value":"turbo"})",
       err(R"(value must be one of nominal, ftc, active_ftc, got "turbo")"), kNoRt},
      {"mode_not_string", Ctx::sim, R"({"cmd":"set_mode","value":1})",
       err("value must be one of nominal, ftc, active_ftc, got 1"), kNoRt},
      {"mode_missing", Ctx::sim, R"({"cmd":"set_mode"})", err("value is required (one of nominal, ftc, active_ftc)"), kNoRt},
      // status
      {"status", Ctx::sim, R"({"cmd":"status"})",
       R"({"ok":true,"cmd":"status","status":{"cycle":42,"state":"running"}})", kNoRt},
      {"status_extra_key", Ctx::sim, R"({"cmd":"status","verbose":true})",
       err("verbose is not a known key (known here: cmd)"), kNoRt},
      // inject_fault
      {"fault_leak", Ctx::sim, R"({"cmd":"inject_fault","fault":{"type":"leak","start_s":10,"area_m2":1e-5}})",
       R"({"ok":true,"cmd":"inject_fault","fault":{"type":"leak","start_s":10.0,"end_s":null,"params":{"area_m2":1e-05}}})",
       "inject_fault leak start=10 end=inf alpha=1 area=1e-05 amplitude=0 period=0"},
      {"fault_loe_window", Ctx::sim,
       R"({"cmd":"inject_fault","fault":{"type":"loss_of_effectiveness","start_s":5,"end_s":20.5,"alpha":0.3,"name":"pump wear"}})",
       R"({"ok":true,"cmd":"inject_fault","fault":{"type":"loss_of_effectiveness","start_s":5.0,"end_s":20.5,"params":{"alpha":0.3}}})",
       "inject_fault loss_of_effectiveness start=5 end=20.5 alpha=0.3 area=0 amplitude=0 period=0"},
      {"fault_additive_periodic", Ctx::sim,
       R"({"cmd":"inject_fault","fault":{"type":"additive","amplitude_m3_s":-2e-5,"period_s":30}})",
       R"({"ok":true,"cmd":"inject_fault","fault":{"type":"additive","start_s":0.0,"end_s":null,"params":{"amplitude_m3_s":-2e-05,"period_s":30.0}}})",
       "inject_fault additive start=0 end=inf alpha=1 area=0 amplitude=-2e-05 period=30"},
      {"fault_sensor_nan", Ctx::hooks, R"({"cmd":"inject_fault","fault":{"type":"sensor_nan","start_s":1,"end_s":2}})",
       R"({"ok":true,"cmd":"inject_fault","fault":{"type":"sensor_nan","start_s":1.0,"end_s":2.0,"params":{}}})",
       "inject_fault sensor_nan start=1 end=2 alpha=1 area=0 amplitude=0 period=0"},
      {"fault_problems_joined", Ctx::sim,
       R"({"cmd":"inject_fault","fault":{"type":"leak","start_s":-2,"area_m2":-1}})",
       err("fault.start_s must be >= 0, got -2; fault.area_m2 must be > 0, got -1"), kNoRt},
      {"fault_end_before_start", Ctx::sim,
       R"({"cmd":"inject_fault","fault":{"type":"sensor_silence","start_s":5,"end_s":5}})",
       err("fault.end_s must be > start_s (5), got 5"), kNoRt},
      {"fault_unknown_type", Ctx::sim, R"({"cmd":"inject_fault","fault":{"type":"flood"}})",
       err("fault.type must be one of " + kFaultTypes + R"(, got "flood")"), kNoRt},
      {"fault_missing_parameter", Ctx::sim, R"({"cmd":"inject_fault","fault":{"type":"loss_of_effectiveness"}})",
       err("fault.alpha is required (a number in (0, 1])"), kNoRt},
      {"fault_typo_key", Ctx::sim, R"({"cmd":"inject_fault","fault":{"type":"leak","area_m2":1e-5,"strat_s":3}})",
       err("fault.strat_s is not a known key (did you mean start_s?)"), kNoRt},
      {"fault_not_object", Ctx::sim, R"({"cmd":"inject_fault","fault":[1]})",
       err("fault must be an object, got an array"), kNoRt},
      {"fault_missing", Ctx::sim, R"({"cmd":"inject_fault"})", err("fault is required (a fault object)"), kNoRt},
      {"fault_extra_key", Ctx::sim, R"({"cmd":"inject_fault","fault":{"type":"sensor_nan"},"faults":[]})",
       err("faults is not a known key (did you mean fault?)"), kNoRt},
      {"fault_needs_sim", Ctx::socketcan, R"({"cmd":"inject_fault","fault":{"type":"sensor_nan"}})",
       err("inject_fault needs the sim driver (driver.type is socketcan)"), kNoRt},
      // clear_faults
      {"clear_faults", Ctx::sim, R"({"cmd":"clear_faults"})", R"({"ok":true,"cmd":"clear_faults"})", "clear_faults"},
      {"clear_faults_needs_sim", Ctx::socketcan, R"({"cmd":"clear_faults"})",
       err("clear_faults needs the sim driver (driver.type is socketcan)"), kNoRt},
      // stall_loop
      {"stall_ok", Ctx::hooks, R"({"cmd":"stall_loop","seconds":1.5})",
       R"({"ok":true,"cmd":"stall_loop","seconds":1.5})", "stall_loop 1500000000"},
      {"stall_at_max", Ctx::hooks, R"({"cmd":"stall_loop","seconds":60})",
       R"({"ok":true,"cmd":"stall_loop","seconds":60.0})", "stall_loop 60000000000"},
      {"stall_zero", Ctx::hooks, R"({"cmd":"stall_loop","seconds":0})", err("seconds must be in (0, 60], got 0"),
       kNoRt},
      {"stall_too_long", Ctx::hooks, R"({"cmd":"stall_loop","seconds":61})",
       err("seconds must be in (0, 60], got 61"), kNoRt},
      {"stall_missing", Ctx::hooks, R"({"cmd":"stall_loop"})", err("seconds is required (a number in (0, 60])"),
       kNoRt},
      {"stall_without_hooks", Ctx::sim, R"({"cmd":"stall_loop","seconds":1})",
       err("stall_loop is a test hook: it needs loop.test_hooks = true"), kNoRt},
      // the request itself
      {"garbage", Ctx::sim, "garbage",
       err("invalid JSON: parse error at line 1, column 1: syntax error while parsing value - invalid literal; "
           "last read: 'g'"),
       kNoRt},
      {"empty", Ctx::sim, "",
       err("invalid JSON: parse error at line 1, column 1: syntax error while parsing value - unexpected end of "
           "input; expected '[', '{', or a literal"),
       kNoRt},
      {"truncated", Ctx::sim, R"({"cmd":"status")",
       err("invalid JSON: parse error at line 1, column 16: syntax error while parsing object - unexpected end of "
           "input; expected '}'"),
       kNoRt},
      {"trailing_garbage", Ctx::sim, R"({"cmd":"status"} x)",
       err("invalid JSON: parse error at line 1, column 18: syntax error while parsing value - invalid literal; "
           "last read: '\"status\"} x'; expected end of input"),
       kNoRt},
      {"array", Ctx::sim, R"(["cmd","status"])", err("request must be a JSON object, got an array"), kNoRt},
      {"string", Ctx::sim, R"("status")", err(R"(request must be a JSON object, got "status")"), kNoRt},
      {"number", Ctx::sim, "42", err("request must be a JSON object, got 42"), kNoRt},
      {"cmd_missing", Ctx::sim, "{}", err("cmd is required (one of " + kKnown + ")"), kNoRt},
      {"cmd_missing_hooks_lists_stall", Ctx::hooks, R"({"value":0.3})",
       err("cmd is required (one of " + kKnown + ", stall_loop)"), kNoRt},
      {"cmd_not_string", Ctx::sim, R"({"cmd":5})", err("cmd must be a string, got 5"), kNoRt},
      {"cmd_unknown", Ctx::sim, R"({"cmd":"foo"})", err(R"(unknown command "foo" (known: )" + kKnown + ")"), kNoRt},
      {"cmd_case_matters", Ctx::sim, R"({"cmd":"STATUS"})",
       err(R"(unknown command "STATUS" (known: )" + kKnown + ")"), kNoRt},
  };
  return list;
}

class CommandHandlerTable : public testing::TestWithParam<Case> {};

TEST_P(CommandHandlerTable, ExactResponseAndRtCommand) {
  const Case& c = GetParam();
  const CommandResult r = handle_command(c.request, context(c.ctx));
  EXPECT_EQ(r.response, c.response);
  EXPECT_EQ(describe_rt(r.rt), c.rt);
  const bool expect_ok = c.response.starts_with(R"({"ok":true)");
  EXPECT_EQ(r.ok, expect_ok);
  if (!expect_ok) {
    EXPECT_FALSE(r.rt.has_value()) << "an error must change nothing";
  }
  // Every response is one JSON object on one line.
  EXPECT_EQ(r.response.find('\n'), std::string::npos);
  EXPECT_TRUE(nlohmann::json::parse(r.response).is_object());
}

INSTANTIATE_TEST_SUITE_P(Command, CommandHandlerTable, testing::ValuesIn(cases()),
                         [](const testing::TestParamInfo<Case>& p) { return std::string(p.param.name); });

TEST(CommandHandler, TableCoversAtLeast25Requests) { EXPECT_GE(cases().size(), 25U); }

TEST(CommandHandler, StatusCallbackThrowingIsAnErrorResponse) {
  CommandContext ctx = context(Ctx::sim);
  ctx.status = []() -> nlohmann::json { throw std::runtime_error("telemetry not ready"); };
  const CommandResult r = handle_command(R"({"cmd":"status"})", ctx);
  EXPECT_EQ(r.response, err("internal error: telemetry not ready"));
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.rt);
}

TEST(CommandHandler, ReloadAnswersWhatChangedAndWhatNeedsARestart) {
  CommandContext ctx = context(Ctx::sim);
  int calls = 0;
  ctx.reload = [&calls] {
    ++calls;
    tank::daemon::ReloadResult r;
    r.config_path = "/etc/tankd/tankd.json";
    r.changes = {{"control.setpoint_m", "0.4", "0.45", true},
                 {"control.mode", R"("ftc")", R"("nominal")", true},
                 {"loop.period_ms", "10", "5", false}};
    return r;
  };
  const CommandResult r = handle_command(R"({"cmd":"reload"})", ctx);
  EXPECT_EQ(calls, 1);
  EXPECT_TRUE(r.ok);
  EXPECT_FALSE(r.rt) << "the daemon's reload queues its own set_params";
  EXPECT_EQ(r.response,
            R"({"ok":true,"cmd":"reload","config":"/etc/tankd/tankd.json","applied":[)"
            R"({"key":"control.setpoint_m","old":0.4,"new":0.45},{"key":"control.mode","old":"ftc","new":"nominal"}],)"
            R"("restart_required":[{"key":"loop.period_ms","old":10,"new":5}]})");
}

TEST(CommandHandler, ReloadOfAnUnchangedFileAnswersEmptyLists) {
  CommandContext ctx = context(Ctx::socketcan);
  ctx.reload = [] { return tank::daemon::ReloadResult{"/c.json", {}, {}}; };
  EXPECT_EQ(handle_command(R"({"cmd":"reload"})", ctx).response,
            R"({"ok":true,"cmd":"reload","config":"/c.json","applied":[],"restart_required":[]})");
}

TEST(CommandHandler, ReloadRejectedNamesEveryProblem) {
  CommandContext ctx = context(Ctx::sim);
  ctx.reload = [] {
    tank::daemon::ReloadResult r;
    r.config_path = "/c.json";
    r.problems = {"control.setpoint_m must be a number, got \"high\"", "loop.period_ms must be in [1, 100], got 0"};
    return r;
  };
  const CommandResult r = handle_command(R"({"cmd":"reload"})", ctx);
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.rt);
  EXPECT_EQ(r.response,
            R"({"ok":false,"error":"reload rejected: control.setpoint_m must be a number, got \"high\"; )"
            R"(loop.period_ms must be in [1, 100], got 0","config":"/c.json","problems":[)"
            R"("control.setpoint_m must be a number, got \"high\"","loop.period_ms must be in [1, 100], got 0"]})");
}

TEST(CommandHandler, ReloadTakesNoArgumentsAndNeedsTheDaemon) {
  CommandContext ctx = context(Ctx::sim);
  int calls = 0;
  ctx.reload = [&calls] {
    ++calls;
    return tank::daemon::ReloadResult{};
  };
  EXPECT_EQ(handle_command(R"({"cmd":"reload","file":"/tmp/x.json"})", ctx).response,
            err("file is not a known key (known here: cmd)"));
  EXPECT_EQ(calls, 0) << "a bad request must not reload";
  ctx.reload = nullptr;
  EXPECT_EQ(handle_command(R"({"cmd":"reload"})", ctx).response, err("reload is not available"));
}

TEST(CommandHandler, WithoutConfigIsAnErrorResponse) {
  CommandContext ctx = context(Ctx::sim);
  ctx.config = nullptr;
  const CommandResult r = handle_command(R"({"cmd":"set_setpoint","value":0.3})", ctx);
  EXPECT_EQ(r.response, err("internal error: no configuration"));
  EXPECT_FALSE(r.rt);
}

TEST(CommandHandler, SetpointLimitsComeFromTheConfig) {
  Config cfg{};
  cfg.commands.setpoint_min_m = 0.1;
  cfg.commands.setpoint_max_m = 0.2;
  CommandContext ctx = context(Ctx::sim);
  ctx.config = &cfg;
  EXPECT_EQ(handle_command(R"({"cmd":"set_setpoint","value":0.35})", ctx).response,
            err("value must be in [0.1, 0.2], got 0.35"));
  EXPECT_EQ(describe_rt(handle_command(R"({"cmd":"set_setpoint","value":0.15})", ctx).rt), "set_setpoint 0.15");
}

TEST(CommandHandler, InvalidUtf8NeverBreaksTheResponse) {
  // The parser rejects it; the echoed token must still give valid JSON.
  const CommandResult r = handle_command("{\"cmd\":\"\xff\xfe\"}", context(Ctx::sim));
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.response.starts_with(R"({"ok":false,"error":"invalid JSON: )")) << r.response;
  EXPECT_TRUE(nlohmann::json::parse(r.response).is_object());
}

TEST(CommandHandler, LongUnknownCommandIsTruncatedInTheMessage) {
  const std::string name(500, 'a');
  const CommandResult r = handle_command(R"({"cmd":")" + name + "\"}", context(Ctx::sim));
  EXPECT_FALSE(r.ok);
  EXPECT_LT(r.response.size(), 300U);
  EXPECT_TRUE(r.response.starts_with(R"({"ok":false,"error":"unknown command \"aaaa)")) << r.response;
}

// ---------------------------------------------------------------------------
// CommandServer over a real socket

using Clock = std::chrono::steady_clock;
constexpr auto kTimeout = std::chrono::seconds(5);


// A non-blocking test client with its own receive buffer.
struct Client {
  Fd fd;
  tank::ipc::LineReader reader{-1, 1U << 20};
  bool closed{false};  // EOF or ECONNRESET seen
};

class CommandServerTest : public testing::Test {
 protected:
  void SetUp() override {
    epoll_ = Fd(::epoll_create1(EPOLL_CLOEXEC));
    ASSERT_TRUE(epoll_) << std::strerror(errno);
    socket_path_ = (dir_.path() / "control.sock").string();
    ctx_ = context(Ctx::sim);
  }

  // Builds the server; by default the test's own uid and gid are allowed.
  void start(std::vector<uid_t> uids = {::geteuid()}, std::vector<gid_t> gids = {::getegid()}, mode_t mode = 0660,
             CommandServer::Handler handler = {}) {
    if (!handler) handler = [this](std::string_view line) { return handle_command(line, ctx_); };
    server_ = std::make_unique<CommandServer>(
        epoll_.get(), socket_path_, mode, std::move(uids), std::move(gids), std::move(handler),
        [this](const RtCommand& c) {
          if (!forward_ok_) return false;
          forwarded_.push_back(c);
          return true;
        },
        [this](const std::string& m) { notices_.push_back(m); });
  }

  // Dispatches one batch of epoll events (waiting up to timeout_ms).
  void pump(int timeout_ms = 1) {
    epoll_event events[16];
    const int n = ::epoll_wait(epoll_.get(), events, 16, timeout_ms);
    for (int i = 0; i < n; ++i) {
      const int fd = events[i].data.fd;
      if (fd == server_->listen_fd()) {
        server_->on_listen_readable();
      } else if (server_->owns(fd)) {
        server_->on_client_event(fd, events[i].events);
      } else {
        ADD_FAILURE() << "event for a fd the server does not own: " << fd;
      }
    }
  }

  void pump_for(std::chrono::milliseconds d) {
    const auto end = Clock::now() + d;
    while (Clock::now() < end) pump(5);
  }

  Client connect() {
    Client c{tank::ipc::connect_unix(socket_path_)};
    tank::ipc::set_nonblocking(c.fd.get());
    c.reader.reset(c.fd.get());
    return c;
  }

  // Moves what the socket has into c.reader; returns false once it is closed.
  static bool receive(Client& c) {
    for (;;) {
      const ssize_t n = c.reader.fill();
      if (n > 0) continue;
      if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) c.closed = true;
      return !c.closed;
    }
  }

  void send_all(Client& c, std::string_view data) {
    const auto deadline = Clock::now() + kTimeout;
    while (!data.empty()) {
      const ssize_t n = ::send(c.fd.get(), data.data(), data.size(), MSG_NOSIGNAL);
      if (n > 0) {
        data.remove_prefix(static_cast<std::size_t>(n));
        continue;
      }
      ASSERT_TRUE(n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) << std::strerror(errno);
      ASSERT_LT(Clock::now(), deadline) << "send timed out";
      pump(5);
    }
  }

  // The next response line (without '\n'), running the server meanwhile;
  // nullopt when the connection closes or nothing comes in time.
  std::optional<std::string> read_line(Client& c, std::chrono::milliseconds timeout = kTimeout) {
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      std::string_view line;
      const auto r = c.reader.take(line);
      if (r == tank::ipc::LineReader::Result::line) return std::string(line);
      if (r == tank::ipc::LineReader::Result::too_long) {
        ADD_FAILURE() << "a response line longer than 1 MiB";
        return std::nullopt;
      }
      if (c.closed || Clock::now() >= deadline) return std::nullopt;
      pump(5);
      receive(c);
    }
  }

  // True when the server closes the connection (and sends nothing more).
  bool closed_by_server(Client& c) {
    const auto deadline = Clock::now() + kTimeout;
    while (!c.closed && Clock::now() < deadline) {
      pump(5);
      receive(c);
    }
    return c.closed && c.reader.buffered_bytes() == 0;
  }

  std::string request_response(Client& c, const std::string& request) {
    send_all(c, request + "\n");
    return read_line(c).value_or("<no response>");
  }

  // 0755: the forked "nobody" client must reach the socket; the authorization
  // under test is SO_PEERCRED, not the file system.
  tank::test::TempDir dir_{"tankd-cmd", 0755};
  Fd epoll_;
  std::string socket_path_;
  CommandContext ctx_;
  std::unique_ptr<CommandServer> server_;
  bool forward_ok_{true};
  std::vector<RtCommand> forwarded_;
  std::vector<std::string> notices_;
};

const std::string kStatusOk = R"({"ok":true,"cmd":"status","status":{"cycle":42,"state":"running"}})";

TEST_F(CommandServerTest, RequestAndResponse) {
  start();
  Client c = connect();
  EXPECT_EQ(request_response(c, R"({"cmd":"set_setpoint","value":0.35})"),
            R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.35})");
  ASSERT_EQ(forwarded_.size(), 1U);
  EXPECT_EQ(describe_rt(forwarded_[0]), "set_setpoint 0.35");
  EXPECT_EQ(request_response(c, R"({"cmd":"status"})"), kStatusOk);
  EXPECT_EQ(forwarded_.size(), 1U) << "status sends nothing to the RT thread";
  EXPECT_EQ(server_->stats().accepted, 1U);
  EXPECT_EQ(server_->stats().requests, 2U);
  EXPECT_EQ(server_->stats().forwarded, 1U);
  EXPECT_EQ(server_->stats().errors, 0U);
  EXPECT_EQ(server_->client_count(), 1U);
}

TEST_F(CommandServerTest, SocketFileHasTheRequestedModeAndIsUnlinkedOnDestruction) {
  start({::geteuid()}, {::getegid()}, 0660);
  struct stat st{};
  ASSERT_EQ(::lstat(socket_path_.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 07777, 0660U);
  Client c = connect();
  pump_for(std::chrono::milliseconds(20));
  server_.reset();
  EXPECT_FALSE(fs::exists(socket_path_));
  pollfd pfd{c.fd.get(), POLLIN, 0};
  ASSERT_EQ(::poll(&pfd, 1, 1000), 1);
  receive(c);
  EXPECT_TRUE(c.closed) << "the destructor closes its clients";
}

TEST_F(CommandServerTest, DestructorLeavesAReplacedSocketFileAlone) {
  start();
  // A successor daemon took over the path (stale file replaced): not ours to remove.
  ASSERT_EQ(::unlink(socket_path_.c_str()), 0);
  Fd successor = tank::ipc::listen_unix(socket_path_, 0660);
  server_.reset();
  EXPECT_TRUE(fs::exists(socket_path_));
}

TEST_F(CommandServerTest, RequestSentByteByByte) {
  start();
  Client c = connect();
  const std::string request = "{\"cmd\":\"set_mode\",\"value\":\"nominal\"}\n";
  for (char ch : request) {
    send_all(c, std::string_view(&ch, 1));
    pump_for(std::chrono::milliseconds(1));
    receive(c);
    if (ch != '\n') {
      ASSERT_EQ(c.reader.buffered_bytes(), 0U) << "answered before the line was complete";
    }
  }
  EXPECT_EQ(read_line(c), R"({"ok":true,"cmd":"set_mode","mode":"nominal"})");
  EXPECT_EQ(server_->stats().requests, 1U);
}

TEST_F(CommandServerTest, TwoRequestsInOneWriteAreAnsweredInOrder) {
  start();
  Client c = connect();
  send_all(c, "{\"cmd\":\"set_setpoint\",\"value\":0.3}\n{\"cmd\":\"status\"}\n");
  EXPECT_EQ(read_line(c), R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.3})");
  EXPECT_EQ(read_line(c), kStatusOk);
  ASSERT_EQ(forwarded_.size(), 1U);
  EXPECT_EQ(describe_rt(forwarded_[0]), "set_setpoint 0.3");
}

TEST_F(CommandServerTest, EmptyLinesAreIgnored) {
  start();
  Client c = connect();
  send_all(c, "\n\r\n   \n{\"cmd\":\"status\"}\n\n");
  EXPECT_EQ(read_line(c), kStatusOk);
  EXPECT_EQ(read_line(c, std::chrono::milliseconds(50)), std::nullopt);
  EXPECT_EQ(server_->stats().requests, 1U);
}

TEST_F(CommandServerTest, GarbageThenValidRequestOnTheSameConnection) {
  start();
  Client c = connect();
  EXPECT_EQ(request_response(c, "garbage"),
            err("invalid JSON: parse error at line 1, column 1: syntax error while parsing value - invalid "
                "literal; last read: 'g'"));
  EXPECT_EQ(request_response(c, R"({"cmd":"set_setpoint","value":0.9})"),
            err("value must be in [0.05, 0.55], got 0.9"));
  EXPECT_EQ(request_response(c, R"({"cmd":"set_setpoint","value":0.2})"),
            R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.2})");
  ASSERT_EQ(forwarded_.size(), 1U) << "rejected requests change nothing";
  EXPECT_EQ(server_->stats().requests, 3U);
  EXPECT_EQ(server_->stats().errors, 2U);
}

TEST_F(CommandServerTest, LineLongerThan4KiBGetsTheErrorAndIsClosed) {
  start();
  Client c = connect();
  // No newline at all: the server must not wait for one forever.
  send_all(c, std::string(5000, 'x'));
  EXPECT_EQ(read_line(c), err("request line longer than 4096 bytes"));
  EXPECT_TRUE(closed_by_server(c));
  pump_for(std::chrono::milliseconds(10));
  EXPECT_EQ(server_->client_count(), 0U);
  EXPECT_EQ(server_->stats().lines_too_long, 1U);
  EXPECT_EQ(server_->stats().errors, 1U);
  EXPECT_TRUE(forwarded_.empty());
}

TEST_F(CommandServerTest, LineOfExactly4096BytesIsAccepted_4097IsNot) {
  start();
  Client c = connect();
  std::string request = R"({"cmd":"status"})";
  request.resize(4096, ' ');  // JSON allows trailing whitespace
  EXPECT_EQ(request_response(c, request), kStatusOk);
  request.push_back(' ');
  send_all(c, request + "\n{\"cmd\":\"status\"}\n");
  EXPECT_EQ(read_line(c), err("request line longer than 4096 bytes"));
  EXPECT_TRUE(closed_by_server(c)) << "nothing after the over-long line is handled";
}

TEST_F(CommandServerTest, FinalLineWithoutNewlineIsHandledAtShutdown) {
  start();
  Client c = connect();
  send_all(c, R"({"cmd":"status"})");
  ASSERT_EQ(::shutdown(c.fd.get(), SHUT_WR), 0);
  EXPECT_EQ(read_line(c), kStatusOk);
  EXPECT_TRUE(closed_by_server(c));
}

TEST_F(CommandServerTest, ForwardReturningFalseGivesBusy) {
  start();
  Client c = connect();
  forward_ok_ = false;
  EXPECT_EQ(request_response(c, R"({"cmd":"set_setpoint","value":0.3})"), err("busy: command queue full, retry"));
  EXPECT_EQ(request_response(c, R"({"cmd":"status"})"), kStatusOk) << "no RtCommand, not affected";
  forward_ok_ = true;
  EXPECT_EQ(request_response(c, R"({"cmd":"set_setpoint","value":0.3})"),
            R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.3})");
  EXPECT_EQ(server_->stats().busy, 1U);
  EXPECT_EQ(server_->stats().forwarded, 1U);
  EXPECT_EQ(server_->stats().errors, 1U);
}

TEST_F(CommandServerTest, ManyClientsUpToTheCap) {
  start();
  std::vector<Client> clients;
  for (std::size_t i = 0; i < CommandServer::kMaxClients; ++i) clients.push_back(connect());
  pump_for(std::chrono::milliseconds(50));
  ASSERT_EQ(server_->client_count(), CommandServer::kMaxClients);
  Client extra = connect();
  EXPECT_EQ(read_line(extra), err("too many clients (32 connected), retry later"));
  EXPECT_TRUE(closed_by_server(extra));
  EXPECT_EQ(server_->stats().rejected_full, 1U);
  // Every admitted client is served, interleaved.
  for (auto& c : clients) send_all(c, "{\"cmd\":\"status\"}\n");
  for (auto& c : clients) EXPECT_EQ(read_line(c), kStatusOk);
  // A slot freed is a slot available.
  clients.pop_back();
  pump_for(std::chrono::milliseconds(50));
  EXPECT_EQ(server_->client_count(), CommandServer::kMaxClients - 1);
  Client again = connect();
  EXPECT_EQ(request_response(again, R"({"cmd":"status"})"), kStatusOk);
}

TEST_F(CommandServerTest, ClientThatDoesNotReadIsPausedNotDroppedAndGetsEveryResponse) {
  // Big responses so that the client's socket buffer and then the server's
  // bounded queue fill while the client does not read.
  const std::string pad(1000, 'p');
  start({::geteuid()}, {::getegid()}, 0660, [&pad](std::string_view line) {
    nlohmann::ordered_json o;
    o["ok"] = true;
    o["echo"] = std::string(line);
    o["pad"] = pad;
    return CommandResult{o.dump(), std::nullopt, true};
  });
  Client c = connect();
  constexpr int kRequests = 4000;  // ~4 MB of responses: far more than socket buffers hold
  std::string all;
  for (int i = 0; i < kRequests; ++i) all += std::to_string(i) + "\n";
  send_all(c, all);
  pump_for(std::chrono::milliseconds(200));
  EXPECT_GE(server_->stats().read_pauses, 1U);
  EXPECT_LT(server_->stats().requests, static_cast<std::uint64_t>(kRequests)) << "bounded: not all handled yet";
  EXPECT_EQ(server_->client_count(), 1U);
  for (int i = 0; i < kRequests; ++i) {
    const auto line = read_line(c);
    ASSERT_TRUE(line) << "response " << i << " missing";
    EXPECT_EQ(nlohmann::json::parse(*line).at("echo"), std::to_string(i));
  }
  EXPECT_EQ(server_->stats().requests, static_cast<std::uint64_t>(kRequests));
}

TEST_F(CommandServerTest, PeerDisappearingMidResponseIsCleanedUp) {
  start();
  {
    Client c = connect();
    send_all(c, "{\"cmd\":\"status\"}\n{\"cmd\":\"status\"}\n");
  }  // closed without reading
  pump_for(std::chrono::milliseconds(50));
  EXPECT_EQ(server_->client_count(), 0U);
  Client next = connect();
  EXPECT_EQ(request_response(next, R"({"cmd":"status"})"), kStatusOk);
}

// --- authorization ----------------------------------------------------------

TEST_F(CommandServerTest, OwnUidInAllowedUidsIsAccepted) {
  start({::geteuid()}, {}, 0660);
  Client c = connect();
  EXPECT_EQ(request_response(c, R"({"cmd":"status"})"), kStatusOk);
  EXPECT_EQ(server_->stats().refused, 0U);
}

TEST_F(CommandServerTest, OwnGidInAllowedGidsIsAccepted) {
  const uid_t other = ::geteuid() == 0 ? 12345 : 0;  // any uid but ours
  start({other}, {::getegid()}, 0660);
  Client c = connect();
  EXPECT_EQ(request_response(c, R"({"cmd":"status"})"), kStatusOk);
}

TEST_F(CommandServerTest, EmptyAllowListsRefuseEvenTheOwner) {
  start({}, {}, 0660);
  Client c = connect();
  send_all(c, "{\"cmd\":\"set_setpoint\",\"value\":0.3}\n");
  EXPECT_EQ(read_line(c), err("not authorized: uid " + std::to_string(::geteuid()) + " gid " +
                              std::to_string(::getegid()) + " is not in control.allowed_uids/allowed_gids"));
  EXPECT_TRUE(closed_by_server(c));
  EXPECT_TRUE(forwarded_.empty());
  EXPECT_EQ(server_->stats().refused, 1U);
  EXPECT_EQ(server_->stats().requests, 0U);
  EXPECT_EQ(server_->client_count(), 0U);
  ASSERT_EQ(notices_.size(), 1U);
  EXPECT_NE(notices_[0].find("refused pid"), std::string::npos) << notices_[0];
  // The refused connection lingers until the peer closes it.
  EXPECT_EQ(server_->lingering_count(), 1U);
  c.fd.reset();
  pump_for(std::chrono::milliseconds(20));
  EXPECT_EQ(server_->lingering_count(), 0U);
}

TEST_F(CommandServerTest, RefusedPeerSendingAfterTheRefusalGetsNoEpipeAndReadsWhy) {
  start({}, {}, 0660);
  Client c = connect();
  const auto deadline = Clock::now() + kTimeout;
  while (server_->stats().refused == 0 && Clock::now() < deadline) pump(5);
  ASSERT_EQ(server_->stats().refused, 1U);
  // Refused already; the request must still go through rather than fail with EPIPE.
  const std::string request = "{\"cmd\":\"status\"}\n";
  EXPECT_EQ(::send(c.fd.get(), request.data(), request.size(), MSG_NOSIGNAL), static_cast<ssize_t>(request.size()))
      << std::strerror(errno);
  const auto line = read_line(c);
  ASSERT_TRUE(line);
  EXPECT_TRUE(line->starts_with(R"({"ok":false,"error":"not authorized: uid )")) << *line;
  EXPECT_TRUE(closed_by_server(c)) << "end-of-file after the refusal";
  EXPECT_EQ(server_->stats().requests, 0U) << "nothing from a refused peer is handled";
}

TEST_F(CommandServerTest, LingeringRefusedPeersAreBounded) {
  start({}, {}, 0660);
  std::vector<Client> refused;
  for (std::size_t i = 0; i < CommandServer::kMaxLingering + 3; ++i) {
    refused.push_back(connect());
    pump_for(std::chrono::milliseconds(5));
  }
  pump_for(std::chrono::milliseconds(20));
  EXPECT_EQ(server_->stats().refused, CommandServer::kMaxLingering + 3);
  EXPECT_EQ(server_->lingering_count(), CommandServer::kMaxLingering);
  // A refused peer that keeps sending is cut off after a bounded amount.
  Client& flood = refused.back();
  const std::string chunk(8192, 'x');
  for (int i = 0; i < 64 && server_->lingering_count() == CommandServer::kMaxLingering; ++i) {
    [[maybe_unused]] const ssize_t n = ::send(flood.fd.get(), chunk.data(), chunk.size(), MSG_NOSIGNAL);
    pump_for(std::chrono::milliseconds(2));
  }
  EXPECT_EQ(server_->lingering_count(), CommandServer::kMaxLingering - 1);
}

// What a forked client running under another identity got.
struct ChildResult {
  std::string line;  // first response line, or "CHILD: <error>"
  int status{-1};
};

constexpr uid_t kNobody = 65534;

class CommandServerAuthTest : public CommandServerTest {
 protected:
  void SetUp() override {
    CommandServerTest::SetUp();
    if (::geteuid() != 0) {
      GTEST_SKIP() << "needs root: the client is a forked child that calls setuid(65534) to connect as another "
                      "user (running as uid "
                   << ::geteuid() << ")";
    }
  }

  // Forks a child that drops to uid/gid (no supplementary groups), connects,
  // sends `request` and reports the first line it receives through a pipe,
  // while the parent runs the server's loop.
  ChildResult run_child_as(uid_t uid, gid_t gid, const std::string& request) {
    int p[2];
    if (::pipe2(p, O_CLOEXEC) != 0) return {"pipe failed", -1};
    const pid_t pid = ::fork();
    if (pid < 0) return {"fork failed", -1};
    if (pid == 0) {
      ::close(p[0]);
      child_main(p[1], socket_path_.c_str(), uid, gid, request);  // never returns
    }
    ::close(p[1]);
    Fd out(p[0]);
    set_nonblocking(out.get());
    ChildResult r;
    const auto deadline = Clock::now() + kTimeout;
    for (;;) {
      pump(5);
      char buf[4096];
      const ssize_t n = ::read(out.get(), buf, sizeof buf);
      if (n > 0) {
        r.line.append(buf, static_cast<std::size_t>(n));
        continue;
      }
      if (n == 0) break;  // child exited
      if (Clock::now() >= deadline) {
        ::kill(pid, SIGKILL);
        r.line += "<timeout>";
        break;
      }
    }
    ::waitpid(pid, &r.status, 0);
    return r;
  }

  static void set_nonblocking(int fd) { tank::ipc::set_nonblocking(fd); }

  [[noreturn]] static void child_main(int out, const char* path, uid_t uid, gid_t gid, const std::string& request) {
    auto report = [out](const std::string& s) {
      [[maybe_unused]] const ssize_t n = ::write(out, s.data(), s.size());
    };
    if (::setgroups(0, nullptr) != 0 || ::setgid(gid) != 0 || ::setuid(uid) != 0) {
      report(std::string("CHILD: cannot drop privileges: ") + std::strerror(errno));
      ::_exit(2);
    }
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path, sizeof addr.sun_path - 1);
    if (fd < 0 || ::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      report(std::string("CHILD: connect: ") + std::strerror(errno));
      ::_exit(3);
    }
    const std::string line = request + "\n";
    // Even when the server has refused it already, the send must succeed
    // (the refused connection lingers): a failure is reported.
    std::string send_error;
    if (::send(fd, line.data(), line.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(line.size())) {
      send_error = std::strerror(errno);
    }
    std::string got;  // stays empty when no whole line comes within 5 s
    tank::ipc::LineReader reader(fd, 1U << 20);
    reader.next(got, Clock::now() + std::chrono::seconds(5));
    if (!send_error.empty()) {
      report("CHILD: send: " + send_error + "; got: " + got);
      ::_exit(4);
    }
    report(got);
    ::_exit(0);
  }

  void start_for_children(std::vector<uid_t> uids, std::vector<gid_t> gids) {
    // 0666: the file system lets anyone connect; SO_PEERCRED decides.
    start(std::move(uids), std::move(gids), 0666);
  }
};

TEST_F(CommandServerAuthTest, OtherUidIsRefused) {
  start_for_children({0}, {0});
  const ChildResult r = run_child_as(kNobody, kNobody, R"({"cmd":"set_setpoint","value":0.3})");
  EXPECT_EQ(r.line, err("not authorized: uid 65534 gid 65534 is not in control.allowed_uids/allowed_gids"));
  EXPECT_TRUE(WIFEXITED(r.status) && WEXITSTATUS(r.status) == 0) << r.status;
  EXPECT_TRUE(forwarded_.empty()) << "a refused peer changes nothing";
  EXPECT_EQ(server_->stats().refused, 1U);
  EXPECT_EQ(server_->stats().requests, 0U);
  EXPECT_EQ(server_->client_count(), 0U);
  pump_for(std::chrono::milliseconds(20));
  EXPECT_EQ(server_->lingering_count(), 0U) << "closed once the child closed its end";
}

TEST_F(CommandServerAuthTest, SameRequestIsAcceptedWhenItsUidIsAllowed) {
  start_for_children({0, kNobody}, {0});
  const ChildResult r = run_child_as(kNobody, kNobody, R"({"cmd":"set_setpoint","value":0.3})");
  EXPECT_EQ(r.line, R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.3})");
  ASSERT_EQ(forwarded_.size(), 1U);
  EXPECT_EQ(describe_rt(forwarded_[0]), "set_setpoint 0.3");
  EXPECT_EQ(server_->stats().refused, 0U);
}

TEST_F(CommandServerAuthTest, SameRequestIsAcceptedWhenItsGidIsAllowed) {
  start_for_children({0}, {0, kNobody});
  const ChildResult r = run_child_as(kNobody, kNobody, R"({"cmd":"set_setpoint","value":0.3})");
  EXPECT_EQ(r.line, R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.3})");
  EXPECT_EQ(forwarded_.size(), 1U);
}

TEST_F(CommandServerAuthTest, GroupOfTheUsersAccountIsAllowedViaTheGroupDatabase) {
  // The child runs with a gid that is in no list, but its user's account
  // (getpwuid_r + getgrouplist) has a group that is.
  passwd pw{};
  passwd* found = nullptr;
  char buf[16384];
  if (::getpwuid_r(kNobody, &pw, buf, sizeof buf, &found) != 0 || found == nullptr) {
    GTEST_SKIP() << "no passwd entry for uid 65534 on this system";
  }
  const gid_t account_gid = pw.pw_gid;
  const gid_t stray_gid = 54321;
  ASSERT_NE(account_gid, stray_gid);
  start_for_children({0}, {account_gid});
  const ChildResult r = run_child_as(kNobody, stray_gid, R"({"cmd":"status"})");
  EXPECT_EQ(r.line, kStatusOk);

  // And without that group in the list, the same child is refused.
  server_.reset();
  start_for_children({0}, {0});
  const ChildResult refused = run_child_as(kNobody, stray_gid, R"({"cmd":"status"})");
  EXPECT_EQ(refused.line, err("not authorized: uid 65534 gid 54321 is not in control.allowed_uids/allowed_gids"));
}

TEST(CommandAuthorization, Rule) {
  using tank::daemon::peer_authorized;
  using tank::ipc::PeerCredentials;
  EXPECT_TRUE(peer_authorized(PeerCredentials{1, 1000, 1000}, {1000}, {}));
  EXPECT_TRUE(peer_authorized(PeerCredentials{1, 1000, 1000}, {}, {1000}));
  EXPECT_FALSE(peer_authorized(PeerCredentials{1, 1000, 1000}, {}, {}));
  EXPECT_FALSE(peer_authorized(PeerCredentials{1, 1000, 1000}, {0}, {0}));
}

TEST(CommandAuthorization, AllowedGidsDefaultToTheDaemonsGroup) {
  tank::config::CommandConfig c;
  EXPECT_EQ(tank::daemon::resolve_allowed_gids(c), std::vector<gid_t>{::getegid()});
  c.allowed_gids = std::vector<std::uint32_t>{};
  EXPECT_TRUE(tank::daemon::resolve_allowed_gids(c).empty()) << "an explicit empty list means none";
  c.allowed_gids = std::vector<std::uint32_t>{5, 7};
  EXPECT_EQ(tank::daemon::resolve_allowed_gids(c), (std::vector<gid_t>{5, 7}));
  EXPECT_EQ(tank::daemon::resolve_allowed_uids(c), std::vector<uid_t>{0});
}

}  // namespace
