// tankd: the real-time fault-tolerant level controller daemon.
#include <cstdio>
#include <exception>
#include <iostream>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "tank/cli/conventions.hpp"
#include "tank/config/config.hpp"
#include "tank/daemon/daemon.hpp"
#include "tank/daemon/driver_factory.hpp"
#include "tank/daemon/journal.hpp"
#include "tank/sys/exit_codes.hpp"

namespace {

int run(int argc, char** argv) {
  using namespace tank::daemon;
  using namespace tank::sys;
  CLI::App app{"tankd: real-time fault-tolerant level controller for the tank rig"};
  tank::cli::apply_conventions(app, "tankd");
  app.footer(
      "Exit codes: 0 clean stop, 2 usage, 69 driver unavailable, 70 internal error,\n"
      "73 socket cannot be created, 78 configuration error.\n"
      "Signals: SIGTERM/SIGINT stop (pump flow 0 first), SIGHUP reloads setpoint, gains, mode, safety limits\n"
      "(as 'tankctl reload' does, which also answers what changed).\n"
      "Logging: to the journal natively (priorities, TANKD_EVENT= fields) when stderr is the journal, else stderr.\n"
      "See tankd(8) and tankd.json(5).\n");
  std::string config_path = "/etc/tankd/tankd.json";
  bool check_only = false;
  std::optional<double> duration_s;
  std::optional<std::string> runtime_dir;
  std::optional<std::string> stats_out;
  std::string log_level = "info";
  app.add_option("--config", config_path, "configuration file")->capture_default_str();
  app.add_flag("--check-config", check_only, "validate the configuration and exit (0 valid, 78 invalid)");
  app.add_option("--duration", duration_s, "run this many seconds, then stop cleanly")->check(CLI::PositiveNumber);
  app.add_option("--runtime-dir", runtime_dir,
                 "put telemetry.sock and control.sock in this directory instead of the configured paths");
  app.add_option("--stats-out", stats_out,
                 "at the clean stop, write the loop's full wake-up latency and compute histograms (1 us bins) and "
                 "counters to this file as JSON");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}))
      ->capture_default_str();
  if (const auto rc = tank::cli::parse(app, argc, argv)) return *rc;

  // To the journal natively when stderr is the journal (priorities and
  // TANKD_* fields), else to stderr; only the I/O thread logs.
  spdlog::set_default_logger(tank::daemon::journal::make_logger("tankd", tank::daemon::journal::stderr_is_journal()));
  spdlog::set_level(spdlog::level::from_str(log_level));

  tank::config::Config config;
  try {
    config = tank::config::load_config(config_path);
  } catch (const tank::config::ConfigError& e) {
    for (const auto& p : e.problems()) std::cerr << "tankd: " << p << "\n";
    return kExitConfig;
  }
  if (check_only) {
    // The sim driver's scenario is part of the configuration: load it too.
    if (config.driver.type == tank::config::DriverType::sim && !config.sim.scenario.empty()) {
      try {
        make_driver(config)->configure();
      } catch (const std::exception& e) {
        // The sim driver's errors name sim.scenario and the file themselves.
        std::cerr << "tankd: " << e.what() << "\n";
        return kExitConfig;
      }
    }
    std::cout << "tankd: " << config_path << " is valid\n";
    return kExitOk;
  }
  return run_daemon(config, DaemonOptions{config_path, duration_s, runtime_dir, stats_out});
}

}  // namespace

// No exception ends tankd unreported: whatever escapes is an internal error
// (exit 70), said on stderr; the RT loop's destructor has commanded flow 0 by
// then if it was running. Configuration errors have their own code (78) and
// are reported where they are found.
int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "tankd: internal error: " << e.what() << "\n";
  } catch (...) {
    std::cerr << "tankd: internal error: an unknown exception\n";
  }
  return tank::sys::kExitSoftware;
}
