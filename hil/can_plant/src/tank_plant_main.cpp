// tank-plant: the rig (level sensor + pump) as a CAN node for HIL benches.
// Plays hil::Plant in real time on a SocketCAN interface: publishes
// LevelSensor, obeys PumpCommand, injects the scenario's faults and bus
// faults. Prints one JSON summary line on exit.
//
// Exit status: 0 done (duration reached, or SIGTERM/SIGINT), 2 bad arguments,
// 69 interface not available, 74 log or state file error, 78 config, scenario
// or state file problems.
#include <csignal>
#include <cstring>
#include <iostream>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "tank/cli/conventions.hpp"

#include "tank/config/config.hpp"
#include "tank/hil/can_plant_node.hpp"
#include "tank/sys/exit_codes.hpp"

namespace {
using namespace tank::sys;

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_stop_signal(int) { g_stop = 1; }

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: clock_nanosleep returns EINTR at once
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tank-plant: the water tank rig as a CAN node (level sensor + pump), in real time"};
  tank::cli::apply_conventions(app, "tank-plant");
  app.footer(
      "Prints one JSON summary line on stdout when it ends.\n"
      "Exit codes: 0 done (duration reached, or SIGTERM/SIGINT), 2 usage, 69 CAN interface not available,\n"
      "74 log or state file error, 78 configuration, scenario or state file error.\n"
      "See tank-plant(1).\n");
  std::string config_path;
  std::string scenario_path;
  std::string interface;
  std::string log_path;
  std::string state_path;
  double duration_s = 0.0;
  app.add_option("--config", config_path, "config file (config/tankd.json)")->required();
  app.add_option("--scenario", scenario_path, "scenario file: plant faults and bus_faults");
  app.add_option("--interface", interface, "CAN interface (default: driver.socketcan.interface)");
  app.add_option("--log", log_path, "CSV of ground truth at the sensor rate");
  app.add_option("--state", state_path,
                 "the tank's water across restarts: resumed from (and coasted over the time since) if it exists, "
                 "written at the end");
  app.add_option("--duration", duration_s,
                 "plant time to run [s] (default: the scenario's duration_s with --scenario, else until SIGTERM)")
      ->check(CLI::PositiveNumber);
  if (const auto rc = tank::cli::parse(app, argc, argv)) return *rc;

  auto loaded = tank::config::load_run_reporting("tank-plant", config_path, scenario_path);
  if (!loaded) return kExitConfig;
  tank::config::Run run = std::move(*loaded);

  tank::hil::CanPlantOptions options;
  options.interface = interface.empty() ? run.config.driver.socketcan.interface : interface;
  options.log_path = log_path;
  options.state_path = state_path;
  options.duration_s = duration_s > 0.0 ? duration_s : !scenario_path.empty() ? run.scenario.duration_s : 0.0;

  std::optional<tank::hil::CanPlantNode> node;
  try {
    node.emplace(run.config, run.scenario, options);
  } catch (const std::invalid_argument& e) {
    std::cerr << "tank-plant: " << e.what() << "\n";
    return kExitConfig;
  } catch (const std::runtime_error& e) {
    std::cerr << "tank-plant: " << e.what() << "\n";
    return kExitIo;
  }
  try {
    node->open();
  } catch (const tank::hil::CanUnavailable& e) {
    std::cerr << "tank-plant: " << e.what() << "\n";
    return kExitUnavailable;
  }

  install_signal_handlers();
  std::cerr << "tank-plant: running on " << options.interface << " (sensor " << run.config.plant.sensor_rate_hz
            << " Hz, pump timeout " << run.config.plant.pump_timeout_ms << " ms, "
            << (options.duration_s > 0.0 ? std::to_string(options.duration_s) + " s" : std::string("until stopped"))
            << ")\n";
  node->run(&g_stop);
  int rc = 0;
  try {
    node->save_state();
  } catch (const std::runtime_error& e) {
    std::cerr << "tank-plant: " << e.what() << "\n";
    rc = kExitIo;
  }
  std::cout << node->summary_json() << std::endl;
  return rc;
}
