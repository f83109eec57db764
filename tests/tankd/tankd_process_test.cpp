// tankd and tankctl as processes: command line, exit codes, signals, the
// systemd notify protocol, telemetry to many clients, SIGHUP reload.
#include <fcntl.h>
#include <grp.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tank/ipc/client.hpp"
#include "tank/ipc/telemetry_fields.hpp"
#include "tank/ipc/unix_socket.hpp"
#include "temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;
using tank::sys::Fd;
using tank::test::TempDir;


std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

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

int run(const std::vector<std::string>& argv, const fs::path& dir, std::string* err = nullptr,
        std::string* out = nullptr) {
  Process p = Process::spawn(argv, dir);
  const int rc = p.wait();
  if (err != nullptr) *err = p.stderr_text();
  if (out != nullptr) *out = p.stdout_text();
  return rc;
}

// Writes a config (the shipped one with `patch` merged in) into `dir`.
fs::path write_config(const fs::path& dir, const json& patch, const std::string& name = "tankd.json") {
  std::ifstream in(TANK_SOURCE_DIR "/config/tankd.json");
  json c = json::parse(in);
  c.merge_patch(patch);
  const fs::path p = dir / name;
  std::ofstream(p) << c.dump(2);
  return p;
}

bool wait_for_path(const fs::path& p, std::chrono::milliseconds timeout) {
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

json request(const fs::path& control_sock, const json& req) { return tank::ipc::request(control_sock.string(), req); }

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

TEST(TankdCli, HelpVersionAndUsageErrors) {
  TempDir d;
  std::string out;
  std::string err;
  EXPECT_EQ(run({TANKD_BINARY, "--help"}, d.path(), &err, &out), 0);
  EXPECT_NE(out.find("--check-config"), std::string::npos);
  EXPECT_EQ(run({TANKD_BINARY, "--version"}, d.path(), &err, &out), 0);
  EXPECT_NE(out.find("tankd " TANK_VERSION), std::string::npos);
  EXPECT_EQ(run({TANKD_BINARY, "--no-such-flag"}, d.path(), &err), 2);
  EXPECT_NE(err.find("--no-such-flag"), std::string::npos) << err;
  EXPECT_EQ(run({TANKD_BINARY, "--duration", "-3"}, d.path(), &err), 2);
}

TEST(TankdCli, CheckConfigAcceptsTheShippedFileAndRejectsBadOnesWithTheirKeyPath) {
  TempDir d;
  std::string err;
  EXPECT_EQ(run({TANKD_BINARY, "--check-config", "--config", TANK_SOURCE_DIR "/config/tankd.json"}, d.path(), &err), 0)
      << err;
  const fs::path bad = write_config(d.path(), {{"loop", {{"period_ms", 0.1}}}, {"safety", {{"sensor_timeoutms", 5}}}});
  EXPECT_EQ(run({TANKD_BINARY, "--check-config", "--config", bad.string()}, d.path(), &err), 78);
  EXPECT_NE(err.find("loop.period_ms must be in [1, 1000], got 0.1"), std::string::npos) << err;
  EXPECT_NE(err.find("safety.sensor_timeoutms is not a known key (did you mean sensor_timeout_ms?)"),
            std::string::npos)
      << err;
  const fs::path bad_scenario = write_config(d.path(), {{"sim", {{"scenario", "nowhere.json"}}}}, "scn.json");
  EXPECT_EQ(run({TANKD_BINARY, "--check-config", "--config", bad_scenario.string()}, d.path(), &err), 78);
  EXPECT_NE(err.find("nowhere.json"), std::string::npos) << err;
  EXPECT_EQ(run({TANKD_BINARY, "--check-config", "--config", (d.path() / "missing.json").string()}, d.path(), &err), 78);
  EXPECT_NE(err.find("missing.json: cannot open"), std::string::npos) << err;
}

TEST(TankdCli, AnUnavailableDriverExitsWith69) {
  TempDir d;
  const fs::path cfg = write_config(d.path(), {{"driver", {{"type", "socketcan"}}}});
  std::string err;
  EXPECT_EQ(run({TANKD_BINARY, "--config", cfg.string(), "--runtime-dir", d.path().string()}, d.path(), &err), 69) << err;
}

TEST(TankdCli, DurationRunsThenStopsCleanly) {
  TempDir d;
  std::string err;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(run({TANKD_BINARY, "--config", TANK_SOURCE_DIR "/config/tankd.json", "--runtime-dir", d.path().string(),
                 "--duration", "1"},
                d.path(), &err),
            0)
      << err;
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 1000ms);
  EXPECT_FALSE(fs::exists(d.path() / "control.sock")) << "sockets are removed at exit";
}

TEST(TankdCli, StatsOutHoldsTheWholeLatencyDistributionAndAnUncreatableFileExits73) {
  TempDir d;
  const fs::path cfg = write_config(d.path(), {{"loop", {{"period_ms", 1}}}});
  const fs::path stats = d.path() / "stats.json";
  std::string err;
  ASSERT_EQ(run({TANKD_BINARY, "--config", cfg.string(), "--runtime-dir", d.path().string(), "--duration", "1",
                 "--stats-out", stats.string()},
                d.path(), &err),
            0)
      << err;
  const json j = json::parse(slurp(stats));
  const auto cycles = j.at("cycles").get<std::uint64_t>();
  EXPECT_GT(cycles, 500U);
  for (const char* h : {"latency", "compute"}) {
    // Every cycle is in the histogram once, in 1 us bins, the largest no larger than max_ns.
    std::uint64_t sum = 0;
    std::int64_t top_us = -1;
    for (const auto& b : j.at(h).at("bins")) {
      EXPECT_GT(b.at(0).get<std::int64_t>(), top_us) << "bins ascend";
      top_us = b.at(0).get<std::int64_t>();
      sum += b.at(1).get<std::uint64_t>();
    }
    EXPECT_EQ(sum, cycles) << h;
    EXPECT_EQ(j.at(h).at("count").get<std::uint64_t>(), cycles) << h;
    EXPECT_EQ(j.at(h).at("bin_us"), 1) << h;
    EXPECT_GE(j.at(h).at("max_ns").get<std::int64_t>(), std::min<std::int64_t>(top_us, 20000) * 1000) << h;
  }
  EXPECT_TRUE(j.at("overruns").is_number_unsigned());
  EXPECT_TRUE(j.at("telemetry").contains("lines_published"));

  EXPECT_EQ(run({TANKD_BINARY, "--config", cfg.string(), "--runtime-dir", d.path().string(), "--duration", "1",
                 "--stats-out", (d.path() / "no-such-dir" / "stats.json").string()},
                d.path(), &err),
            73);
  EXPECT_NE(err.find("--stats-out"), std::string::npos) << err;
  EXPECT_NE(err.find("cannot create the file"), std::string::npos) << err;
}

TEST(Tankd, SigtermMakesFlowZeroTheLastCommand) {
  Daemon dm;
  Connection tel(dm.telemetry());
  // wait until the pump runs
  bool pumping = false;
  for (int i = 0; i < 300 && !pumping; ++i) {
    const std::string l = tel.next();
    ASSERT_FALSE(l.empty());
    const json j = json::parse(l);
    pumping = j["state"] == "running" && j["flow_m3_s"].get<double>() > 0.0;
  }
  ASSERT_TRUE(pumping);
  dm.proc.kill(SIGTERM);
  json last;
  for (std::string l = tel.next(); !l.empty(); l = tel.next()) last = json::parse(l);
  EXPECT_EQ(dm.proc.wait(), 0) << dm.proc.stderr_text();
  ASSERT_FALSE(last.is_null());
  EXPECT_EQ(last["state"], "stopped");
  EXPECT_EQ(last["flow_m3_s"].get<double>(), 0.0);
  EXPECT_NE(dm.proc.stderr_text().find("last pump command flow 0"), std::string::npos);
}

// "seq" of a telemetry line, which the encoder writes right after the
// version: {"v":V,"seq":N,...}.
std::int64_t seq_of(const std::string& line) {
  const std::string prefix = "{\"v\":" + std::to_string(tank::ipc::kTelemetrySchemaVersion) + ",\"seq\":";
  if (line.compare(0, prefix.size(), prefix) != 0) return -1;
  return std::strtoll(line.c_str() + prefix.size(), nullptr, 10);
}

TEST(Tankd, TwentyTelemetryClientsWithOneStalledAndOneSendingGarbage) {
  // GIVEN tankd at 10 ms publishing every cycle, 18 reading clients, one that
  // never reads and one that sends garbage
  Daemon dm(json{{"telemetry", {{"rate_hz", 100}, {"client_buffer_bytes", 16384}}}});
  std::vector<Connection> readers;
  for (int i = 0; i < 18; ++i) readers.emplace_back(dm.telemetry());
  Fd stalled = tank::ipc::connect_unix(dm.telemetry().string());
  Fd garbage = tank::ipc::connect_unix(dm.telemetry().string());
  std::vector<std::int64_t> last_seq(readers.size(), -1);
  std::vector<int> gaps(readers.size(), 0);
  double first_overruns = -1;
  double last_overruns = -1;
  // WHEN they run for 3 s
  const auto until = std::chrono::steady_clock::now() + 3000ms;
  while (std::chrono::steady_clock::now() < until) {
    const std::string junk = "{\"cmd\": \"set_setpoint\", \"value\": 9}\n\x01\x02garbage\n";
    [[maybe_unused]] const ssize_t w = ::send(garbage.get(), junk.data(), junk.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    for (std::size_t i = 0; i < readers.size(); ++i) {
      for (std::string l = readers[i].next(1ms); !l.empty(); l = readers[i].next(0ms)) {
        // Only client 0's lines are parsed whole (it sees every line, as its
        // gap count checks); the others read "seq" from the line's start. This
        // one thread keeps up with 18 clients at 100 Hz even when the test is
        // instrumented by a sanitizer, where 1800 full parses a second do not.
        const auto seq = i == 0 ? json::parse(l)["seq"].get<std::int64_t>() : seq_of(l);
        if (last_seq[i] >= 0 && seq != last_seq[i] + 1) ++gaps[i];
        last_seq[i] = seq;
        if (i != 0) continue;
        const double ov = json::parse(l)["timing"]["overruns"].get<double>();
        if (first_overruns < 0) first_overruns = ov;
        last_overruns = ov;
      }
    }
  }
  // THEN every reading client saw every seq in order. Whether the loop kept
  // its deadlines meanwhile is a performance figure, not a behaviour: this VM's
  // host stalls of ~100 ms overrun any 3 s window now and then, so overruns
  // with and without clients are measured by make bench-telemetry instead
  // (docs/performance.md), and only reported here.
  for (std::size_t i = 0; i < readers.size(); ++i) {
    EXPECT_EQ(gaps[i], 0) << "client " << i;
    EXPECT_GT(last_seq[i], 200) << "client " << i;
  }
  std::printf("[ overruns ] %.0f during the 3 s\n", last_overruns - first_overruns);
  const json st = request(dm.control(), {{"cmd", "status"}});
  ASSERT_TRUE(st["ok"].get<bool>()) << st.dump();
  EXPECT_EQ(st["status"]["state"], "running");
  std::printf("[ telemetry ] %s\n", st["status"]["telemetry"].dump().c_str());
  EXPECT_EQ(st["status"]["setpoint_m"].get<double>(), 0.4) << "garbage on the telemetry socket changed nothing";
}

TEST(Tankd, SighupAppliesAValidConfigAndKeepsTheRunningOneWhenInvalid) {
  Daemon dm;
  Connection tel(dm.telemetry());
  auto wait_xref = [&](double want) {
    for (int i = 0; i < 400; ++i) {
      const std::string l = tel.next();
      if (l.empty()) return false;
      if (json::parse(l)["setpoint_m"].get<double>() == want) return true;
    }
    return false;
  };
  ASSERT_TRUE(wait_xref(0.4));
  write_config(dm.dir.path(), {{"control", {{"setpoint_m", 0.3}, {"mode", "nominal"}}}});
  dm.proc.kill(SIGHUP);
  EXPECT_TRUE(wait_xref(0.3));
  // An invalid file: rejected, logged, the running config stays.
  std::ofstream(dm.config) << R"({"control": {"setpoint_m": "high"}})";
  dm.proc.kill(SIGHUP);
  std::this_thread::sleep_for(300ms);
  const json st = request(dm.control(), {{"cmd", "status"}});
  EXPECT_EQ(st["status"]["setpoint_m"].get<double>(), 0.3);
  EXPECT_EQ(st["status"]["mode"], "nominal");
  dm.proc.kill(SIGTERM);
  EXPECT_EQ(dm.proc.wait(), 0);
  const std::string log = dm.proc.stderr_text();
  EXPECT_NE(log.find("reload rejected: control.setpoint_m must be a number, got \"high\""), std::string::npos) << log;
}

TEST(Tankd, CommandsOverTheSocketChangeTheLoop) {
  Daemon dm;
  json r = request(dm.control(), {{"cmd", "set_setpoint"}, {"value", 0.35}});
  EXPECT_TRUE(r["ok"].get<bool>()) << r.dump();
  r = request(dm.control(), {{"cmd", "set_setpoint"}, {"value", 0.9}});
  EXPECT_FALSE(r["ok"].get<bool>());
  r = request(dm.control(), {{"cmd", "inject_fault"}, {"fault", {{"type", "leak"}, {"area_m2", 1e-5}}}});
  EXPECT_TRUE(r["ok"].get<bool>()) << r.dump();
  Connection tel(dm.telemetry());
  bool seen = false;
  for (int i = 0; i < 300 && !seen; ++i) {
    const json j = json::parse(tel.next());
    seen = j["setpoint_m"].get<double>() == 0.35 && j["faults"].dump().find("leak") != std::string::npos;
  }
  EXPECT_TRUE(seen);
}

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

int count_containing(const std::vector<std::pair<std::chrono::steady_clock::time_point, std::string>>& m,
                     const std::string& what) {
  int n = 0;
  for (const auto& [t, s] : m) n += s.find(what) != std::string::npos ? 1 : 0;
  return n;
}

TEST(TankdNotify, ReadyWatchdogOnlyWhileTheLoopProgressesAndStopping) {
  TempDir nd;
  const fs::path sock = nd.path() / "notify.sock";
  NotifySocket ns(sock);
  // WATCHDOG_USEC = 200 ms: tankd pings every 100 ms.
  Daemon dm(json{{"loop", {{"test_hooks", true}}}}, {{"NOTIFY_SOCKET", sock.string()}, {"WATCHDOG_USEC", "200000"}});
  auto first = ns.collect(1000ms);
  EXPECT_EQ(count_containing(first, "READY=1"), 1);
  EXPECT_GE(count_containing(first, "WATCHDOG=1"), 5);
  // WHEN the RT loop stalls for 1 s (test hook)
  const json r = request(dm.control(), {{"cmd", "stall_loop"}, {"seconds", 1.0}});
  ASSERT_TRUE(r["ok"].get<bool>()) << r.dump();
  const auto stall_start = std::chrono::steady_clock::now();
  auto during = ns.collect(900ms);
  // THEN no watchdog ping while it is stuck (one may still arrive in the first 100 ms)
  int late_pings = 0;
  for (const auto& [t, s] : during) {
    if (s.find("WATCHDOG=1") != std::string::npos && t - stall_start > 250ms) ++late_pings;
  }
  EXPECT_EQ(late_pings, 0);
  // AND the pings resume when it recovers
  auto after = ns.collect(800ms);
  EXPECT_GE(count_containing(after, "WATCHDOG=1"), 3);
  dm.proc.kill(SIGTERM);
  auto last = ns.collect(1000ms);
  EXPECT_EQ(count_containing(last, "STOPPING=1"), 1);
  EXPECT_EQ(dm.proc.wait(), 0) << dm.proc.stderr_text();
}

TEST(Tankd, RefusedRealTimeSchedulingIsSaidLoudlyAndPublishedAsRtFalse) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to drop to an unprivileged user";
  // GIVEN tankd as an unprivileged user (nobody): no SCHED_FIFO, no mlockall
  TempDir d;
  fs::permissions(d.path(), fs::perms::all);
  const fs::path cfg = write_config(d.path(), json::object());
  fs::permissions(cfg, fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  Process p = Process::spawn({TANKD_BINARY, "--config", cfg.string(), "--runtime-dir", d.path().string()}, d.path(), {},
                             65534);
  ASSERT_TRUE(wait_for_path(d.path() / "telemetry.sock", 5000ms)) << p.stderr_text();
  // THEN it runs, publishes "rt": false, and said so once on stderr
  Connection tel(d.path() / "telemetry.sock");
  const std::string line = tel.next();
  ASSERT_FALSE(line.empty());
  EXPECT_EQ(json::parse(line)["rt"], false);
  p.kill(SIGTERM);
  EXPECT_EQ(p.wait(), 0);
  const std::string log = p.stderr_text();
  const auto first = log.find("WITHOUT REAL-TIME SCHEDULING");
  ASSERT_NE(first, std::string::npos) << log;
  EXPECT_EQ(log.find("WITHOUT REAL-TIME SCHEDULING", first + 1), std::string::npos) << "said once";
}

// Runs `body` in a forked child as uid/gid (no supplementary groups) and
// returns its exit code; `body` returns the code.
template <typename F>
int run_as(uid_t uid, gid_t gid, F body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::setgroups(0, nullptr) != 0 || ::setgid(gid) != 0 || ::setuid(uid) != 0) ::_exit(126);
    ::_exit(body());
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Client outcomes reported as exit codes from run_as().
constexpr int kConnected = 0;
constexpr int kAccessDenied = 10;
constexpr int kOtherError = 11;
constexpr int kNoLine = 12;
constexpr int kRefused = 13;

int connect_as_child(const fs::path& sock, Fd& fd) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", sock.c_str());
  fd = Fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
  if (::connect(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0) return kConnected;
  return errno == EACCES ? kAccessDenied : kOtherError;
}

// Connects to telemetry and reads one JSON line.
int read_telemetry_as(uid_t uid, gid_t gid, const fs::path& sock) {
  return run_as(uid, gid, [&] {
    Fd fd;
    if (const int rc = connect_as_child(sock, fd); rc != kConnected) return rc;
    Connection r(std::move(fd));
    const std::string line = r.next();
    return !line.empty() && json::accept(line) ? kConnected : kNoLine;
  });
}

// Connects to the control socket and asks for the status.
int status_as(uid_t uid, gid_t gid, const fs::path& sock) {
  return run_as(uid, gid, [&] {
    Fd fd;
    if (const int rc = connect_as_child(sock, fd); rc != kConnected) return rc;
    Connection r(std::move(fd));
    const std::string req = "{\"cmd\":\"status\"}\n";
    if (::write(r.fd(), req.data(), req.size()) != static_cast<ssize_t>(req.size())) return kOtherError;
    const std::string line = r.next();
    if (line.empty() || !json::accept(line)) return kNoLine;
    return json::parse(line).value("ok", false) ? kConnected : kRefused;
  });
}

TEST(Tankd, UnderTheServiceUmaskEveryoneReadsTelemetryButOnlyItsGroupAndRootSendCommands) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to run tankd and its clients as other users";
  // GIVEN tankd as the service runs it: its own user and group (here nobody,
  // 65534), UMask=0077, a runtime directory of mode 0755 that it owns
  constexpr uid_t kDaemonUid = 65534;
  constexpr gid_t kDaemonGid = 65534;
  TempDir d;
  fs::permissions(d.path(), fs::perms::all);
  const fs::path run_dir = d.path() / "run";
  fs::create_directory(run_dir);
  ASSERT_EQ(::chown(run_dir.c_str(), kDaemonUid, kDaemonGid), 0);
  ASSERT_EQ(::chmod(run_dir.c_str(), 0755), 0);
  const fs::path cfg = write_config(d.path(), json::object());
  const mode_t saved_umask = ::umask(0077);
  Process p = Process::spawn({TANKD_BINARY, "--config", cfg.string(), "--runtime-dir", run_dir.string()}, d.path(), {},
                             kDaemonUid);
  ::umask(saved_umask);
  ASSERT_TRUE(wait_for_path(run_dir / "control.sock", 5000ms)) << p.stderr_text();
  ASSERT_TRUE(wait_for_path(run_dir / "telemetry.sock", 5000ms)) << p.stderr_text();
  // THEN the sockets have their modes despite the umask, in the daemon's group
  struct stat tel {};
  struct stat ctl {};
  ASSERT_EQ(::stat((run_dir / "telemetry.sock").c_str(), &tel), 0);
  ASSERT_EQ(::stat((run_dir / "control.sock").c_str(), &ctl), 0);
  EXPECT_EQ(tel.st_mode & 07777, 0666U);
  EXPECT_EQ(ctl.st_mode & 07777, 0660U);
  EXPECT_EQ(ctl.st_gid, kDaemonGid);
  // AND a user outside the group reads telemetry but cannot reach the control socket
  constexpr uid_t kOther = 54321;
  EXPECT_EQ(read_telemetry_as(kOther, kOther, run_dir / "telemetry.sock"), kConnected);
  EXPECT_EQ(status_as(kOther, kOther, run_dir / "control.sock"), kAccessDenied);
  // AND a member of the daemon's group (its primary group here) and root may command
  EXPECT_EQ(status_as(54322, kDaemonGid, run_dir / "control.sock"), kConnected);
  EXPECT_EQ(status_as(0, 0, run_dir / "control.sock"), kConnected);
  p.kill(SIGTERM);
  EXPECT_EQ(p.wait(), 0) << p.stderr_text();
}

TEST(Tankctl, DbcForTheDefaultConfigIsTheShippedFileAndFollowsConfiguredIds) {
  TempDir d;
  std::string out;
  std::string err;
  ASSERT_EQ(run({TANKCTL_BINARY, "dbc", "--config", TANK_SOURCE_DIR "/config/tankd.json"}, d.path(), &err, &out), 0) << err;
  EXPECT_EQ(out, slurp(TANK_SOURCE_DIR "/config/tank.dbc"));
  const fs::path cfg = write_config(d.path(), {{"driver", {{"socketcan", {{"level_sensor_id", 0x120}}}}}});
  ASSERT_EQ(run({TANKCTL_BINARY, "dbc", "--config", cfg.string()}, d.path(), &err, &out), 0) << err;
  EXPECT_NE(out.find("BO_ 288 LevelSensor"), std::string::npos) << out;
  const fs::path bad = write_config(d.path(), {{"driver", {{"socketcan", {{"level_sensor_id", 4096}}}}}}, "bad.json");
  EXPECT_EQ(run({TANKCTL_BINARY, "dbc", "--config", bad.string()}, d.path(), &err, &out), 78);
  EXPECT_NE(err.find("driver.socketcan.level_sensor_id must be in [0, 2047], got 4096"), std::string::npos) << err;
}

TEST(Tankctl, ReportsStatusSetsSetpointAndSaysWhenTheDaemonIsNotRunning) {
  Daemon dm;
  std::string out;
  std::string err;
  const std::string run_dir = (dm.dir.path() / "run").string();
  Process p = Process::spawn({TANKCTL_BINARY, "status"}, dm.dir.path(), {{"TANKD_RUNTIME_DIR", run_dir}});
  EXPECT_EQ(p.wait(), 0) << p.stderr_text();
  EXPECT_NE(p.stdout_text().find("state     "), std::string::npos) << p.stdout_text();
  Process s = Process::spawn({TANKCTL_BINARY, "setpoint", "0.9"}, dm.dir.path(), {{"TANKD_RUNTIME_DIR", run_dir}});
  EXPECT_EQ(s.wait(), 1);
  EXPECT_NE(s.stderr_text().find("value must be in [0.05, 0.55], got 0.9"), std::string::npos)
      << s.stderr_text() << s.stdout_text();
  const fs::path rec = dm.dir.path() / "rec.ndjson";
  Process r = Process::spawn({TANKCTL_BINARY, "record", rec.string(), "--duration", "1"}, dm.dir.path(),
                             {{"TANKD_RUNTIME_DIR", run_dir}});
  EXPECT_EQ(r.wait(), 0) << r.stderr_text();
  std::ifstream in(rec);
  int lines = 0;
  for (std::string l; std::getline(in, l);) {
    EXPECT_TRUE(json::accept(l)) << l;
    ++lines;
  }
  EXPECT_GT(lines, 50);
  TempDir nobody;
  Process n = Process::spawn({TANKCTL_BINARY, "status"}, nobody.path(), {{"TANKD_RUNTIME_DIR", nobody.path().string()}});
  EXPECT_EQ(n.wait(), 69);
  EXPECT_NE(n.stderr_text().find("is tankd running?"), std::string::npos) << n.stderr_text();
}


// ------------------------------------------------- operating: CLI conventions

struct Binary {
  const char* path;
  const char* name;
};
const Binary kBinaries[] = {{TANKD_BINARY, "tankd"},
                            {TANKCTL_BINARY, "tankctl"},
                            {TANK_SIM_BINARY, "tank-sim"},
                            {TANK_PLANT_BINARY, "tank-plant"},
                            {TANK_MONITOR_BINARY, "tank-monitor"}};

TEST(Cli, EveryBinaryHasHelpAndVersionAndNamesAnUnknownOption) {
  TempDir d;
  for (const Binary& b : kBinaries) {
    std::string out;
    std::string err;
    EXPECT_EQ(run({b.path, "--help"}, d.path(), &err, &out), 0) << b.name;
    EXPECT_NE(out.find("--version"), std::string::npos) << b.name << ": " << out;
    EXPECT_EQ(err, "") << b.name;
    EXPECT_EQ(run({b.path, "--version"}, d.path(), &err, &out), 0) << b.name;
    EXPECT_EQ(out, std::string(b.name) + " " TANK_VERSION "\n");
    EXPECT_EQ(run({b.path, "--frobnicate"}, d.path(), &err, &out), 2) << b.name;
    EXPECT_NE(err.find(std::string(b.name) + ": unknown option '--frobnicate' (options: --help, --version"),
              std::string::npos)
        << b.name << ": " << err;
    EXPECT_NE(err.find(std::string("Try '") + b.name + " --help'."), std::string::npos) << err;
    EXPECT_EQ(out, "") << b.name;
  }
}

// tank-sim --out-every: the CSV keeps every N-th step, the first included,
// and the metrics line is the one of the full-resolution run.
TEST(TankSim, OutEveryThinsTheCsvButNotTheMetrics) {
  TempDir d;
  const fs::path scenario = d.path() / "short.json";
  std::ofstream(scenario) << R"({"name": "short", "duration_s": 2.0})";
  auto csv_rows = [](const fs::path& p, std::string* second_t) {
    std::ifstream in(p);
    std::string line;
    int n = -1;  // the header
    while (std::getline(in, line)) {
      if (++n == 2) *second_t = line.substr(0, line.find(','));
    }
    return n;
  };
  std::string full_out;
  std::string thin_out;
  std::string err;
  ASSERT_EQ(run({TANK_SIM_BINARY, "--config", TANK_SOURCE_DIR "/config/tankd.json", "--scenario", scenario.string(),
                 "--out", (d.path() / "full.csv").string()},
                d.path(), &err, &full_out),
            0)
      << err;
  ASSERT_EQ(run({TANK_SIM_BINARY, "--config", TANK_SOURCE_DIR "/config/tankd.json", "--scenario", scenario.string(),
                 "--out", (d.path() / "thin.csv").string(), "--out-every", "10"},
                d.path(), &err, &thin_out),
            0)
      << err;
  std::string full_t;
  std::string thin_t;
  EXPECT_EQ(csv_rows(d.path() / "full.csv", &full_t), 2000);  // 2 s at sim.step_s = 1 ms
  EXPECT_EQ(csv_rows(d.path() / "thin.csv", &thin_t), 200);
  EXPECT_EQ(std::stod(thin_t), 10 * std::stod(full_t)) << "the second row is step 10";
  auto metrics = [](std::string s) {
    auto j = nlohmann::json::parse(s);
    j.erase("wall_s");  // the only figure that is not the run's
    return j;
  };
  EXPECT_EQ(metrics(thin_out), metrics(full_out));
  EXPECT_EQ(run({TANK_SIM_BINARY, "--config", TANK_SOURCE_DIR "/config/tankd.json", "--out-every", "0"}, d.path(),
                &err),
            2);
  EXPECT_NE(err.find("--out-every"), std::string::npos) << err;
}

TEST(Cli, TankctlNamesAnUnknownCommandAndTheValidOnes) {
  TempDir d;
  std::string out;
  std::string err;
  EXPECT_EQ(run({TANKCTL_BINARY, "frobnicate"}, d.path(), &err, &out), 2);
  EXPECT_EQ(err,
            "tankctl: unknown command 'frobnicate' (commands: status, reload, watch, record, setpoint, mode, "
            "inject-fault, clear-faults, dbc)\nTry 'tankctl --help'.\n");
  EXPECT_EQ(run({TANKCTL_BINARY}, d.path(), &err, &out), 2);
  EXPECT_NE(err.find("tankctl: a command is required (commands: status, reload,"), std::string::npos) << err;
  EXPECT_EQ(run({TANKCTL_BINARY, "watch", "--frob"}, d.path(), &err, &out), 2);
  EXPECT_NE(err.find("tankctl watch: unknown option '--frob' (options of watch: --help, --every, --json, --color; "
                     "global options:"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("Try 'tankctl watch --help'."), std::string::npos) << err;
  EXPECT_EQ(run({TANKCTL_BINARY, "status", "--help"}, d.path(), &err, &out), 0);
  EXPECT_NE(out.find("--json"), std::string::npos) << out;
  EXPECT_EQ(run({TANKCTL_BINARY, "--help-all"}, d.path(), &err, &out), 0);
  EXPECT_NE(out.find("--color"), std::string::npos) << out;
  EXPECT_EQ(run({TANKCTL_BINARY, "watch", "--color", "pink"}, d.path(), &err, &out), 2);
  EXPECT_EQ(run({TANKCTL_BINARY, "record", "-", "--duration", "0"}, d.path(), &err, &out), 2);
  EXPECT_NE(err.find("must be a number of seconds > 0, got 0"), std::string::npos) << err;
}

// ------------------------------------------------------ operating: tankctl

TEST(Tankctl, StatusPrintsASummaryAndJsonPrintsTheObject) {
  Daemon dm;
  const std::map<std::string, std::string> env{{"TANKD_RUNTIME_DIR", (dm.dir.path() / "run").string()}};
  std::this_thread::sleep_for(300ms);
  Process p = Process::spawn({TANKCTL_BINARY, "status"}, dm.dir.path(), env);
  ASSERT_EQ(p.wait(), 0) << p.stderr_text();
  const std::string out = p.stdout_text();
  for (const char* want : {"state     running\n", "mode      active_ftc\n", "level     ", " mm   setpoint 400.0 mm\n",
                           "flow      ", " L/min\n", "fault     none detected; estimate ", " mm/s\n", "latency   p50 ",
                           "uptime    ", "rt        ", "driver    sim\n", "config    "}) {
    EXPECT_NE(out.find(want), std::string::npos) << "missing '" << want << "' in:\n" << out;
  }
  Process j = Process::spawn({TANKCTL_BINARY, "status", "--json"}, dm.dir.path(), env);
  ASSERT_EQ(j.wait(), 0) << j.stderr_text();
  const json st = json::parse(j.stdout_text());
  EXPECT_EQ(st["v"], tank::ipc::kTelemetrySchemaVersion);
  EXPECT_EQ(st["state"], "running");
  EXPECT_EQ(st["setpoint_m"].get<double>(), 0.4);
  EXPECT_TRUE(st.contains("uptime_s"));
  dm.proc.kill(SIGTERM);
  EXPECT_EQ(dm.proc.wait(), 0);
}

TEST(Tankctl, ReloadPrintsWhatChangedAndFailsWithEveryProblemOnARejectedFile) {
  TempDir nd;
  const fs::path sock = nd.path() / "notify.sock";
  NotifySocket ns(sock);
  Daemon dm(json::object(), {{"NOTIFY_SOCKET", sock.string()}});
  const std::map<std::string, std::string> env{{"TANKD_RUNTIME_DIR", (dm.dir.path() / "run").string()}};
  ns.collect(500ms);
  // A valid edit: one reloadable key, one that needs a restart.
  write_config(dm.dir.path(), {{"control", {{"setpoint_m", 0.3}}}, {"loop", {{"period_ms", 5}}}});
  Process ok = Process::spawn({TANKCTL_BINARY, "reload"}, dm.dir.path(), env);
  ASSERT_EQ(ok.wait(), 0) << ok.stderr_text();
  EXPECT_EQ(ok.stdout_text(), "reload applied from " + dm.config.string() +
                                  "\nchanged now:\n  control.setpoint_m: 0.4 -> 0.3\n"
                                  "changed in the file, but take effect only after 'systemctl restart tankd':\n"
                                  "  loop.period_ms: 10.0 -> 5.0\n");
  const auto notified = ns.collect(300ms);
  ASSERT_GE(notified.size(), 2U);
  EXPECT_NE(notified[0].second.find("RELOADING=1\nMONOTONIC_USEC="), std::string::npos) << notified[0].second;
  EXPECT_NE(notified[1].second.find("READY=1"), std::string::npos) << notified[1].second;
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(request(dm.control(), {{"cmd", "status"}})["status"]["setpoint_m"].get<double>(), 0.3);
  // An unchanged file.
  Process same = Process::spawn({TANKCTL_BINARY, "reload"}, dm.dir.path(), env);
  ASSERT_EQ(same.wait(), 0) << same.stderr_text();
  EXPECT_EQ(same.stdout_text(), "reload applied from " + dm.config.string() +
                                    "\nchanged in the file, but take effect only after 'systemctl restart tankd':\n"
                                    "  loop.period_ms: 10.0 -> 5.0\n")
      << "the running period is still 10 ms";
  // An invalid file: exit 1, every problem, the running configuration stays.
  std::ofstream(dm.config) << R"({"control": {"setpoint_m": "high"}, "loop": {"period_ms": 0}})";
  Process bad = Process::spawn({TANKCTL_BINARY, "reload"}, dm.dir.path(), env);
  EXPECT_EQ(bad.wait(), 1);
  const std::string err = bad.stderr_text();
  EXPECT_NE(err.find("tankctl: reload rejected: " + dm.config.string() +
                     " is invalid; tankd keeps the running configuration:\n"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("\n  control.setpoint_m must be a number, got \"high\"\n"), std::string::npos) << err;
  EXPECT_NE(err.find("\n  loop.period_ms must be"), std::string::npos) << err;
  EXPECT_EQ(bad.stdout_text(), "");
  EXPECT_EQ(request(dm.control(), {{"cmd", "status"}})["status"]["setpoint_m"].get<double>(), 0.3);
  dm.proc.kill(SIGTERM);
  EXPECT_EQ(dm.proc.wait(), 0);
  const std::string log = dm.proc.stderr_text();
  EXPECT_NE(log.find("reload command from uid "), std::string::npos) << log;
  EXPECT_NE(log.find("command reload from uid "), std::string::npos) << log;
  EXPECT_NE(log.find("reload rejected: control.setpoint_m must be a number"), std::string::npos) << log;
}

TEST(Tankctl, WatchShowsWallClockMillimetresAndLitresAndExitsZeroWhenTankdStops) {
  Daemon dm;
  const std::map<std::string, std::string> env{{"TANKD_RUNTIME_DIR", (dm.dir.path() / "run").string()}};
  Process human = Process::spawn({TANKCTL_BINARY, "watch", "--every", "10"}, dm.dir.path(), env);
  Process raw = Process::spawn({TANKCTL_BINARY, "watch", "--json"}, dm.dir.path(), env);
  Process coloured = Process::spawn({TANKCTL_BINARY, "watch", "--color", "always"}, dm.dir.path(), env);
  std::this_thread::sleep_for(700ms);
  dm.proc.kill(SIGTERM);
  EXPECT_EQ(dm.proc.wait(), 0);
  EXPECT_EQ(human.wait(), 0) << human.stderr_text();
  EXPECT_EQ(raw.wait(), 0) << raw.stderr_text();
  EXPECT_EQ(coloured.wait(), 0) << coloured.stderr_text();
  EXPECT_EQ(human.stderr_text(), "tankctl: tankd stopped\n");
  // 14:02:03.123 running        ftc     level     0.4 mm  setpoint     400.0 mm  flow    1.23 L/min ...
  const std::regex line(R"(^\d\d:\d\d:\d\d\.\d\d\d (startup|running|stopped) +(active_ftc|ftc|nominal) +level +-?[0-9.]+ mm  )"
                        R"(setpoint +400\.0 mm  flow +[0-9.]+ L/min  u +[0-9.]+ L/min  faults \S+$)");
  std::istringstream lines(human.stdout_text());
  int n = 0;
  std::string last;
  for (std::string l; std::getline(lines, l); ++n) {
    EXPECT_TRUE(std::regex_match(l, line)) << l;
    EXPECT_EQ(l.find('\033'), std::string::npos) << "no colour when stdout is not a terminal";
    last = l;
  }
  EXPECT_GE(n, 3);
  EXPECT_NE(last.find(" stopped "), std::string::npos) << "the stopped line is always shown: " << last;
  std::istringstream rl(raw.stdout_text());
  int m = 0;
  json last_raw;
  for (std::string l; std::getline(rl, l); ++m) {
    last_raw = json::parse(l);
    EXPECT_EQ(last_raw["v"], tank::ipc::kTelemetrySchemaVersion);
  }
  EXPECT_GE(m, 30);
  EXPECT_EQ(last_raw["state"], "stopped");
  EXPECT_NE(coloured.stdout_text().find("\033[32mrunning"), std::string::npos);
  EXPECT_NE(coloured.stdout_text().find("\033[33mstopped"), std::string::npos);
}

TEST(Tankctl, WatchExitsWithAnIoErrorWhenTheStreamEndsWithoutTheStoppedLine) {
  Daemon dm;
  const std::map<std::string, std::string> env{{"TANKD_RUNTIME_DIR", (dm.dir.path() / "run").string()}};
  Process w = Process::spawn({TANKCTL_BINARY, "watch"}, dm.dir.path(), env);
  std::this_thread::sleep_for(400ms);
  dm.proc.kill(SIGKILL);
  dm.proc.wait();
  EXPECT_EQ(w.wait(), 74);
  EXPECT_NE(w.stderr_text().find("tankd closed the telemetry stream"), std::string::npos) << w.stderr_text();
}

TEST(Tankctl, RecordRunsUntilInterruptedOrUntilTankdStopsAndClosesTheFile) {
  Daemon dm;
  const std::map<std::string, std::string> env{{"TANKD_RUNTIME_DIR", (dm.dir.path() / "run").string()}};
  // To stdout, until SIGINT: the lines on stdout, the summary on stderr.
  Process to_stdout = Process::spawn({TANKCTL_BINARY, "record", "-"}, dm.dir.path(), env);
  // To a file, without --duration: until tankd stops.
  const fs::path file = dm.dir.path() / "until-stop.ndjson";
  Process to_file = Process::spawn({TANKCTL_BINARY, "record", file.string()}, dm.dir.path(), env);
  std::this_thread::sleep_for(600ms);
  to_stdout.kill(SIGINT);
  EXPECT_EQ(to_stdout.wait(), 0) << to_stdout.stderr_text();
  std::istringstream lines(to_stdout.stdout_text());
  int n = 0;
  for (std::string l; std::getline(lines, l); ++n) EXPECT_TRUE(json::accept(l)) << l;
  EXPECT_GE(n, 20);
  const std::regex summary(R"(recorded (\d+) lines in [0-9.]+ s to stdout \(interrupted\)\nseq gaps: none\n)");
  std::smatch sm;
  const std::string err = to_stdout.stderr_text();
  ASSERT_TRUE(std::regex_match(err, sm, summary)) << err;
  EXPECT_EQ(std::stoi(sm[1]), n);
  dm.proc.kill(SIGTERM);
  EXPECT_EQ(dm.proc.wait(), 0);
  EXPECT_EQ(to_file.wait(), 0) << to_file.stderr_text();
  EXPECT_NE(to_file.stdout_text().find(" to " + file.string() + " (tankd stopped)\nseq gaps: none\n"),
            std::string::npos)
      << to_file.stdout_text();
  std::ifstream in(file);
  std::string l;
  std::string last;
  while (std::getline(in, l)) last = l;
  EXPECT_EQ(json::parse(last)["state"], "stopped");
}

// ----------------------------------------------------- operating: the log

TEST(Tankd, AnOverrunHeldBackByTheRateLimitIsLoggedWhenItsWindowEnds) {
  // The issue's case: a short overrun, then 2 s later a longer stall. The
  // second must be logged when the 5 s window ends, with no further overrun.
  Daemon dm(json{{"loop", {{"test_hooks", true}}}});
  std::this_thread::sleep_for(300ms);
  ASSERT_TRUE(request(dm.control(), {{"cmd", "stall_loop"}, {"seconds", 0.05}})["ok"].get<bool>());
  const auto first = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(2s);
  ASSERT_TRUE(request(dm.control(), {{"cmd", "stall_loop"}, {"seconds", 1.0}})["ok"].get<bool>());
  std::string log;
  const std::regex held(R"(RT loop overrun: (\d+) cycle\(s\) skipped in the last 5 s \(total (\d+)\))");
  std::smatch m;
  while (std::chrono::steady_clock::now() - first < 7s) {
    log = dm.proc.stderr_text();
    if (std::regex_search(log, m, held)) break;
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_TRUE(std::regex_search(log, m, held)) << log;
  EXPECT_GE(std::stoi(m[1]), 90) << "the 1 s stall at a 10 ms period";
  EXPECT_NE(log.find("RT loop overrun: "), log.find(m[0].str())) << "the first overrun was logged at once";
  dm.proc.kill(SIGTERM);
  EXPECT_EQ(dm.proc.wait(), 0);
}

}  // namespace
