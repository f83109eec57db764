// What the telemetry server's tests share: a typical sample, an epoll pump,
// clients (connect, drain, a reader that checks the seqs) and fixed-size lines.
#pragma once

#include <gtest/gtest.h>
#include <sys/epoll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "tank/daemon/rt_types.hpp"
#include "tank/ipc/line_reader.hpp"
#include "tank/ipc/telemetry_json.hpp"
#include "tank/daemon/telemetry_server.hpp"
#include "tank/ipc/unix_socket.hpp"
#include "temp_dir.hpp"


namespace tank::test::telemetry_server {

using nlohmann::json;
using tank::ipc::encode_telemetry_line;
using tank::sys::Fd;
using tank::test::TempDir;
using tank::daemon::TelemetrySample;
using tank::daemon::TelemetryServer;
using tank::ipc::TimingSummary;

// A line's worth of sample: what the server carries does not matter here,
// only its size and its seq.
inline TelemetrySample typical_sample(std::uint64_t cycle) {
  TelemetrySample s;
  s.cycle = cycle;
  s.t_ns = 12'340'000'000 + static_cast<std::int64_t>(cycle) * 10'000'000;
  s.state = tank::control::SafetyState::running;
  s.level_m = 0.3987;
  s.setpoint_m = 0.4;
  s.driver = {cycle, cycle, 1, 2, 3, 4};
  return s;
}

inline const TimingSummary kTiming{21.5, 80.25, 140.0, 12.0};

// ------------------------------------------------------------------ server

class Epoll {
 public:
  Epoll() : fd_(::epoll_create1(EPOLL_CLOEXEC)) {
    if (!fd_) throw std::system_error(errno, std::generic_category(), "epoll_create1");
  }
  int get() const { return fd_.get(); }

  // One epoll_wait; every event goes to the server. Returns the event count.
  int pump(TelemetryServer& server, int timeout_ms = 0) {
    epoll_event evs[64];
    const int n = ::epoll_wait(fd_.get(), evs, 64, timeout_ms);
    // An fd may be gone already (removed earlier in the batch): ignored.
    for (int i = 0; i < n; ++i) server.handle_event(evs[i].data.fd, evs[i].events);
    return n;
  }

 private:
  Fd fd_;
};

inline Fd connect_client(const std::string& path) {
  Fd fd = tank::ipc::connect_unix(path);
  tank::ipc::set_nonblocking(fd.get());
  return fd;
}

// Reads everything available now. Returns false at end of stream.
inline bool drain(int fd, std::string& acc) {
  char buf[65536];
  for (;;) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n > 0) {
      acc.append(buf, static_cast<std::size_t>(n));
      continue;
    }
    if (n == 0) return false;
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) return true;
    return false;  // ECONNRESET
  }
}

// A reading client: checks that the seqs it sees are 0, 1, 2, ... exactly.
struct Reader {
  Fd fd;
  tank::ipc::LineReader in{-1, 1U << 20};
  std::uint64_t next_seq{0};
  std::uint64_t bytes{0};
  std::size_t lines{0};
  std::size_t bad{0};  // out-of-order seqs or unparsable lines
  bool eof{false};

  void connect(const std::string& path) {
    fd = connect_client(path);
    in.reset(fd.get());
  }

  // Reads everything available now, then checks each whole line.
  void poll() {
    if (eof) return;
    for (;;) {
      const ssize_t n = in.fill();
      if (n > 0) {
        bytes += static_cast<std::uint64_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      eof = n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK);  // ECONNRESET
      break;
    }
    std::string_view line;
    for (auto r = in.take(line); r != tank::ipc::LineReader::Result::none; r = in.take(line)) {
      const json j = r == tank::ipc::LineReader::Result::line ? json::parse(line, nullptr, false) : json();
      if (j.is_discarded() || !j.contains("seq") || j["seq"] != next_seq) {
        ++bad;
        if (bad < 5) ADD_FAILURE() << "expected seq " << next_seq << ", got " << line.substr(0, 80);
      }
      next_seq = (j.is_object() && j.contains("seq") ? j["seq"].get<std::uint64_t>() : next_seq) + 1;
      ++lines;
    }
  }
};

// Fixed-size lines, so whether one fits does not depend on its length.
inline std::string fixed_line(std::uint64_t seq) {
  std::string s = "{\"seq\":" + std::to_string(seq) + ",\"pad\":\"";
  s.append(400 - s.size() - 3, 'x');
  s += "\"}\n";
  return s;
}

}  // namespace tank::test::telemetry_server
