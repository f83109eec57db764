// tankctl dbc: the DBC of the rig's CAN frames for a config's IDs. Needs no
// tankd.
#include <cstdio>
#include <memory>

#include "tank/config/config.hpp"
#include "tank/drivers/can_protocol.hpp"
#include "tank/sys/exit_codes.hpp"
#include "tankctl.hpp"

namespace tank::tankctl {

namespace {

int run_dbc(const std::string& config_path) {
  config::Config c;
  if (!config_path.empty()) {
    try {
      c = config::load_config(config_path);
    } catch (const config::ConfigError& e) {
      for (const auto& p : e.problems()) std::fprintf(stderr, "tankctl: %s\n", p.c_str());
      return sys::kExitConfig;
    }
  }
  const auto& sc = c.driver.socketcan;
  std::fputs(drivers::can::generate_dbc({sc.level_sensor_id, sc.pump_command_id, sc.pump_status_id}).c_str(), stdout);
  return sys::kExitOk;
}

}  // namespace

void add_dbc(CLI::App& app, Commands& out) {
  auto* dbc = app.add_subcommand("dbc", "Print the DBC of the rig's CAN frames for a config's IDs");
  auto config_path = std::make_shared<std::string>();
  dbc->add_option("--config", *config_path, "config file whose driver.socketcan IDs to use (default: the defaults)");
  out.push_back({dbc, [config_path](const Sockets&) { return run_dbc(*config_path); }});
}

}  // namespace tank::tankctl
