// What the process tests share: a child process with its output in files, a
// config written from the shipped one, a connection to one of tankd's sockets,
// and a tankd on the sim driver with its sockets in a temporary directory.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "slurp.hpp"
#include "tank/ipc/client.hpp"
#include "tank/ipc/telemetry_fields.hpp"
#include "tank/ipc/unix_socket.hpp"
#include "temp_dir.hpp"

namespace tank::process_test {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;
using tank::sys::Fd;
using tank::test::TempDir;


using tank::test::slurp;

// A child process with its stdout/stderr in files.
struct Process {
  pid_t pid{-1};
  fs::path out;
  fs::path err;

  Process() = default;
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  Process(Process&& o) noexcept : pid(std::exchange(o.pid, -1)), out(std::move(o.out)), err(std::move(o.err)) {}
  Process& operator=(Process&& o) noexcept {
    std::swap(pid, o.pid);
    out = std::move(o.out);
    err = std::move(o.err);
    return *this;
  }

  static Process spawn(const std::vector<std::string>& argv, const fs::path& dir,
                       const std::map<std::string, std::string>& env = {}, uid_t run_as = 0) {
    Process p;
    p.out = dir / ("out-" + std::to_string(counter) + ".txt");
    p.err = dir / ("err-" + std::to_string(counter) + ".txt");
    ++counter;
    p.pid = ::fork();
    if (p.pid == 0) {
      const int o = ::open(p.out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int e = ::open(p.err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(o, 1);
      ::dup2(e, 2);
      ::unsetenv("NOTIFY_SOCKET");
      ::unsetenv("WATCHDOG_USEC");
      ::unsetenv("WATCHDOG_PID");
      for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
      if (run_as != 0 && (::setgid(run_as) != 0 || ::setuid(run_as) != 0)) ::_exit(126);
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
    return p;
  }

  // Exit code, or -1 on timeout (then the process is killed).
  int wait(std::chrono::milliseconds timeout = 10000ms) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      int status = 0;
      const pid_t r = ::waitpid(pid, &status, WNOHANG);
      if (r == pid) {
        pid = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(10ms);
    }
    kill(SIGKILL);
    ::waitpid(pid, nullptr, 0);
    pid = -1;
    return -1;
  }
  void kill(int sig) const {
    if (pid > 0) ::kill(pid, sig);
  }
  ~Process() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
  std::string stdout_text() const { return slurp(out); }
  std::string stderr_text() const { return slurp(err); }
  static inline int counter = 0;
};

inline int run(const std::vector<std::string>& argv, const fs::path& dir, std::string* err = nullptr,
        std::string* out = nullptr) {
  Process p = Process::spawn(argv, dir);
  const int rc = p.wait();
  if (err != nullptr) *err = p.stderr_text();
  if (out != nullptr) *out = p.stdout_text();
  return rc;
}

// Writes a config (the shipped one with `patch` merged in) into `dir`.
inline fs::path write_config(const fs::path& dir, const json& patch, const std::string& name = "tankd.json") {
  std::ifstream in(TANK_SOURCE_DIR "/config/tankd.json");
  json c = json::parse(in);
  c.merge_patch(patch);
  const fs::path p = dir / name;
  std::ofstream(p) << c.dump(2);
  return p;
}

// A copy of tankd in `dir` (made 0755) that another user can run: the build tree may be out of that user's
// reach (a clone in a home of mode 0700, Debian 12's default for new homes, or in /root).
inline fs::path tankd_for_another_user(const fs::path& dir) {
  const fs::path copy = dir / "tankd";
  fs::copy_file(TANKD_BINARY, copy, fs::copy_options::overwrite_existing);
  fs::permissions(copy, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                            fs::perms::others_read | fs::perms::others_exec);
  return copy;
}

inline bool wait_for_path(const fs::path& p, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (fs::exists(p)) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

// A connection to one of tankd's sockets, read with tank::ipc's client.
class Connection {
 public:
  explicit Connection(Fd fd) : client_(std::move(fd), "tankd's socket") {}
  explicit Connection(const fs::path& socket) : Connection(tank::ipc::connect_unix(socket.string())) {}
  int fd() const { return client_.fd(); }
  // Next line, or "" on EOF, timeout or a read error. The socket is looked at
  // even with a 0 ms timeout, so that collects what is already waiting.
  std::string next(std::chrono::milliseconds timeout = 3000ms) {
    std::string line;
    try {
      return client_.read_line(line, std::chrono::steady_clock::now() + timeout) ==
                     tank::ipc::LineReader::Result::line
                 ? line
                 : "";
    } catch (const tank::ipc::ClientError&) {
      return "";
    }
  }

 private:
  tank::ipc::Client client_;
};

inline json request(const fs::path& control_sock, const json& req) { return tank::ipc::request(control_sock.string(), req); }

// A running tankd on the sim driver with its sockets in a temp dir.
struct Daemon {
  TempDir dir;
  fs::path config;
  Process proc;
  fs::path telemetry() const { return dir.path() / "run" / "telemetry.sock"; }
  fs::path control() const { return dir.path() / "run" / "control.sock"; }

  explicit Daemon(const json& patch = json::object(), const std::map<std::string, std::string>& env = {}) {
    fs::create_directories(dir.path() / "run");
    config = write_config(dir.path(), patch);
    proc = Process::spawn({TANKD_BINARY, "--config", config.string(), "--runtime-dir", (dir.path() / "run").string()},
                          dir.path(), env);
    EXPECT_TRUE(wait_for_path(control(), 5000ms)) << proc.stderr_text();
    EXPECT_TRUE(wait_for_path(telemetry(), 5000ms));
  }
};

// The notify protocol: a datagram socket stands in for systemd.
class NotifySocket {
 public:
  explicit NotifySocket(const fs::path& path) : path_(path) {
    fd_ = Fd(::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0));
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    EXPECT_EQ(::bind(fd_.get(), reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  }
  // Messages received within `d`, with their arrival times.
  std::vector<std::pair<std::chrono::steady_clock::time_point, std::string>> collect(std::chrono::milliseconds d) {
    std::vector<std::pair<std::chrono::steady_clock::time_point, std::string>> got;
    const auto until = std::chrono::steady_clock::now() + d;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
      if (left.count() <= 0) break;
      pollfd p{fd_.get(), POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::recv(fd_.get(), buf, sizeof buf, 0);
      if (n > 0) got.emplace_back(std::chrono::steady_clock::now(), std::string(buf, static_cast<std::size_t>(n)));
    }
    return got;
  }

 private:
  fs::path path_;
  Fd fd_;
};

}  // namespace tank::process_test
