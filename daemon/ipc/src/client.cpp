#include "tank/ipc/client.hpp"

#include <sys/socket.h>

#include <cerrno>
#include <system_error>
#include <utility>

#include "tank/ipc/unix_socket.hpp"
#include "tank/sys/exit_codes.hpp"

namespace tank::ipc {

namespace {

using namespace sys;  // exit codes

std::string errno_text(int err) { return std::error_code(err, std::generic_category()).message(); }

Fd connect_or_fail(const std::string& path) {
  try {
    return connect_unix(path);
  } catch (const std::system_error& e) {
    const int err = e.code().value();
    const std::string what = "cannot connect to " + path + ": " + errno_text(err);
    switch (err) {
      case ENOENT:
      case ECONNREFUSED: throw ClientError(kExitUnavailable, what + " (is tankd running?)");
      case EACCES:
      case EPERM: throw ClientError(kExitNoPerm, what);
      case ENAMETOOLONG: throw ClientError(kExitUsage, what);
      default: throw ClientError(kExitIo, what);
    }
  }
}

// "16 MiB", "64 KiB" or "100 bytes".
std::string size_text(std::size_t bytes) {
  if (bytes >= 1024 * 1024 && bytes % (1024 * 1024) == 0) return std::to_string(bytes / (1024 * 1024)) + " MiB";
  if (bytes >= 1024 && bytes % 1024 == 0) return std::to_string(bytes / 1024) + " KiB";
  return std::to_string(bytes) + " bytes";
}

}  // namespace

Client::Client(const std::string& path, std::size_t max_line_bytes)
    : Client(connect_or_fail(path), path, max_line_bytes) {}

Client::Client(Fd fd, std::string path, std::size_t max_line_bytes)
    : path_(std::move(path)), fd_(std::move(fd)), reader_(fd_.get(), max_line_bytes) {}

void Client::send_line(std::string_view line) {
  std::string data;
  data.reserve(line.size() + 1);
  data.append(line);
  data.push_back('\n');
  std::string_view left = data;
  while (!left.empty()) {
    const ssize_t n = ::send(fd_.get(), left.data(), left.size(), MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw ClientError(kExitIo, "write " + path_ + ": " + errno_text(errno));
    }
    left.remove_prefix(static_cast<std::size_t>(n));
  }
}

LineReader::Result Client::read_line(std::string& line, std::optional<LineReader::Clock::time_point> deadline,
                                     const std::function<bool()>& interrupted) {
  const LineReader::Result r = reader_.next(line, deadline, interrupted);
  switch (r) {
    case LineReader::Result::too_long:
      throw ClientError(kExitIo, path_ + ": line longer than " + size_text(reader_.max_line_bytes()));
    case LineReader::Result::error:
      throw ClientError(kExitIo, std::string(reader_.error().call) + " " + path_ + ": " +
                                     errno_text(reader_.error().err));
    default: return r;
  }
}

std::string request_line(const std::string& path, std::string_view request, std::chrono::milliseconds timeout) {
  Client client(path);
  client.send_line(request);
  std::string line;
  switch (client.read_line(line, LineReader::Clock::now() + timeout)) {
    case LineReader::Result::line: return line;
    case LineReader::Result::timeout:
      throw ClientError(kExitIo, "no response from tankd on " + path + " within " +
                                     std::to_string(timeout.count() / 1000) + " s");
    case LineReader::Result::eof: throw ClientError(kExitIo, "tankd closed " + path + " without a response");
    default: throw ClientError(kExitIo, "interrupted");
  }
}

nlohmann::json request(const std::string& path, const nlohmann::json& request, std::chrono::milliseconds timeout) {
  const std::string line = request_line(path, request.dump(), timeout);
  nlohmann::json reply = nlohmann::json::parse(line, nullptr, false);
  if (reply.is_discarded() || !reply.is_object() || !reply.contains("ok") || !reply["ok"].is_boolean()) {
    throw ClientError(kExitIo, "malformed response from tankd: " + line.substr(0, 200));
  }
  return reply;
}

ClientError refusal(const nlohmann::json& reply) {
  const std::string error =
      reply.contains("error") && reply["error"].is_string() ? reply["error"].get<std::string>() : reply.dump();
  return ClientError(error.find("not authorized") != std::string::npos ? kExitNoPerm : kExitRefused,
                     "tankd: " + error);
}

nlohmann::json command(const std::string& path, const nlohmann::json& request, std::chrono::milliseconds timeout) {
  nlohmann::json reply = ipc::request(path, request, timeout);
  if (!reply["ok"].get<bool>()) throw refusal(reply);
  return reply;
}

}  // namespace tank::ipc
