// The programs' command lines as processes: tankd's options and exit codes
// (0, 2, 69, 73, 78), the conventions every binary shares (--help, --version,
// unknown options and commands), tank-sim's --out-every.
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tankd_process.hpp"

namespace {

using namespace tank::process_test;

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

// The bus lock as docs/operating.md names it: the abstract Unix socket
// "\0tankd/socketcan/<interface>", bound and listening here as another tankd holds it.
Fd hold_bus_lock(const std::string& interface) {
  Fd s(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  const std::string name = "tankd/socketcan/" + interface;
  std::memcpy(a.sun_path + 1, name.data(), name.size());
  const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + 1 + name.size());
  EXPECT_EQ(::bind(s.get(), reinterpret_cast<const sockaddr*>(&a), len), 0) << std::strerror(errno);
  EXPECT_EQ(::listen(s.get(), 8), 0);
  return s;
}

TEST(TankdCli, ASecondCommanderOfTheSameInterfaceExits73NamingItAndTheHolder) {
  TempDir d;
  // An interface name of this test's own (no such interface exists): the lock comes before the driver.
  const std::string iface = "tklk" + std::to_string(::getpid() % 100000);
  const fs::path cfg = write_config(d.path(), {{"driver", {{"type", "socketcan"}, {"socketcan", {{"interface", iface}}}}}});
  std::string err;
  {
    const Fd lock = hold_bus_lock(iface);
    EXPECT_EQ(run({TANKD_BINARY, "--config", cfg.string(), "--runtime-dir", d.path().string()}, d.path(), &err), 73)
        << err;
    EXPECT_NE(err.find("driver.socketcan.interface " + iface), std::string::npos) << err;
    EXPECT_NE(err.find("another tankd commands this bus"), std::string::npos) << err;
    EXPECT_NE(err.find("pid " + std::to_string(::getpid())), std::string::npos) << "the holder named: " << err;
    // Another runtime directory changes nothing: the lock is the interface's.
    const fs::path other = d.path() / "other";
    fs::create_directories(other);
    EXPECT_EQ(run({TANKD_BINARY, "--config", cfg.string(), "--runtime-dir", other.string()}, d.path(), &err), 73)
        << err;
  }
  // Released, tankd gets past the lock, to the interface that does not exist.
  EXPECT_EQ(run({TANKD_BINARY, "--config", cfg.string(), "--runtime-dir", d.path().string()}, d.path(), &err), 69)
      << err;
  EXPECT_EQ(err.find("another tankd"), std::string::npos) << err;
}

TEST(TankdCli, TheSocketsOfAKilledTankdAreReplacedAndALiveOnesAreNot) {
  TempDir d;
  const fs::path run_dir = d.path() / "run";
  fs::create_directories(run_dir);
  const std::vector<std::string> argv{TANKD_BINARY, "--config", TANK_SOURCE_DIR "/config/tankd.json", "--runtime-dir",
                                      run_dir.string()};
  Process first = Process::spawn(argv, d.path());
  ASSERT_TRUE(wait_for_path(run_dir / "telemetry.sock", 5000ms)) << first.stderr_text();
  ASSERT_TRUE(wait_for_path(run_dir / "control.sock", 5000ms));
  // A live daemon's sockets are not taken over.
  std::string err;
  EXPECT_EQ(run(argv, d.path(), &err), 73) << err;
  ASSERT_TRUE(Connection(run_dir / "telemetry.sock").next().size() > 0) << "the first one still serves";
  // Killed, it leaves its socket files behind: the next tankd replaces them.
  first.kill(SIGKILL);
  EXPECT_EQ(first.wait(), 128 + SIGKILL);
  ASSERT_TRUE(fs::exists(run_dir / "telemetry.sock")) << "a SIGKILL leaves the files";
  Process second = Process::spawn(argv, d.path());
  bool serving = false;
  for (int i = 0; i < 100 && !serving; ++i) {
    try {
      serving = !Connection(run_dir / "telemetry.sock").next().empty();
    } catch (const std::exception&) {
      std::this_thread::sleep_for(50ms);
    }
  }
  EXPECT_TRUE(serving) << second.stderr_text();
  second.kill(SIGTERM);
  EXPECT_EQ(second.wait(), 0) << second.stderr_text();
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
            "acknowledge, inject-fault, clear-faults, experiment, dbc)\nTry 'tankctl --help'.\n");
  EXPECT_EQ(run({TANKCTL_BINARY}, d.path(), &err, &out), 2);
  EXPECT_NE(err.find("tankctl: a command is required (commands: status, reload,"), std::string::npos) << err;
  // A command of commands names its own.
  EXPECT_EQ(run({TANKCTL_BINARY, "experiment"}, d.path(), &err, &out), 2);
  EXPECT_EQ(err, "tankctl experiment: a command is required (commands: run, compare, abort)\nTry 'tankctl experiment --help'.\n");
  EXPECT_EQ(run({TANKCTL_BINARY, "experiment", "frob"}, d.path(), &err, &out), 2);
  EXPECT_EQ(err, "tankctl experiment: unknown command 'frob' (commands: run, compare, abort)\nTry 'tankctl experiment --help'.\n");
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

}  // namespace

// tank-sim --experiment --out-dir: the run folder's manifest says how to run
// it again from its own copies, and that run gives the same bytes.
TEST(TankSim, AnExperimentsRunFolderReRunsFromItsCopiesToTheSameSamplesAndMetrics) {
  TempDir d;
  const fs::path experiment = d.path() / "steps.json";
  std::ofstream(experiment) << R"({"duration_s": 6, "setpoint": [{"at_s": 0, "m": 0.3}, {"at_s": 3, "m": 0.35}],
    "faults": [{"type": "loss_of_effectiveness", "start_s": 2, "end_s": 4, "alpha": 0.7}]})";
  std::string out;
  std::string err;
  ASSERT_EQ(run({TANK_SIM_BINARY, "--config", TANK_SOURCE_DIR "/config/tankd.json", "--experiment",
                 experiment.string(), "--mode", "active_ftc", "--out-dir", (d.path() / "a").string()},
                d.path(), &err, &out),
            0)
      << err;
  const json line = json::parse(out);
  EXPECT_EQ(line["result"], "passed");
  EXPECT_EQ(line["scenario"], "steps");
  std::ifstream in(d.path() / "a" / "manifest.json");
  const json manifest = json::parse(in);
  EXPECT_EQ(manifest["result"], "passed");
  EXPECT_EQ(manifest["law"], "active_ftc");
  EXPECT_EQ(manifest["experiment"], "steps");
  // The re-run: its paths are relative to the folder.
  std::vector<std::string> argv = {TANK_SIM_BINARY};
  const auto rerun = manifest["rerun"].get<std::vector<std::string>>();
  ASSERT_FALSE(rerun.empty());
  EXPECT_EQ(rerun[0], "tank-sim");
  for (std::size_t i = 1; i < rerun.size(); ++i) {
    argv.push_back(fs::exists(d.path() / "a" / rerun[i]) ? (d.path() / "a" / rerun[i]).string() : rerun[i]);
  }
  argv.push_back("--out-dir");
  argv.push_back((d.path() / "b").string());
  ASSERT_EQ(run(argv, d.path(), &err, &out), 0) << err;
  for (const char* file : {"samples.csv", "metrics.json"}) {
    SCOPED_TRACE(file);
    const std::string first = slurp(d.path() / "a" / file);
    EXPECT_GT(first.size(), 100U);
    EXPECT_EQ(first, slurp(d.path() / "b" / file));
  }
  // samples.csv at loop.period_ms (10 ms) by default: 600 rows and the header.
  std::ifstream csv(d.path() / "a" / "samples.csv");
  std::string row;
  int rows = 0;
  while (std::getline(csv, row)) ++rows;
  EXPECT_EQ(rows, 601);
}

TEST(TankSim, AnExperimentWhoseFaultNeverTookEffectFailsWithExitOneNamingIt) {
  TempDir d;
  const fs::path experiment = d.path() / "late.json";
  std::ofstream(experiment) << R"({"duration_s": 2,
    "faults": [{"type": "sensor_bias", "start_s": 5, "end_s": 6, "offset_m": 0.01}]})";
  std::string out;
  std::string err;
  EXPECT_EQ(run({TANK_SIM_BINARY, "--config", TANK_SOURCE_DIR "/config/tankd.json", "--experiment",
                 experiment.string(), "--out-dir", (d.path() / "run").string()},
                d.path(), &err, &out),
            1);
  EXPECT_NE(err.find("tank-sim: faults[0] (sensor_bias), scheduled 5 s .. 6 s, never took effect"), std::string::npos)
      << err;
  EXPECT_EQ(json::parse(out)["result"], "failed");
  std::ifstream in(d.path() / "run" / "manifest.json");
  const json manifest = json::parse(in);
  EXPECT_EQ(manifest["result"], "failed");
  EXPECT_EQ(manifest["faults"][0]["took_effect"], false);
}

TEST(TankSim, AnExperimentRefusesAModeBesideItsModeScheduleAndAScenarioBesideIt) {
  TempDir d;
  const fs::path experiment = d.path() / "switch.json";
  std::ofstream(experiment) << R"({"duration_s": 2, "mode": [{"at_s": 1, "law": "ftc"}]})";
  std::string err;
  EXPECT_EQ(run({TANK_SIM_BINARY, "--config", TANK_SOURCE_DIR "/config/tankd.json", "--experiment",
                 experiment.string(), "--mode", "nominal"},
                d.path(), &err),
            2);
  EXPECT_NE(err.find("--mode nominal and " + experiment.string() + "'s mode schedule both set the law"),
            std::string::npos)
      << err;
  EXPECT_EQ(run({TANK_SIM_BINARY, "--config", TANK_SOURCE_DIR "/config/tankd.json", "--experiment",
                 experiment.string(), "--scenario", experiment.string()},
                d.path(), &err),
            2);
  EXPECT_NE(err.find("--experiment"), std::string::npos) << err;
  // A schedule problem is an experiment error, named by its key path.
  std::ofstream(d.path() / "bad.json") << R"({"duration_s": 2, "setpoint": [{"at_s": 3, "m": 0.3}]})";
  EXPECT_EQ(run({TANK_SIM_BINARY, "--config", TANK_SOURCE_DIR "/config/tankd.json", "--experiment",
                 (d.path() / "bad.json").string()},
                d.path(), &err),
            78);
  EXPECT_NE(err.find("setpoint[0].at_s must be < duration_s"), std::string::npos) << err;
}

TEST(TankSim, RepeatRunsTheExperimentWithSuccessiveSeedsAndSetsTheRunsSideBySide) {
  TempDir d;
  const fs::path config = write_config(d.path(), {{"sim", {{"sensor_noise_m", 0.0005}, {"seed", 11}}}});
  const fs::path experiment = d.path() / "short.json";
  std::ofstream(experiment) << R"({"duration_s": 2, "setpoint": [{"at_s": 0, "m": 0.3}]})";
  std::string out;
  std::string err;
  ASSERT_EQ(run({TANK_SIM_BINARY, "--config", config.string(), "--experiment", experiment.string(), "--repeat", "3",
                 "--out-dir", (d.path() / "runs").string()},
                d.path(), &err, &out),
            0)
      << err;
  std::istringstream lines(out);
  std::string line;
  std::vector<std::uint64_t> seeds;
  while (std::getline(lines, line)) seeds.push_back(json::parse(line)["seed"].get<std::uint64_t>());
  EXPECT_EQ(seeds, (std::vector<std::uint64_t>{11, 12, 13}));
  for (const char* run : {"run-1", "run-2", "run-3"}) EXPECT_TRUE(fs::exists(d.path() / "runs" / run / "manifest.json"));
  EXPECT_NE(slurp(d.path() / "runs/run-1/metrics.json"), slurp(d.path() / "runs/run-2/metrics.json"))
      << "another seed, another noise";
  const std::string table = slurp(d.path() / "runs" / "repeat.md");
  EXPECT_NE(table.find("| mean | std dev | range |"), std::string::npos) << table;
  EXPECT_NE(err.find("3 runs (seeds 11..13)"), std::string::npos) << err;
  // The re-run of a repeat's run names its seed.
  std::ifstream in(d.path() / "runs/run-2/manifest.json");
  const auto rerun = json::parse(in)["rerun"].get<std::vector<std::string>>();
  EXPECT_NE(std::find(rerun.begin(), rerun.end(), "12"), rerun.end());
  EXPECT_EQ(run({TANK_SIM_BINARY, "--config", config.string(), "--experiment", experiment.string(), "--repeat", "2"},
                d.path(), &err),
            2);
  EXPECT_NE(err.find("--repeat 2 needs --out-dir"), std::string::npos) << err;
}
