// tankd as a process: SIGTERM's last flow, telemetry to twenty clients, SIGHUP
// reload, socket commands, the systemd notify protocol, a refused SCHED_FIFO,
// the service's socket permissions, the rate-limited overrun warning.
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
#include <regex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tank/config/config.hpp"
#include "tankd_process.hpp"

namespace {

using namespace tank::process_test;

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
  Process p = Process::spawn(
      {tankd_for_another_user(d.path()).string(), "--config", cfg.string(), "--runtime-dir", d.path().string()},
      d.path(), {}, 65534);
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
  Process p = Process::spawn(
      {tankd_for_another_user(d.path()).string(), "--config", cfg.string(), "--runtime-dir", run_dir.string()},
      d.path(), {}, kDaemonUid);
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

TEST(Tankd, AnOverrunHeldBackByTheRateLimitIsLoggedWhenItsWindowEnds) {
  // A short overrun, then 2 s later a longer stall (what SIGSTOP/SIGCONT does).
  // The second must be logged when the 5 s window ends, with no further overrun.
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

// monitor.user's default is the user tank-monitor.service runs as (tankd
// keeps telemetry slots for it): the unit and the key table name one user.
TEST(TankdProcess, MonitorUserDefaultIsTheMonitorServicesUser) {
  const std::string unit = slurp(TANK_SOURCE_DIR "/systemd/tank-monitor.service");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(unit, m, std::regex(R"(\nUser=([^\n]+)\n)"))) << unit;
  EXPECT_EQ(m[1].str(), tank::config::MonitorConfig{}.user);
  const std::string sysusers = slurp(TANK_SOURCE_DIR "/systemd/sysusers-tank-monitor.conf");
  EXPECT_NE(sysusers.find("\nu " + m[1].str() + " "), std::string::npos) << sysusers;
}

// GIVEN another local user (nobody, in the daemon's group like a member of
// group tankd) holding 64 idle telemetry and 32 idle control connections
// WHEN root asks for the status and the monitor's user connects to telemetry
// THEN both are served: the per-user caps stop the flood short of their slots.
TEST(TankdProcess, AnotherUserHoldingEverySlotCannotBlindRootOrTheMonitor) {
  if (::geteuid() != 0) {
    GTEST_SKIP() << "needs root: the flooding client and the monitor are forked children that setuid to other users "
                    "(the limits themselves are tested with injected credentials in daemon_tests)";
  }
  const uid_t monitor_uid = 1;  // the user "daemon" plays tank-monitor's user here
  Daemon dm(json{{"monitor", {{"user", "daemon"}}}});
  fs::permissions(dm.dir.path(), fs::perms(0755));
  fs::permissions(dm.dir.path() / "run", fs::perms(0755));
  // Wait until the daemon answers.
  ASSERT_EQ(request(dm.control(), {{"cmd", "status"}})["ok"], true);

  int ready[2];
  int hold[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(hold), 0);
  const pid_t flood = ::fork();
  ASSERT_GE(flood, 0);
  if (flood == 0) {
    ::close(ready[0]);
    ::close(hold[1]);
    // Keeps gid 0 (the daemon's group: the socket's group, and allowed_gids' default).
    if (::setgroups(0, nullptr) != 0 || ::setuid(65534) != 0) ::_exit(126);
    std::vector<Fd> fds;
    int telemetry_ok = 0;
    int control_ok = 0;
    for (int i = 0; i < 64; ++i) {
      try {
        fds.push_back(tank::ipc::connect_unix(dm.telemetry().string()));
        ++telemetry_ok;
      } catch (const std::exception&) {
      }
    }
    for (int i = 0; i < 32; ++i) {
      try {
        fds.push_back(tank::ipc::connect_unix(dm.control().string()));
        ++control_ok;
      } catch (const std::exception&) {
      }
    }
    const std::string msg = std::to_string(telemetry_ok) + " " + std::to_string(control_ok) + "\n";
    [[maybe_unused]] const ssize_t w = ::write(ready[1], msg.data(), msg.size());
    char c;
    [[maybe_unused]] const ssize_t r = ::read(hold[0], &c, 1);  // until the parent is done
    ::_exit(0);
  }
  ::close(ready[1]);
  ::close(hold[0]);
  char buf[64] = {};
  ASSERT_GT(::read(ready[0], buf, sizeof buf - 1), 0);
  ::close(ready[0]);
  EXPECT_EQ(std::string(buf), "64 32\n") << "the flooding user connected";
  // Let tankd accept (or refuse) all of them before the others come.
  std::this_thread::sleep_for(300ms);

  Process status = Process::spawn({TANKCTL_BINARY, "status"}, dm.dir.path(),
                                  {{"TANKD_RUNTIME_DIR", (dm.dir.path() / "run").string()}});
  EXPECT_EQ(status.wait(), 0) << status.stderr_text();
  EXPECT_NE(status.stdout_text().find("state     "), std::string::npos) << status.stdout_text();

  Connection root_watch(dm.telemetry());
  const json line = json::parse(root_watch.next(), nullptr, false);
  EXPECT_TRUE(line.is_object() && line.contains("seq")) << line.dump();

  const pid_t monitor = ::fork();
  ASSERT_GE(monitor, 0);
  if (monitor == 0) {
    if (::setgroups(0, nullptr) != 0 || ::setgid(1) != 0 || ::setuid(monitor_uid) != 0) ::_exit(126);
    try {
      Connection c(dm.telemetry());
      const json j = json::parse(c.next(), nullptr, false);
      ::_exit(j.is_object() && j.contains("seq") ? 0 : 1);
    } catch (const std::exception&) {
      ::_exit(2);
    }
  }
  int ws = 0;
  ASSERT_EQ(::waitpid(monitor, &ws, 0), monitor);
  EXPECT_TRUE(WIFEXITED(ws) && WEXITSTATUS(ws) == 0) << "the monitor's user got no telemetry: status " << ws;

  ::close(hold[1]);
  ASSERT_EQ(::waitpid(flood, &ws, 0), flood);
  EXPECT_TRUE(WIFEXITED(ws) && WEXITSTATUS(ws) == 0) << ws;
  dm.proc.kill(SIGTERM);
  EXPECT_EQ(dm.proc.wait(), 0);
  // The flood was refused by the per-user caps, and said so.
  const std::string log = dm.proc.stderr_text();
  EXPECT_NE(log.find("max 8 per user"), std::string::npos) << log.substr(0, 2000);
}

}  // namespace
