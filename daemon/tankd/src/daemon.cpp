// tankd's wiring: the I/O thread's one epoll loop (signals, the 5 ms tick, the
// telemetry and command sockets) around the RT loop. This file builds the
// parts in order (driver, sockets and servers, RT loop), dispatches epoll's
// events to them and stops them in order; each part does one job in a file
// of its own.
#include "tank/daemon/daemon.hpp"

#include <pwd.h>
#include <sys/epoll.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <system_error>

#include <spdlog/spdlog.h>

#include "command_dispatch.hpp"
#include "event_log.hpp"
#include "reload.hpp"
#include "last_gasp.hpp"
#include "signals.hpp"
#include "status.hpp"
#include "tank/config/keys.hpp"
#include "tank/daemon/command_server.hpp"
#include "tank/daemon/driver_factory.hpp"
#include "tank/daemon/journal.hpp"
#include "tank/daemon/notify.hpp"
#include "tank/daemon/rt_loop.hpp"
#include "tank/daemon/telemetry_server.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/sys/clock.hpp"
#include "tank/sys/exit_codes.hpp"
#include "tank/sys/fd.hpp"
#include "telemetry_publisher.hpp"
#include "watchdog.hpp"

namespace tank::daemon {

namespace {

using namespace sys;  // clocks, exit codes, Fd
namespace lvl = spdlog::level;

constexpr std::size_t kTelemetryRing = 8192;  // > 8 s at 1 kHz of I/O-thread stall
constexpr std::size_t kCommandRing = 256;
constexpr std::size_t kEventRing = 1024;
constexpr std::int64_t kIoTickNs = 5'000'000;  // the I/O thread drains the rings every 5 ms

// The uid of user `name` (getpwnam_r), nothing when there is no such user.
std::optional<uid_t> uid_of_user(const std::string& name) {
  std::vector<char> buf(16384);
  passwd pw{};
  passwd* found = nullptr;
  while (::getpwnam_r(name.c_str(), &pw, buf.data(), buf.size(), &found) == ERANGE && buf.size() < (1U << 20)) {
    buf.resize(buf.size() * 2);
  }
  if (found == nullptr) return std::nullopt;
  return pw.pw_uid;
}

// The telemetry socket's per-user limits: root, tankd's own user and
// monitor.user (resolved now, at start) are the reserved uids.
TelemetryPeerLimits telemetry_peer_limits(const config::Config& c) {
  TelemetryPeerLimits l;
  l.per_uid_max = c.telemetry.max_clients_per_uid;
  l.reserved_clients = c.telemetry.reserved_clients;
  l.reserved_uids = {0};
  if (::geteuid() != 0) l.reserved_uids.push_back(::geteuid());
  l.reserved_names = "root";
  if (const auto monitor = uid_of_user(c.monitor.user)) {
    l.reserved_uids.push_back(*monitor);
    l.reserved_names += " and " + c.monitor.user;
    spdlog::debug("telemetry: slots kept for root and {} (uid {})", c.monitor.user, *monitor);
  } else {
    spdlog::warn("telemetry: no user '{}' (monitor.user): its reserved slots are kept for root only", c.monitor.user);
  }
  return l;
}

journal::Fields driver_fields() {
  journal::Fields f;
  f.event = journal::kDriver;
  return f;
}

class IoLoop {
 public:
  IoLoop(const config::Config& config, const DaemonOptions& options)
      : config_(config),
        options_(options),
        config_path_(options.config_path.string()),
        reloader_(options.config_path, config_, [this](const RtCommand& c) { return command_ring_.push(c); }) {}

  IoLoop(const IoLoop&) = delete;
  IoLoop& operator=(const IoLoop&) = delete;
  ~IoLoop() { last_gasp::arm(nullptr); }  // before driver_ goes

  int run() {
    if (!signals_.block()) {
      spdlog::critical("pthread_sigmask: {}", std::strerror(errno));
      return kExitSoftware;
    }
    if (const int rc = take_bus_lock(); rc != kExitOk) return rc;
    if (const int rc = make_driver_or_fail(); rc != kExitOk) return rc;
    if (options_.stats_out && !std::ofstream(*options_.stats_out)) {
      spdlog::critical("--stats-out {}: cannot create the file: {}", *options_.stats_out, std::strerror(errno));
      return kExitCantCreate;
    }
    if (const int rc = open_sockets(); rc != kExitOk) return rc;
    if (const int rc = start_loop(); rc != kExitOk) return rc;

    const int rc = event_loop();
    shutdown();
    if (options_.stats_out && !write_stats(*options_.stats_out, status_sources())) {
      return rc == kExitOk ? kExitCantCreate : rc;
    }
    return rc;
  }

 private:
  // One commander per bus (driver_factory.hpp), before the driver sends anything.
  int take_bus_lock() {
    const std::optional<std::string> name = bus_lock_name(config_);
    if (!name) return kExitOk;
    try {
      bus_lock_ = BusLock(*name, "driver.socketcan.interface " + config_.driver.socketcan.interface);
    } catch (const BusLockError& e) {
      journal::log_event(lvl::critical, driver_fields(), e.what());
      return e.held() ? kExitCantCreate : kExitSoftware;
    }
    return kExitOk;
  }

  int make_driver_or_fail() {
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
    return kExitOk;
  }

  // The epoll set (signals, tick) and the two servers on their sockets.
  int open_sockets() {
    std::string telemetry_path = config_.telemetry.socket;
    std::string control_path = config_.commands.socket;
    if (options_.runtime_dir) {
      telemetry_path = *options_.runtime_dir + "/telemetry.sock";
      control_path = *options_.runtime_dir + "/control.sock";
    }

    epoll_ = Fd(::epoll_create1(EPOLL_CLOEXEC));
    const bool signals_open = signals_.open();
    timer_fd_ = Fd(::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC));
    if (!epoll_ || !signals_open || !timer_fd_) {
      spdlog::critical("epoll/signalfd/timerfd: {}", std::strerror(errno));
      return kExitSoftware;
    }
    add_fd(signals_.fd());
    add_fd(timer_fd_.get());
    if (bus_lock_.fd() >= 0) add_fd(bus_lock_.fd());

    dispatcher_ = std::make_unique<CommandDispatcher>(
        config_, driver_->fault_injector() != nullptr,
        CommandDispatcher::Hooks{
            [this] { return status_json(status_sources()); },
            [this](const std::string& origin) { return reload(origin); },
            [this] { return commands_ ? commands_->current_peer() : nullptr; },
            [this](const config::LiveExperiment& e, const std::string& origin) { return start_experiment(e, origin); },
            [this] { return abort_experiment(); },
            [this] { return running_experiment(); }});
    const std::vector<uid_t> uids = resolve_allowed_uids(config_.commands);
    const std::vector<gid_t> gids = resolve_allowed_gids(config_.commands);  // absent: the daemon's own group
    try {
      // Modes set explicitly (the service runs with UMask=0077). connect() on a
      // Unix socket needs write permission on it: 0666 lets everyone read
      // telemetry; 0660 leaves commands to the daemon's group (and root), and
      // SO_PEERCRED is checked on top.
      telemetry_ = std::make_unique<TelemetryServer>(epoll_.get(), telemetry_path, 0666, config_.telemetry.max_clients,
                                                     config_.telemetry.client_buffer_bytes);
      telemetry_->set_peer_limits(telemetry_peer_limits(config_));
      commands_ = std::make_unique<CommandServer>(
          epoll_.get(), control_path, 0660, uids, gids,
          [this](std::string_view line) { return dispatcher_->handle(line); },
          [this](const RtCommand& c) { return command_ring_.push(c); },
          [](const std::string& notice) { spdlog::warn("{}", notice); });
    } catch (const std::system_error& e) {
      spdlog::critical("socket: {}", e.what());
      return kExitCantCreate;
    }
    spdlog::info("telemetry on {}, commands on {}", telemetry_path, control_path);
    return kExitOk;
  }

  // The RT loop and what drains its rings; then the tick.
  int start_loop() {
    try {
      loop_ = std::make_unique<RtLoop>(config_, *driver_, LoopChannels{telemetry_ring_, command_ring_, event_ring_});
    } catch (const std::invalid_argument& e) {
      // The config reader makes the law's and the diagnosis's checks too
      // (config_rules.cpp): reaching this is a check it lacks.
      spdlog::critical("configuration rejected by the RT loop's controller or diagnosis: {}", e.what());
      return kExitConfig;
    }
    publisher_ = std::make_unique<TelemetryPublisher>(telemetry_ring_, *loop_, *telemetry_, config_);
    events_ = std::make_unique<EventLog>(event_ring_, config_, *driver_, *loop_, [this](control::SafetyState to) {
      notifier_.status(notify_status(to, publisher_->latest()));
    });
    // An acknowledge is answered once the loop has applied it: only the loop knows what was latched.
    events_->set_on_acknowledge([this](const CommandResult& r) { commands_->complete_oldest(r.response, r.ok); });
    try {
      driver_->activate(monotonic_ns());
    } catch (const drivers::DriverError& e) {
      journal::log_event(lvl::critical, driver_fields(), fmt::format("driver activate: {}", e.what()));
      return kExitUnavailable;
    }
    journal::log_event(lvl::info, driver_fields(), fmt::format("driver {} active", driver_->name()));
    // From here a fatal signal sends the pump flow 0 before tankd dies.
    if (!last_gasp::install()) spdlog::warn("sigaction: {}: no flow 0 on a fatal signal", std::strerror(errno));
    last_gasp::arm(driver_.get());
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
    watchdog_.start(started_ns_);
    if (options_.duration_s) stop_at_ns_ = started_ns_ + static_cast<std::int64_t>(*options_.duration_s * 1e9);

    itimerspec its{};
    its.it_interval.tv_nsec = kIoTickNs;
    its.it_value.tv_nsec = kIoTickNs;
    ::timerfd_settime(timer_fd_.get(), 0, &its, nullptr);
    return kExitOk;
  }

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
        if (fd == signals_.fd()) {
          signals_.drain([this](SignalFd::Request r, const char* name) {
            if (r == SignalFd::Request::stop) {
              stopping_ = true;
            } else {
              reload(name);
            }
          });
        } else if (fd == bus_lock_.fd()) {
          bus_lock_.on_readable();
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

  void on_tick() {
    events_->drain();
    publisher_->drain();
    const std::uint64_t cycles = loop_->cycles();
    watchdog_.ready_once(cycles, [this] { return notify_status(loop_->state(), publisher_->latest()); });
    const std::int64_t now = monotonic_ns();
    watchdog_.tick(now, cycles);
    events_->poll(now);
    commands_->expire(now);
    dispatcher_->poll_log(now);
    if (stop_at_ns_ != 0 && now >= stop_at_ns_) {
      spdlog::info("--duration reached: stopping");
      stopping_ = true;
    }
  }

  // SIGHUP and {"cmd":"reload"} both come here; `origin` says which, for the
  // log. systemd hears RELOADING=1 (with MONOTONIC_USEC=) first and READY=1
  // when it is done either way.
  ReloadResult reload(const std::string& origin) {
    if (const std::optional<std::string> running = running_experiment()) {
      // Its run is recorded against the configuration it started with
      // (experiment_start's reply): no reload under it, SIGHUP included.
      ReloadResult r;
      r.config_path = config_path_;
      r.problems.push_back(fmt::format("a reload is refused while the experiment \"{}\" runs: its run is recorded "
                                       "against the configuration it started with (tankctl experiment abort ends it)",
                                       *running));
      journal::Fields f;
      f.event = journal::kReload;
      f.result = "rejected";
      journal::log_event(lvl::err, f, fmt::format("{}: {}", origin, r.problems.front()));
      return r;
    }
    notifier_.reloading(monotonic_ns() / 1000);
    ReloadResult r = reloader_.reload(origin);
    notifier_.reloaded(notify_status(loop_->state(), publisher_->latest()));
    return r;
  }

  // experiment_start, judged valid: handed to the RT loop through its slot
  // (experiment_slot.hpp), which its next cycle starts.
  CommandResult start_experiment(const config::LiveExperiment& e, const std::string& origin) {
    // Refusals of the daemon's state (not of the file): plain errors.
    auto refuse = [](const std::string& why) {
      CommandResult r;
      r.ok = false;
      r.response = error_response(why);
      return r;
    };
    if (!loop_) return refuse("the RT loop is not running");
    if (const std::optional<std::string> running = running_experiment()) {
      return refuse(fmt::format("an experiment is already running: \"{}\" (run {}); tankctl "
                                              "experiment abort ends it",
                                              *running, loop_->experiment_slot().run()));
    }
    const control::SafetyState state = loop_->state();
    if (control::is_fault(state)) {
      return refuse(fmt::format("the safety layer is in the fault state {}: an experiment would be aborted at once "
                                "(fix the cause, tankctl acknowledge if latched)",
                                control::to_string(state)));
    }
    ExperimentSlot& slot = loop_->experiment_slot();
    ExperimentPlan* plan = slot.claim();
    if (plan == nullptr) return refuse("an experiment is already running");
    plan->schedule = e.experiment;
    plan->fault_count = std::min(e.scenario.faults.size(), plan->faults.size());
    for (std::size_t i = 0; i < plan->fault_count; ++i) plan->faults[i] = e.scenario.faults[i];
    plan->emulate = driver_->fault_injector() == nullptr && plan->fault_count > 0;
    plan->duration_s = e.scenario.duration_s;
    plan->config_setpoint_m = config_.control.setpoint_m;
    plan->config_mode = config_.control.mode;
    const std::uint64_t run = plan->run;
    const char* faults = plan->fault_count == 0 ? "none" : plan->emulate ? "emulated" : "injected";
    experiment_name_ = e.scenario.name;
    slot.publish();  // the plan is the loop's from here
    journal::Fields f;
    f.event = journal::kExperiment;
    f.result = "requested";
    f.extra = {{"EXPERIMENT_RUN", std::to_string(run)}, {"EXPERIMENT", experiment_name_}};
    journal::log_event(lvl::info, f,
                       fmt::format("experiment {} \"{}\" ({}) handed to the RT loop: {} s, {} setpoint entries, {} "
                                   "law switches, {} faults ({})",
                                   run, experiment_name_, origin, e.scenario.duration_s, e.experiment.setpoint_count,
                                   e.experiment.mode_count, e.scenario.faults.size(), faults));
    nlohmann::ordered_json o;
    o["ok"] = true;
    o["cmd"] = "experiment_start";
    o["run"] = run;
    o["name"] = experiment_name_;
    o["duration_s"] = e.scenario.duration_s;
    o["faults"] = faults;
    // What the run folder records (tankctl experiment run): the
    // configuration the run starts with, every key as it runs (after a
    // reload, a mix that is in no file), and where it was read from.
    o["config_source"] = config_path_;
    o["config"] = config::config_document(config_);
    CommandResult r;
    r.response = o.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    return r;
  }

  CommandResult abort_experiment() {
    CommandResult r;
    if (!loop_ || !loop_->experiment_slot().request_abort()) {
      r.ok = false;
      r.response = error_response("no experiment is running: nothing to abort");
      return r;
    }
    nlohmann::ordered_json o;
    o["ok"] = true;
    o["cmd"] = "experiment_abort";
    o["run"] = loop_->experiment_slot().run();
    o["name"] = experiment_name_;
    r.response = o.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    return r;
  }

  std::optional<std::string> running_experiment() const {
    if (!loop_) return std::nullopt;
    const ExperimentSlot::State s = loop_->experiment_slot().state();
    if (s == ExperimentSlot::State::free) return std::nullopt;
    return experiment_name_;
  }

  StatusSources status_sources() const {
    return StatusSources{config_, config_path_, *loop_, *driver_, *telemetry_, publisher_->latest(), started_ns_};
  }

  void shutdown() {
    notifier_.stopping();
    if (loop_) {
      loop_->request_stop();
      loop_->join();  // its last cycle commands flow 0 and deactivates the driver
      last_gasp::arm(nullptr);
      events_->drain();
      events_->flush(monotonic_ns());
      if (dispatcher_) dispatcher_->flush_log(monotonic_ns());
      publisher_->drain();
      spdlog::info("stopped after {} cycles, {} overruns; last pump command flow 0", loop_->cycles(), loop_->overruns());
    }
  }

  config::Config config_;
  DaemonOptions options_;
  std::string config_path_;
  std::string experiment_name_;  // the running or last experiment's (I/O thread)
  SpscRing<TelemetrySample> telemetry_ring_{kTelemetryRing};
  SpscRing<RtCommand> command_ring_{kCommandRing};
  SpscRing<LoopEvent> event_ring_{kEventRing};
  SignalFd signals_;
  Notifier notifier_;
  Watchdog watchdog_{notifier_};
  Reloader reloader_;
  std::unique_ptr<drivers::Driver> driver_;
  std::unique_ptr<RtLoop> loop_;
  std::unique_ptr<TelemetryPublisher> publisher_;
  std::unique_ptr<EventLog> events_;
  Fd epoll_;
  Fd timer_fd_;
  BusLock bus_lock_;  // one commander per bus: held until the process ends
  std::unique_ptr<CommandDispatcher> dispatcher_;
  std::unique_ptr<TelemetryServer> telemetry_;
  std::unique_ptr<CommandServer> commands_;
  bool stopping_{false};
  std::int64_t started_ns_{0};
  std::int64_t stop_at_ns_{0};
};

}  // namespace

int run_daemon(const config::Config& config, const DaemonOptions& options) {
  IoLoop io(config, options);
  return io.run();
}

}  // namespace tank::daemon
