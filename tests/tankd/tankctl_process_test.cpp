// tankctl against a running tankd: dbc, status (summary and --json), setpoint,
// reload, watch and record, and what it says when tankd is not running.
#include <signal.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tank/control/control_mode.hpp"
#include "tank/control/safety.hpp"
#include "tankd_process.hpp"

namespace {

using namespace tank::process_test;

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

TEST(Tankctl, StatusPrintsASummaryAndJsonPrintsTheObject) {
  Daemon dm;
  const std::map<std::string, std::string> env{{"TANKD_RUNTIME_DIR", (dm.dir.path() / "run").string()}};
  std::this_thread::sleep_for(300ms);
  Process p = Process::spawn({TANKCTL_BINARY, "status"}, dm.dir.path(), env);
  ASSERT_EQ(p.wait(), 0) << p.stderr_text();
  const std::string out = p.stdout_text();
  for (const char* want : {"state     running\n", "mode      active_ftc\n", "level     ", " mm   setpoint 400.0 mm\n",
                           "flow      ", " L/min\n", "fault     none detected; estimate ", " mm/s\n", "diagnosis ", "residuals pump ", "pump      ", "latency   p50 ",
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
                                  "needs restart (changed in the file; tankd runs the old value until 'systemctl restart tankd'):\n"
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
                                    "\nneeds restart (changed in the file; tankd runs the old value until 'systemctl restart tankd'):\n"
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

// The setpoint tankd's loop runs (status reads the newest telemetry sample),
// once it has taken `want`; the last one seen if it never does.
double await_setpoint(const Daemon& dm, double want) {
  double got = 0.0;
  for (int i = 0; i < 500; ++i) {
    got = request(dm.control(), {{"cmd", "status"}})["status"]["setpoint_m"].get<double>();
    if (got == want) break;
    std::this_thread::sleep_for(10ms);
  }
  return got;
}

TEST(Tankctl, ReloadAppliesTheReloadableChangesListsTheRestAndARefusalBlocksNoLaterReload) {
  Daemon dm;
  const std::map<std::string, std::string> env{{"TANKD_RUNTIME_DIR", (dm.dir.path() / "run").string()}};
  const std::string restart_header =
      "needs restart (changed in the file; tankd runs the old value until 'systemctl restart tankd'):\n";
  // A reloadable change with a restart-only one: the setpoint applies, the
  // input delay is reported as needing a restart.
  write_config(dm.dir.path(), {{"control", {{"setpoint_m", 0.3}, {"input_delay_s", 0.5}}}});
  Process mixed = Process::spawn({TANKCTL_BINARY, "reload"}, dm.dir.path(), env);
  ASSERT_EQ(mixed.wait(), 0) << mixed.stderr_text();
  EXPECT_EQ(mixed.stdout_text(), "reload applied from " + dm.config.string() +
                                     "\nchanged now:\n  control.setpoint_m: 0.4 -> 0.3\n" + restart_header +
                                     "  control.input_delay_s: 0.0 -> 0.5\n");
  EXPECT_EQ(await_setpoint(dm, 0.3), 0.3);
  // Refused: a file its own rules reject (the observer's w h = 1.5).
  write_config(dm.dir.path(), {{"control", {{"setpoint_m", 0.35}, {"active", {{"observer_bandwidth_rad_s", 150}}}}}});
  Process bad_file = Process::spawn({TANKCTL_BINARY, "reload"}, dm.dir.path(), env);
  EXPECT_EQ(bad_file.wait(), 1);
  EXPECT_NE(bad_file.stderr_text().find("control.active.observer_bandwidth_rad_s (150.0 rad/s) x loop.period_ms "
                                        "(10.0 ms) must be < 1"),
            std::string::npos)
      << bad_file.stderr_text();
  // Refused: a valid file whose reloadable keys do not fit the running
  // restart-only ones (a 5 ms timeout against the running 10 ms period).
  write_config(dm.dir.path(), {{"control", {{"setpoint_m", 0.35}}},
                               {"loop", {{"period_ms", 5}}},
                               {"safety", {{"sensor_timeout_ms", 5}}}});
  Process bad_mix = Process::spawn({TANKCTL_BINARY, "reload"}, dm.dir.path(), env);
  EXPECT_EQ(bad_mix.wait(), 1);
  EXPECT_NE(bad_mix.stderr_text().find("safety.sensor_timeout_ms must be >= loop.period_ms (10.0), got 5.0 (with the "
                                       "running values of the keys that need a restart)"),
            std::string::npos)
      << bad_mix.stderr_text();
  EXPECT_EQ(bad_mix.stdout_text(), "");
  EXPECT_EQ(request(dm.control(), {{"cmd", "status"}})["status"]["setpoint_m"].get<double>(), 0.3)
      << "a refused reload changes nothing";
  // The next valid reload applies.
  write_config(dm.dir.path(), {{"control", {{"setpoint_m", 0.45}, {"gain_k", 0.25}}}});
  Process ok = Process::spawn({TANKCTL_BINARY, "reload"}, dm.dir.path(), env);
  ASSERT_EQ(ok.wait(), 0) << ok.stderr_text();
  EXPECT_EQ(ok.stdout_text(), "reload applied from " + dm.config.string() +
                                  "\nchanged now:\n  control.setpoint_m: 0.3 -> 0.45\n  control.gain_k: 0.2 -> 0.25\n");
  EXPECT_EQ(await_setpoint(dm, 0.45), 0.45);
  dm.proc.kill(SIGTERM);
  EXPECT_EQ(dm.proc.wait(), 0);
  EXPECT_EQ(dm.proc.stderr_text().find("rejected by the loop"), std::string::npos) << dm.proc.stderr_text();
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
  // 14:02:03.123 running        ftc     level     0.4 mm  setpoint     400.0 mm  flow    1.23 L/min ... diag -
  // Any state that is not a fault and any law, from their tables.
  std::string states, modes;
  for (const auto& st : tank::control::kSafetyStates) {
    if (st.fault) continue;
    if (!states.empty()) states += '|';
    states += st.name;
  }
  for (std::string_view m : tank::control::kControlModeNames) {
    if (!modes.empty()) modes += '|';
    modes += m;
  }
  const std::regex line(R"(^\d\d:\d\d:\d\d\.\d\d\d ()" + states + ") +(" + modes + R"() +level +-?[0-9.]+ mm  )"
                        R"(setpoint +400\.0 mm  flow +[0-9.]+ L/min  u +[0-9.]+ L/min  faults \S+  diag \S.*$)");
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

TEST(Tankctl, RecordToAPipeThatClosesStopsCleanlyWithTheSummary) {
  Daemon dm;
  const std::map<std::string, std::string> env{{"TANKD_RUNTIME_DIR", (dm.dir.path() / "run").string()}};
  // `record - | head -1`: head exits after one line; record sees EPIPE, not
  // death by SIGPIPE (exit 141 without a summary).
  Process p = Process::spawn({"/bin/bash", "-c", "\"$0\" record - | head -1; echo \"record_exit=${PIPESTATUS[0]}\" >&2",
                              TANKCTL_BINARY},
                             dm.dir.path(), env);
  EXPECT_EQ(p.wait(), 0) << p.stderr_text();
  std::istringstream out(p.stdout_text());
  std::string first;
  ASSERT_TRUE(std::getline(out, first)) << p.stdout_text();
  EXPECT_TRUE(json::accept(first)) << first;
  const std::string err = p.stderr_text();
  EXPECT_TRUE(std::regex_search(err, std::regex(R"(recorded \d+ lines in [0-9.]+ s to stdout \(output closed\)\n)")))
      << err;
  EXPECT_NE(err.find("record_exit=0\n"), std::string::npos) << err;
}

TEST(Tankctl, RecordKilledMidStreamLeavesWholeLinesOnly) {
  Daemon dm;
  const std::map<std::string, std::string> env{{"TANKD_RUNTIME_DIR", (dm.dir.path() / "run").string()}};
  const fs::path file = dm.dir.path() / "killed.ndjson";
  Process r = Process::spawn({TANKCTL_BINARY, "record", file.string()}, dm.dir.path(), env);
  // Until the file has some lines, then SIGKILL: no chance to flush anything.
  for (int i = 0; i < 100 && (!fs::exists(file) || fs::file_size(file) < 20'000); ++i) std::this_thread::sleep_for(50ms);
  r.kill(SIGKILL);
  r.wait();
  const std::string text = slurp(file);
  ASSERT_GE(text.size(), 20'000U) << "the record did not write before it was killed";
  EXPECT_EQ(text.back(), '\n') << "a partial last line: ..." << text.substr(text.size() - std::min<std::size_t>(200, text.size()));
  std::istringstream in(text);
  int n = 0;
  for (std::string l; std::getline(in, l); ++n) ASSERT_TRUE(json::accept(l)) << "line " << n << ": " << l;
  EXPECT_GT(n, 10);
}

TEST(Tankctl, RecordToAFullDeviceIsAnIoError) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full on this machine";
  Daemon dm;
  const std::map<std::string, std::string> env{{"TANKD_RUNTIME_DIR", (dm.dir.path() / "run").string()}};
  Process r = Process::spawn({TANKCTL_BINARY, "record", "/dev/full", "--duration", "2"}, dm.dir.path(), env);
  EXPECT_EQ(r.wait(), 74) << r.stderr_text();
  EXPECT_NE(r.stderr_text().find("write /dev/full: "), std::string::npos) << r.stderr_text();
}

}  // namespace
