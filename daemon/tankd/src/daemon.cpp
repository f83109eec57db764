#include "tank/daemon/daemon.hpp"

#include <signal.h>
#include <sys/epoll.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <memory>
#include <system_error>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "tank/config/keys.hpp"
#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/command_server.hpp"
#include "tank/daemon/driver_factory.hpp"
#include "tank/daemon/journal.hpp"
#include "tank/daemon/notify.hpp"
#include "tank/daemon/rate_limit.hpp"
#include "tank/daemon/rt_loop.hpp"
#include "tank/daemon/telemetry_server.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/ipc/telemetry_json.hpp"
#include "tank/sys/clock.hpp"
#include "tank/sys/exit_codes.hpp"
#include "tank/sys/fd.hpp"

namespace tank::daemon {

namespace {

using namespace sys;  // clocks, exit codes, Fd
using ipc::encode_telemetry_line;
using ipc::TimingSummary;
namespace lvl = spdlog::level;

constexpr std::size_t kTelemetryRing = 8192;  // > 8 s at 1 kHz of I/O-thread stall
constexpr std::size_t kCommandRing = 256;
constexpr std::size_t kEventRing = 1024;
constexpr std::int64_t kIoTickNs = 5'000'000;  // the I/O thread drains the rings every 5 ms
constexpr std::size_t kPublishBatchLines = 32;  // telemetry lines per publish (5 per tick at 1 kHz)
constexpr std::int64_t kOverrunLogIntervalNs = 5'000'000'000;

std::string state_status(control::SafetyState s, control::ControlMode m, double x_m, double xref_m) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "state=%s mode=%s level=%.4f m setpoint=%.4f m", control::to_string(s),
                control::to_string(m), x_m, xref_m);
  return buf;
}

const char* command_name(RtCommand::Type t) {
  switch (t) {
    case RtCommand::Type::set_setpoint: return "set_setpoint";
    case RtCommand::Type::set_mode: return "set_mode";
    case RtCommand::Type::set_params: return "set_params";
    case RtCommand::Type::inject_fault: return "inject_fault";
    case RtCommand::Type::clear_faults: return "clear_faults";
    case RtCommand::Type::stall_loop: return "stall_loop";
  }
  return "unknown";
}

// What a reload may change without a restart (the key table's `reloadable`),
// and what it may not: every other changed key is named.
void warn_unreloadable(const std::vector<config::KeyChange>& changes) {
  for (const config::KeyChange& c : changes) {
    if (c.reloadable) continue;
    journal::Fields f;
    f.event = journal::kReload;
    f.extra = {{"KEY", c.key}};
    journal::log_event(lvl::warn, f, fmt::format("reload: {} changed; it takes effect only after a restart", c.key));
  }
}

// The "cmd" of a request line, for the command log ("?" when there is none).
std::string command_of(std::string_view line) {
  const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
  if (j.is_object() && j.contains("cmd") && j["cmd"].is_string()) return j["cmd"].get<std::string>();
  return "?";
}

class IoLoop {
 public:
  IoLoop(const config::Config& config, const DaemonOptions& options) : config_(config), options_(options) {}

  int run() {
    // Signals go to a signalfd; block them before any thread exists so that
    // the RT thread inherits the mask and is never interrupted by them.
    sigset_t mask;
    sigemptyset(&mask);
    sigaddset(&mask, SIGTERM);
    sigaddset(&mask, SIGINT);
    sigaddset(&mask, SIGHUP);
    sigaddset(&mask, SIGPIPE);
    if (::pthread_sigmask(SIG_BLOCK, &mask, nullptr) != 0) {
      spdlog::critical("pthread_sigmask: {}", std::strerror(errno));
      return kExitSoftware;
    }

    try {
      driver_ = make_driver(config_);
      driver_->configure();
    } catch (const drivers::DriverError& e) {
      journal::log_event(lvl::critical, driver_fields(),
                         fmt::format("driver {}: {}", config_.driver.type == config::DriverType::sim ? "sim" : "socketcan",
                                     e.what()));
      return kExitUnavailable;
    } catch (const config::ConfigError& e) {
      for (const auto& p : e.problems()) spdlog::critical("driver config: {}", p);
      return kExitConfig;
    }

    if (config_.driver.type == config::DriverType::socketcan) {
      // The bounds of the cycle's receive, as applied (docs/protocols.md).
      const drivers::BusLimits limits = driver_->bus_limits();
      spdlog::info("socketcan: at most {} frames per cycle ({}), receive buffer {} bytes as the kernel applied it "
                   "(driver.socketcan.rcvbuf_bytes {}; the kernel doubles it and caps it at net.core.rmem_max)",
                   limits.max_rx_per_cycle,
                   config_.driver.socketcan.max_rx_per_cycle == 0
                       ? fmt::format("derived: 2 x the 8-byte frames {} bit/s carry in {} ms",
                                     config_.driver.socketcan.bitrate_bps, config_.loop.period_ms)
                       : std::string("driver.socketcan.max_rx_per_cycle"),
                   limits.rcvbuf_bytes, config_.driver.socketcan.rcvbuf_bytes);
    }

    if (options_.stats_out && !std::ofstream(*options_.stats_out)) {
      spdlog::critical("--stats-out {}: cannot create the file: {}", *options_.stats_out, std::strerror(errno));
      return kExitCantCreate;
    }

    std::string telemetry_path = config_.telemetry.socket;
    std::string control_path = config_.commands.socket;
    if (options_.runtime_dir) {
      telemetry_path = *options_.runtime_dir + "/telemetry.sock";
      control_path = *options_.runtime_dir + "/control.sock";
    }

    epoll_ = Fd(::epoll_create1(EPOLL_CLOEXEC));
    signal_fd_ = Fd(::signalfd(-1, &mask, SFD_NONBLOCK | SFD_CLOEXEC));
    timer_fd_ = Fd(::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC));
    if (!epoll_ || !signal_fd_ || !timer_fd_) {
      spdlog::critical("epoll/signalfd/timerfd: {}", std::strerror(errno));
      return kExitSoftware;
    }
    add_fd(signal_fd_.get());
    add_fd(timer_fd_.get());

    const std::vector<uid_t> uids = resolve_allowed_uids(config_.commands);
    const std::vector<gid_t> gids = resolve_allowed_gids(config_.commands);  // absent: the daemon's own group
    try {
      // Modes set explicitly (the service runs with UMask=0077). connect() on a
      // Unix socket needs write permission on it: 0666 lets everyone read
      // telemetry; 0660 leaves commands to the daemon's group (and root), and
      // SO_PEERCRED is checked on top.
      telemetry_ = std::make_unique<TelemetryServer>(epoll_.get(), telemetry_path, 0666, config_.telemetry.max_clients,
                                                     config_.telemetry.client_buffer_bytes);
      commands_ = std::make_unique<CommandServer>(
          epoll_.get(), control_path, 0660, uids, gids,
          [this](std::string_view line) { return handle(line); },
          [this](const RtCommand& c) { return command_ring_.push(c); },
          [](const std::string& notice) { spdlog::warn("{}", notice); });
    } catch (const std::system_error& e) {
      spdlog::critical("socket: {}", e.what());
      return kExitCantCreate;
    }
    spdlog::info("telemetry on {}, commands on {}", telemetry_path, control_path);

    loop_ = std::make_unique<RtLoop>(config_, *driver_,
                                     LoopChannels{telemetry_ring_, command_ring_, event_ring_});
    try {
      driver_->activate(monotonic_ns());
    } catch (const drivers::DriverError& e) {
      journal::log_event(lvl::critical, driver_fields(), fmt::format("driver activate: {}", e.what()));
      return kExitUnavailable;
    }
    journal::log_event(lvl::info, driver_fields(), fmt::format("driver {} active", driver_->name()));
    loop_->start();
    const RtOutcome& rt = loop_->rt_outcome();
    if (rt.fifo) {
      spdlog::info("RT loop: period {} ms, priority {}: {}", config_.loop.period_ms, config_.loop.rt_priority,
                   rt.describe());
    } else {
      spdlog::error("RT loop WITHOUT REAL-TIME SCHEDULING: {}; running best-effort, telemetry reports \"rt\": false",
                    rt.describe());
    }
    started_ns_ = monotonic_ns();
    // The watchdog's "no progress" clock starts now, not at boot: otherwise the
    // first tick before the first cycle reported "no progress for <uptime> ms".
    last_watchdog_ns_ = started_ns_;
    if (options_.duration_s) stop_at_ns_ = started_ns_ + static_cast<std::int64_t>(*options_.duration_s * 1e9);

    const double loop_hz = 1000.0 / config_.loop.period_ms;
    decimation_ = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(loop_hz / config_.telemetry.rate_hz)));

    itimerspec its{};
    its.it_interval.tv_nsec = kIoTickNs;
    its.it_value.tv_nsec = kIoTickNs;
    ::timerfd_settime(timer_fd_.get(), 0, &its, nullptr);

    const int rc = event_loop();
    shutdown();
    if (options_.stats_out && !write_stats(*options_.stats_out)) return rc == kExitOk ? kExitCantCreate : rc;
    return rc;
  }

 private:
  void add_fd(int fd) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = fd;
    ::epoll_ctl(epoll_.get(), EPOLL_CTL_ADD, fd, &ev);
  }

  int event_loop() {
    std::array<epoll_event, 64> events{};
    while (!stopping_) {
      const int n = ::epoll_wait(epoll_.get(), events.data(), static_cast<int>(events.size()), 100);
      if (n < 0) {
        if (errno == EINTR) continue;
        spdlog::critical("epoll_wait: {}", std::strerror(errno));
        return kExitSoftware;
      }
      for (int i = 0; i < n; ++i) {
        const int fd = events[static_cast<std::size_t>(i)].data.fd;
        const std::uint32_t what = events[static_cast<std::size_t>(i)].events;
        if (fd == signal_fd_.get()) {
          on_signal();
        } else if (fd == timer_fd_.get()) {
          std::uint64_t expirations = 0;
          [[maybe_unused]] const ssize_t r = ::read(timer_fd_.get(), &expirations, sizeof expirations);
          on_tick();
        } else if (fd == telemetry_->listen_fd()) {
          telemetry_->on_listen_readable();
        } else if (fd == commands_->listen_fd()) {
          commands_->on_listen_readable();
        } else if (telemetry_->owns(fd)) {
          telemetry_->on_client_event(fd, what);
        } else if (commands_->owns(fd)) {
          commands_->on_client_event(fd, what);
        }
      }
      if (!loop_->running() && !stopping_) {
        spdlog::critical("RT loop ended unexpectedly");
        return kExitSoftware;
      }
    }
    return kExitOk;
  }

  void on_signal() {
    signalfd_siginfo si{};
    while (::read(signal_fd_.get(), &si, sizeof si) == static_cast<ssize_t>(sizeof si)) {
      switch (si.ssi_signo) {
        case SIGTERM:
        case SIGINT:
          spdlog::info("{}: stopping (the pump gets flow 0)", si.ssi_signo == SIGTERM ? "SIGTERM" : "SIGINT");
          stopping_ = true;
          break;
        case SIGHUP: reload("SIGHUP"); break;
        default: break;
      }
    }
  }

  journal::Fields driver_fields() const {
    journal::Fields f;
    f.event = journal::kDriver;
    return f;
  }

  // Re-reads and validates --config; applies the reloadable keys (the key
  // table's `reloadable`: the law's parameters, safety.*, the setpoint
  // limits) at the RT loop's next cycle. SIGHUP and {"cmd":"reload"} both
  // come here; `origin` says which, for the log. systemd hears RELOADING=1
  // (with MONOTONIC_USEC=) first and READY=1 when it is done either way.
  ReloadResult reload(const std::string& origin) {
    notifier_.reloading(monotonic_ns() / 1000);
    ReloadResult r = reload_file(origin);
    notifier_.reloaded(state_status(loop_->state(), latest_.mode, latest_.x_m, latest_.xref_m));
    return r;
  }

  ReloadResult reload_file(const std::string& origin) {
    ReloadResult r;
    r.config_path = options_.config_path.string();
    journal::Fields f;
    f.event = journal::kReload;
    journal::log_event(lvl::info, f, fmt::format("{}: reloading {}", origin, r.config_path));
    config::Config next;
    try {
      next = config::load_config(options_.config_path);
    } catch (const config::ConfigError& e) {
      r.problems = e.problems();
      if (r.problems.empty()) r.problems.push_back(e.what());
    }
    if (r.ok()) {
      r.changes = config::changed_keys(config_, next);
      RtCommand cmd;
      cmd.type = RtCommand::Type::set_params;
      cmd.law = next.control;
      cmd.safety = safety_params_from(next);
      if (!command_ring_.push(cmd)) r.problems.push_back("the RT command queue is full; try again");
    }
    if (!r.ok()) {
      f.result = "rejected";
      for (const auto& p : r.problems) journal::log_event(lvl::err, f, fmt::format("reload rejected: {}", p));
      journal::log_event(lvl::err, f, "reload rejected: keeping the running configuration");
      return r;
    }
    warn_unreloadable(r.changes);
    // Keep what cannot change at run time; take the rest.
    config_.control = next.control;
    config_.safety = next.safety;
    config_.commands.setpoint_min_m = next.commands.setpoint_min_m;
    config_.commands.setpoint_max_m = next.commands.setpoint_max_m;
    f.result = "applied";
    journal::log_event(lvl::info, f,
                       fmt::format("reload applied: setpoint {} m, mode {}, K {}, k_gamma {}, high-high {} m",
                                   next.control.setpoint_m, control::to_string(next.control.mode), next.control.gain_k,
                                   next.control.gamma_gain, next.safety.level_high_high_m));
    return r;
  }

  CommandResult handle(std::string_view line) {
    CommandContext ctx;
    ctx.config = &config_;
    ctx.sim_driver = driver_->fault_injector() != nullptr;
    ctx.test_hooks = config_.loop.test_hooks;
    ctx.status = [this] { return status_json(); };
    const PeerCredentials* peer = commands_ ? commands_->current_peer() : nullptr;
    const std::string who =
        peer != nullptr ? fmt::format("uid {} pid {}", peer->uid, peer->pid) : std::string("an unknown peer");
    ctx.reload = [this, &who] { return reload("reload command from " + who); };
    CommandResult result = handle_command(line, ctx);
    // The command log: who sent what, and the answer (an RtCommand is logged
    // again when the RT loop has applied it). status is polled: debug only.
    const std::string cmd = command_of(line);
    journal::Fields f;
    f.event = journal::kCommand;
    f.command = cmd;
    f.result = result.ok ? "accepted" : "rejected";
    if (peer != nullptr) {
      f.peer_uid = peer->uid;
      f.peer_pid = peer->pid;
    }
    if (result.ok) {
      journal::log_event(cmd == "status" ? lvl::debug : lvl::info, f, fmt::format("command {} from {}: accepted", cmd, who));
    } else {
      journal::log_event(lvl::warn, f, fmt::format("command {} from {}: rejected: {}", cmd, who, error_of(result.response)));
    }
    return result;
  }

  static std::string error_of(const std::string& response) {
    const nlohmann::json j = nlohmann::json::parse(response, nullptr, false);
    if (j.is_object() && j.contains("error") && j["error"].is_string()) return j["error"].get<std::string>();
    return response;
  }

  nlohmann::json status_json() const {
    nlohmann::json j;
    j["v"] = ipc::kTelemetrySchemaVersion;
    const auto lat = loop_->latency().summary();
    const auto comp = loop_->compute().summary();
    j["state"] = control::to_string(loop_->state());
    j["mode"] = control::to_string(latest_.mode);
    j["setpoint_m"] = latest_.xref_m;
    j["level_m"] = std::isfinite(latest_.x_m) ? nlohmann::json(latest_.x_m) : nlohmann::json(nullptr);
    j["flow_m3_s"] = latest_.flow_m3_s;
    auto real = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
    j["P"] = real(latest_.prediction_m);
    j["delta_hat"] = real(latest_.fault_rate_m_s);
    // As in telemetry: the detected fault's estimate, null while none is detected.
    const bool detected = latest_.fault_detected;
    j["fault"] = {{"detected", detected},
                  {"since_s", detected ? real(static_cast<double>(latest_.fault_since_ns) * 1e-9) : nullptr},
                  {"lost_flow_m3_s", detected ? real(latest_.fault_flow_m3_s) : nullptr},
                  {"alpha_apparent", detected ? real(1.0 - latest_.fault_loe) : nullptr}};
    j["rt"] = loop_->rt_outcome().fifo;
    j["rt_detail"] = loop_->rt_outcome().describe();
    j["driver"] = std::string(driver_->name());
    j["cycles"] = loop_->cycles();
    j["overruns"] = loop_->overruns();
    j["period_ms"] = config_.loop.period_ms;
    j["uptime_s"] = static_cast<double>(monotonic_ns() - started_ns_) * 1e-9;
    j["telemetry"] = {{"clients", telemetry_->stats().clients},
                      {"lines_published", telemetry_->stats().lines_published},
                      {"lines_lost", telemetry_->stats().lines_lost},
                      {"clients_dropped", telemetry_->stats().clients_dropped},
                      {"ring_dropped", loop_->telemetry_dropped()}};
    j["latency_us"] = {{"p50", lat.p50_us}, {"p99", lat.p99_us}, {"p999", lat.p999_us}, {"max", lat.max_us}};
    j["compute_us"] = {{"p50", comp.p50_us}, {"p99", comp.p99_us}, {"max", comp.max_us}};
    const drivers::BusLimits limits = driver_->bus_limits();
    j["bus"] = {{"babbling", latest_.bus.babbling},
                {"babble_events", latest_.bus.babble_events},
                {"sensor_frames_hz", latest_.bus.sensor_frames_hz},
                {"rx_bound_hits", latest_.bus.rx_bound_hits},
                {"rx_overflows", latest_.bus.rx_overflows},
                {"max_rx_per_cycle", limits.max_rx_per_cycle},
                {"rcvbuf_bytes", limits.rcvbuf_bytes}};
    j["config"] = options_.config_path.string();
    return j;
  }

  void on_tick() {
    drain_events();
    drain_telemetry();
    const std::uint64_t cycles = loop_->cycles();
    if (!ready_sent_ && cycles > 0) {
      notifier_.ready(state_status(loop_->state(), latest_.mode, latest_.x_m, latest_.xref_m));
      ready_sent_ = true;
      spdlog::info("ready: the RT loop runs");
    }
    const std::int64_t now = monotonic_ns();
    // WATCHDOG=1 only while the RT loop makes progress: driven by its cycle
    // counter, so a stuck loop with a healthy I/O thread is still caught.
    const std::int64_t wd = notifier_.watchdog_interval_ns();
    if (wd > 0 && now - last_watchdog_ns_ >= wd) {
      if (cycles != watchdog_cycles_) {
        notifier_.watchdog();
        watchdog_cycles_ = cycles;
        last_watchdog_ns_ = now;
        if (watchdog_withheld_) spdlog::info("RT loop progressing again: watchdog pings resumed");
        watchdog_withheld_ = false;
      } else if (!watchdog_withheld_) {
        spdlog::error("RT loop made no progress for {} ms: withholding the watchdog ping", (now - last_watchdog_ns_) / 1000000);
        watchdog_withheld_ = true;
      }
    }
    if (const auto held = overrun_log_.poll(now)) log_overrun(*held);
    if (stop_at_ns_ != 0 && now >= stop_at_ns_) {
      spdlog::info("--duration reached: stopping");
      stopping_ = true;
    }
  }

  void drain_events() {
    LoopEvent e;
    while (event_ring_.pop(e)) {
      switch (e.type) {
        case LoopEvent::Type::state_changed: {
          journal::Fields f;
          f.event = journal::kSafetyTransition;
          f.state = control::to_string(e.to);
          f.from = control::to_string(e.from);
          f.cycle = e.cycle;
          if (e.to == control::SafetyState::running) {
            journal::log_event(lvl::info, f,
                               fmt::format("safety: {} -> {} (cycle {})", f.from, f.state, e.cycle));
          } else {
            journal::log_event(lvl::warn, f,
                               fmt::format("safety: {} -> {} (cycle {}): pump flow 0", f.from, f.state, e.cycle));
          }
          notifier_.status(state_status(e.to, latest_.mode, latest_.x_m, latest_.xref_m));
          break;
        }
        case LoopEvent::Type::overrun:
          last_overrun_cycle_ = e.cycle;
          if (const auto r = overrun_log_.add(e.count, monotonic_ns())) log_overrun(*r);
          break;
        case LoopEvent::Type::command_applied:
        case LoopEvent::Type::command_rejected: {
          const bool applied = e.type == LoopEvent::Type::command_applied;
          journal::Fields f;
          f.event = journal::kCommand;
          f.command = command_name(e.command);
          f.result = applied ? "applied" : "rejected";
          f.cycle = e.cycle;
          journal::log_event(applied ? lvl::info : lvl::warn, f,
                             fmt::format("command {} {}", f.command, applied ? "applied" : "rejected by the loop"));
          break;
        }
        case LoopEvent::Type::fault_detected:
        case LoopEvent::Type::fault_cleared: {
          const bool detected = e.type == LoopEvent::Type::fault_detected;
          journal::Fields f;
          f.event = journal::kFaultDetected;
          f.result = detected ? "detected" : "cleared";
          f.cycle = e.cycle;
          if (detected) {
            f.extra = {{"LOST_FLOW_M3_S", fmt::format("{:.6g}", e.value_a)},
                       {"ALPHA_APPARENT", fmt::format("{:.4f}", 1.0 - e.value_b)}};
            journal::log_event(lvl::warn, f,
                               fmt::format("fault detected (cycle {}): lost flow {:.3g} L/min, apparent alpha {:.3f}",
                                           e.cycle, e.value_a * 6.0e4, 1.0 - e.value_b));
          } else {
            journal::log_event(lvl::info, f, fmt::format("fault cleared (cycle {})", e.cycle));
          }
          break;
        }
        case LoopEvent::Type::telemetry_dropped: break;
        case LoopEvent::Type::babbling_started:
        case LoopEvent::Type::babbling_ended: {
          const bool started = e.type == LoopEvent::Type::babbling_started;
          journal::Fields f;
          f.event = journal::kBabbling;
          f.result = started ? "started" : "ended";
          f.cycle = e.cycle;
          f.extra = {{"EPISODE", std::to_string(e.count)},
                     {"SENSOR_FRAMES_HZ", fmt::format("{:.0f}", e.sensor_frames_hz)}};
          if (started) {
            journal::log_event(
                lvl::warn, f,
                fmt::format("bus: a node is babbling on the level sensor's ID 0x{:03X} ({}: {:.0f} frames/s there, the "
                            "sensor sends {} Hz; episode {}, cycle {}): pump flow 0 while it lasts",
                            config_.driver.socketcan.level_sensor_id,
                            e.babble_cause == drivers::BabbleCause::bound
                                ? fmt::format("the receive bound of {} frames was hit {} cycles in a row",
                                              driver_->bus_limits().max_rx_per_cycle,
                                              config_.driver.socketcan.babble_bound_cycles)
                                : fmt::format("more than {} times the sensor's rate",
                                              config_.driver.socketcan.babble_rate_factor),
                            e.sensor_frames_hz, config_.plant.sensor_rate_hz, e.count, e.cycle));
          } else {
            journal::log_event(lvl::info, f,
                               fmt::format("bus: the babbling on the level sensor's ID 0x{:03X} stopped (episode {}, "
                                           "cycle {}); the pump runs again after {} good samples",
                                           config_.driver.socketcan.level_sensor_id, e.count, e.cycle,
                                           config_.safety.recovery_samples));
          }
          break;
        }
      }
    }
  }

  void log_overrun(const WindowedCount::Report& r) {
    journal::Fields f;
    f.event = journal::kOverrun;
    f.cycle = last_overrun_cycle_;
    f.state = control::to_string(loop_->state());
    f.skipped = r.count;
    if (r.first) {
      journal::log_event(lvl::warn, f,
                         fmt::format("RT loop overrun: {} cycle(s) skipped (total {})", r.count, loop_->overruns()));
    } else {
      journal::log_event(lvl::warn, f,
                         fmt::format("RT loop overrun: {} cycle(s) skipped in the last {} s (total {})", r.count,
                                     (r.since_ns + 500'000'000) / 1'000'000'000, loop_->overruns()));
    }
  }

  void drain_telemetry() {
    // One summary per drain (every 5 ms), not per line: each walks both
    // 20001-bin histograms, and the figures are "since start" anyway.
    bool have_timing = false;
    TimingSummary timing;
    TelemetrySample s;
    while (telemetry_ring_.pop(s)) {
      latest_ = s;
      if (s.cycle % decimation_ != 0) continue;
      if (!have_timing) {
        const LatencySummary lat = loop_->latency().summary();
        const LatencySummary comp = loop_->compute().summary();
        timing = TimingSummary{lat.p50_us, lat.p99_us, lat.max_us, comp.p99_us};
        have_timing = true;
      }
      // Published in batches: one send per client per batch instead of per
      // line (at 1 kHz and 256 clients, 256k sends/s otherwise).
      batch_ += encode_telemetry_line(s, seq_++, timing);
      if (++batch_lines_ == kPublishBatchLines) publish_batch();
    }
    publish_batch();
  }

  void publish_batch() {
    if (batch_lines_ == 0) return;
    telemetry_->publish(batch_);
    batch_.clear();
    batch_lines_ = 0;
  }

  static nlohmann::json histogram_json(const LatencyHistogram& h) {
    nlohmann::json bins = nlohmann::json::array();
    std::uint64_t total = 0;
    for (std::size_t b = 0; b < LatencyHistogram::kBins; ++b) {
      const std::uint64_t n = h.bin_count(b);
      if (n == 0) continue;
      bins.push_back({b, n});
      total += n;
    }
    return {{"bin_us", 1},
            {"overflow_from_us", LatencyHistogram::kBins - 1},
            {"count", total},
            {"max_ns", h.max_ns()},
            {"bins", std::move(bins)}};
  }

  // After shutdown(): the RT thread has ended, so the histograms are final.
  bool write_stats(const std::string& path) const {
    const TelemetryServerStats t = telemetry_->stats();
    nlohmann::json j;
    j["period_ms"] = config_.loop.period_ms;
    j["rt"] = loop_->rt_outcome().fifo;
    j["rt_detail"] = loop_->rt_outcome().describe();
    j["cycles"] = loop_->cycles();
    j["overruns"] = loop_->overruns();
    j["uptime_s"] = static_cast<double>(monotonic_ns() - started_ns_) * 1e-9;
    j["latency"] = histogram_json(loop_->latency());
    j["compute"] = histogram_json(loop_->compute());
    j["telemetry"] = {{"clients_accepted", t.clients_accepted},
                      {"clients_refused", t.clients_refused},
                      {"clients_dropped", t.clients_dropped},
                      {"clients_closed", t.clients_closed},
                      {"lines_published", t.lines_published},
                      {"bytes_sent", t.bytes_sent},
                      {"lines_lost", t.lines_lost},
                      {"max_client_pending_bytes", t.max_client_pending_bytes},
                      {"ring_dropped", loop_->telemetry_dropped()}};
    std::ofstream out(path);
    out << j.dump() << '\n';
    out.close();
    if (!out) {
      spdlog::error("--stats-out {}: write failed", path);
      return false;
    }
    spdlog::info("loop statistics written to {}", path);
    return true;
  }

  void shutdown() {
    notifier_.stopping();
    if (loop_) {
      loop_->request_stop();
      loop_->join();  // its last cycle commands flow 0 and deactivates the driver
      drain_events();
      if (const auto held = overrun_log_.flush(monotonic_ns())) log_overrun(*held);
      drain_telemetry();
      spdlog::info("stopped after {} cycles, {} overruns; last pump command flow 0", loop_->cycles(), loop_->overruns());
    }
  }

  config::Config config_;
  DaemonOptions options_;
  std::unique_ptr<drivers::Driver> driver_;
  SpscRing<TelemetrySample> telemetry_ring_{kTelemetryRing};
  SpscRing<RtCommand> command_ring_{kCommandRing};
  SpscRing<LoopEvent> event_ring_{kEventRing};
  std::unique_ptr<RtLoop> loop_;
  Fd epoll_;
  Fd signal_fd_;
  Fd timer_fd_;
  std::unique_ptr<TelemetryServer> telemetry_;
  std::unique_ptr<CommandServer> commands_;
  Notifier notifier_;
  TelemetrySample latest_{};
  std::uint64_t seq_{0};
  std::string batch_;
  std::size_t batch_lines_{0};
  std::uint64_t decimation_{1};
  bool stopping_{false};
  bool ready_sent_{false};
  std::int64_t started_ns_{0};
  std::int64_t stop_at_ns_{0};
  std::int64_t last_watchdog_ns_{0};
  std::uint64_t watchdog_cycles_{0};
  bool watchdog_withheld_{false};
  WindowedCount overrun_log_{kOverrunLogIntervalNs};
  std::uint64_t last_overrun_cycle_{0};
};

}  // namespace

int run_daemon(const config::Config& config, const DaemonOptions& options) {
  IoLoop io(config, options);
  return io.run();
}

}  // namespace tank::daemon
