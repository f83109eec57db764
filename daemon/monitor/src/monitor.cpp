#include "tank/monitor/monitor.hpp"

#include <signal.h>
#include <sys/resource.h>

#include <spdlog/spdlog.h>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <system_error>

#include "tank/monitor/event_hub.hpp"
#include "tank/monitor/http_server.hpp"
#include "tank/monitor/metrics.hpp"
#include "tank/monitor/telemetry_client.hpp"
#include "tank/sys/clock.hpp"
#include "tank/sys/exit_codes.hpp"

namespace tank::monitor {

namespace {

// Idle connections are cheap here (a descriptor each), so the descriptor
// limit, not the server, must not be what refuses them first.
void raise_fd_limit(std::uint32_t max_connections) {
  rlimit rl{};
  if (::getrlimit(RLIMIT_NOFILE, &rl) != 0) return;
  const rlim_t want = static_cast<rlim_t>(max_connections) + 64;
  if (rl.rlim_cur >= want) return;
  rl.rlim_cur = std::min(want, rl.rlim_max);
  if (::setrlimit(RLIMIT_NOFILE, &rl) != 0 || rl.rlim_cur < want) {
    spdlog::warn("descriptor limit {} is below monitor.max_connections + 64 = {}: connections beyond it are refused",
                 rl.rlim_cur, want);
  }
}

}  // namespace

std::string telemetry_socket_path(const config::Config& c, const std::optional<std::string>& runtime_dir) {
  return runtime_dir ? *runtime_dir + "/telemetry.sock" : c.telemetry.socket;
}

int run_monitor(const config::Config& config, const MonitorOptions& options) {
  using namespace tank::sys;
  // The signals are read here, synchronously, so block them before any
  // thread starts (the threads inherit the mask).
  sigset_t signals;
  sigemptyset(&signals);
  for (int s : {SIGTERM, SIGINT, SIGHUP, SIGPIPE}) sigaddset(&signals, s);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  const config::MonitorConfig& m = config.monitor;
  config::ListenAddress listen;
  if (options.listen) {
    listen = *options.listen;
  } else if (auto a = config::parse_listen_address(m.listen)) {
    listen = *a;
  } else {
    spdlog::error("monitor.listen {} is not an address", m.listen);  // the config reader rejects it first
    return kExitConfig;
  }
  raise_fd_limit(m.max_connections);

  const auto window_events = static_cast<std::size_t>(std::ceil(m.window_s * m.events_hz));
  // Slack: 10 s of events, at least 32. A client this far behind is dropped.
  const auto slack_events = std::max<std::size_t>(32, static_cast<std::size_t>(std::ceil(10.0 * m.events_hz)));
  EventHub events(window_events, slack_events, m.max_clients, &wake_connection);
  // EventSource reconnects 2 s after a lost connection; the page learns its
  // window and rate from the config event.
  events.set_preamble("retry: 2000\nevent: config\ndata: {\"window_s\":" + format_value(m.window_s) +
                      ",\"events_hz\":" + format_value(m.events_hz) + ",\"version\":\"" TANK_VERSION "\"}\n\n");
  MetricsStore metrics(monotonic_ns());

  HttpServerOptions http;
  http.listen = listen;
  http.max_connections = m.max_connections;
  http.idle_timeout_s = m.idle_timeout_s;
  http.max_connections_per_ip = m.max_connections_per_ip;
  http.header_timeout_s = m.header_timeout_s;
  std::optional<HttpServer> server;
  try {
    server.emplace(http, metrics, events);
  } catch (const std::system_error& e) {
    spdlog::error("{}", e.what());
    return kExitCantCreate;
  }

  TelemetryClientOptions topt;
  topt.socket_path = telemetry_socket_path(config, options.runtime_dir);
  topt.events_hz = m.events_hz;
  TelemetryClient client(topt, metrics, events);
  try {
    server->start();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return kExitSoftware;
  }
  client.start();
  spdlog::info("serving {} (dashboard /, metrics /metrics, events /events); telemetry from {}", server->url(),
               topt.socket_path);
  spdlog::info("limits: {} connections ({} per client address), {} event clients, idle timeout {} s, header "
               "timeout {} s; events {} Hz, window {} s",
               m.max_connections, m.max_connections_per_ip, m.max_clients, m.idle_timeout_s, m.header_timeout_s,
               m.events_hz, m.window_s);

  for (;;) {
    int sig = 0;
    if (sigwait(&signals, &sig) != 0) continue;
    if (sig == SIGTERM || sig == SIGINT) {
      spdlog::info("{}: stopping", sig == SIGTERM ? "SIGTERM" : "SIGINT");
      break;
    }
    if (sig == SIGHUP) spdlog::info("SIGHUP: tank-monitor has nothing to reload (restart it for new monitor.* keys)");
  }
  // No more pushes, then every stream ends, then the server stops.
  client.stop();
  server->stop();
  spdlog::info("stopped");
  return kExitOk;
}

}  // namespace tank::monitor
