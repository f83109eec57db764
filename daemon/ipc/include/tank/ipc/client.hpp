// The one client of tankd's sockets, for tankctl and the tests: connect, send
// a request line, read the reply or the telemetry lines (through LineReader).
// A failure is a ClientError that carries the exit status a command-line
// client reports for it (tank::sys's codes) and a message naming the socket.
#pragma once

#include <chrono>
#include <cstddef>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "tank/ipc/line_reader.hpp"
#include "tank/sys/fd.hpp"

namespace tank::ipc {

// The longest line a client accepts (tankd's are about 1 KiB).
constexpr std::size_t kClientMaxLineBytes = 16 * 1024 * 1024;
// How long a request waits for its reply.
constexpr std::chrono::milliseconds kReplyTimeout{5000};

class ClientError : public std::runtime_error {
 public:
  ClientError(int exit_code, const std::string& message) : std::runtime_error(message), exit_code_(exit_code) {}
  int exit_code() const noexcept { return exit_code_; }

 private:
  int exit_code_;
};

class Client {
 public:
  // Connects (blocking) to the socket at `path`. Fails with kExitUnavailable
  // when nothing is there or nobody listens ("... (is tankd running?)"),
  // kExitNoPerm when the socket may not be opened, kExitUsage when the path
  // is too long for a socket address, kExitIo otherwise.
  explicit Client(const std::string& path, std::size_t max_line_bytes = kClientMaxLineBytes);
  // Reads and writes an already connected `fd`; `path` names it in messages.
  Client(sys::Fd fd, std::string path, std::size_t max_line_bytes = kClientMaxLineBytes);

  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;
  Client(Client&& o) noexcept = default;
  Client& operator=(Client&& o) noexcept = default;

  int fd() const noexcept { return fd_.get(); }
  const std::string& path() const noexcept { return path_; }

  // Sends `line` and a '\n', all of it (kExitIo "write PATH: ..." on failure).
  void send_line(std::string_view line);

  // The next line (without its '\n'): LineReader::next's line, timeout, eof or
  // interrupted. A failed read and a line longer than the maximum are kExitIo.
  LineReader::Result read_line(std::string& line, std::optional<LineReader::Clock::time_point> deadline,
                               const std::function<bool()>& interrupted = {});

 private:
  std::string path_;
  sys::Fd fd_;
  LineReader reader_;
};

// One request line to the command socket at `path` and its reply line, within
// `timeout` (kExitIo when none comes or the connection closes first).
std::string request_line(const std::string& path, std::string_view request,
                         std::chrono::milliseconds timeout = kReplyTimeout);

// request_line() with JSON: the reply is an object with a boolean "ok"
// (kExitIo "malformed response" otherwise), returned as it is, ok:false too.
nlohmann::json request(const std::string& path, const nlohmann::json& request,
                       std::chrono::milliseconds timeout = kReplyTimeout);

// request(), and a reply with ok:false is a failure: kExitNoPerm when tankd
// did not authorize the client, kExitRefused otherwise ("tankd: <error>").
nlohmann::json command(const std::string& path, const nlohmann::json& request,
                       std::chrono::milliseconds timeout = kReplyTimeout);

// The failure for a reply {"ok":false,"error":...}: as command() throws it.
ClientError refusal(const nlohmann::json& reply);

}  // namespace tank::ipc
