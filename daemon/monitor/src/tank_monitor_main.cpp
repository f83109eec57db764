// tank-monitor: tankd's telemetry as Prometheus metrics and a live dashboard
// over HTTP. Read-only: it reads the telemetry socket like any client and
// never touches the control socket.
#include <cstdlib>
#include <iostream>
#include <optional>
#include <string>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "tank/cli/conventions.hpp"
#include "tank/config/config.hpp"
#include "tank/monitor/monitor.hpp"
#include "tank/sys/exit_codes.hpp"

int main(int argc, char** argv) {
  using namespace tank::sys;
  CLI::App app{"tank-monitor: tankd's telemetry as Prometheus metrics (/metrics) and a live dashboard (/)"};
  app.footer(
      "Reads telemetry.socket (or DIR/telemetry.sock) and the monitor.* keys of the config file; reconnects by\n"
      "itself when tankd restarts. Serves GET /, /metrics, /events on monitor.listen (default 127.0.0.1:9478).\n"
      "Exit codes: 0 clean stop, 2 usage, 70 internal error, 73 address cannot be bound, 78 configuration error.\n"
      "Signals: SIGTERM/SIGINT stop.");
  tank::cli::apply_conventions(app, "tank-monitor");
  std::string config_path = "/etc/tankd/tankd.json";
  std::optional<std::string> runtime_dir;
  std::optional<std::string> listen_text;
  std::string log_level = "info";
  app.add_option("--config", config_path, "configuration file (tankd's)")->capture_default_str();
  app.add_option("--runtime-dir", runtime_dir, "read DIR/telemetry.sock instead of the configured telemetry.socket");
  app.add_option("--listen", listen_text, "HOST:PORT to serve on instead of monitor.listen (\"[::1]:9478\" for IPv6)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}))
      ->capture_default_str();
  if (const auto rc = tank::cli::parse(app, argc, argv)) return *rc;
  tank::monitor::MonitorOptions options;
  options.config_path = config_path;
  options.runtime_dir = runtime_dir;
  if (listen_text) {
    options.listen = tank::config::parse_listen_address(*listen_text);
    if (!options.listen) {
      std::cerr << "tank-monitor: --listen " << *listen_text
                << ": want HOST:PORT with a numeric IPv4 address or a bracketed IPv6 one, e.g. 127.0.0.1:9478\n";
      return kExitUsage;
    }
  }

  auto logger = spdlog::stderr_color_mt("tank-monitor");
  logger->set_pattern(std::getenv("INVOCATION_ID") != nullptr ? "%^%l%$: %v" : "%Y-%m-%d %H:%M:%S.%e %^%l%$: %v");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(log_level));

  tank::config::Config config;
  try {
    config = tank::config::load_config(config_path);
  } catch (const tank::config::ConfigError& e) {
    for (const auto& p : e.problems()) std::cerr << "tank-monitor: " << p << "\n";
    return kExitConfig;
  }
  return tank::monitor::run_monitor(config, options);
}
