// What the control socket's tests share: an RtCommand as text, the command
// contexts (sim, socketcan, test hooks), and a CommandServer over a real
// AF_UNIX socket driven by an epoll loop in the test, with its clients.
#pragma once

#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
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

namespace tank::daemon::command_test {

namespace fs = std::filesystem;
using tank::config::Config;
using tank::config::DriverType;
using tank::daemon::CommandContext;
using tank::daemon::CommandResult;
using tank::daemon::CommandServer;
using tank::sys::Fd;
using tank::daemon::handle_command;
using tank::daemon::RtCommand;

// Shortest round-trip text of a double: equal text <=> equal value.
inline std::string num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// The fields of an RtCommand that its type uses, as text, so that a table
// can state the expected command exactly.
inline std::string describe_rt(const std::optional<RtCommand>& rt) {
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
    case RtCommand::Type::acknowledge: return "acknowledge";
  }
  return "unknown";
}

enum class Ctx { sim, socketcan, hooks };

inline const Config& default_config() {
  static const Config c{};
  return c;
}

inline const Config& socketcan_config() {
  static const Config c = [] {
    Config x{};
    x.driver.type = DriverType::socketcan;
    return x;
  }();
  return c;
}

inline nlohmann::json test_status() { return nlohmann::json{{"state", "running"}, {"cycle", 42}}; }

inline CommandContext context(Ctx which) {
  CommandContext ctx;
  ctx.config = which == Ctx::socketcan ? &socketcan_config() : &default_config();
  ctx.sim_driver = which != Ctx::socketcan;
  ctx.test_hooks = which == Ctx::hooks;
  ctx.status = test_status;
  return ctx;
}

inline std::string err(const std::string& message) { return tank::daemon::error_response(message); }

using Clock = std::chrono::steady_clock;
inline constexpr auto kTimeout = std::chrono::seconds(5);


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

inline const std::string kStatusOk = R"({"ok":true,"cmd":"status","status":{"cycle":42,"state":"running"}})";

}  // namespace tank::daemon::command_test
