#include "tank/monitor/telemetry_client.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <spdlog/spdlog.h>
#include <cerrno>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string_view>
#include <system_error>
#include <type_traits>
#include <variant>
#include <vector>

#include "tank/ipc/line_reader.hpp"
#include "tank/ipc/unix_socket.hpp"
#include "tank/sys/clock.hpp"

namespace tank::monitor {

namespace {

using nlohmann::json;

// The fields a sample event carries: what the dashboard draws, under their
// telemetry paths (docs/monitoring.md, "The event stream").
// clang-format off
constexpr std::string_view kSampleEventFields[] = {
    "seq",           "wall_s",         "level_m",   "setpoint_m",
    "u_nom_m3_s",    "u_add_m3_s",     "u_m3_s",    "flow_m3_s",
    "v_m2",          "state",          "mode",      "faults",
    "delta_hat_m_s", "fault.detected", "fault.lost_flow_m3_s", "fault.alpha_apparent",
    "fault.class",   "fault.alpha",    "fault.leak_flow_m3_s", "fault.sensor_offset_m", "fault.sensor_check",
    "timing.latency_us", "timing.latency_p99_us", "timing.latency_max_us", "timing.overruns"};
// clang-format on

// The node at the dotted `path` under `root`, created with its objects.
json& node_at(json& root, std::string_view path) {
  json* node = &root;
  for (;;) {
    const auto dot = path.find('.');
    node = &(*node)[std::string(path.substr(0, dot))];
    if (dot == std::string_view::npos) return *node;
    path.remove_prefix(dot + 1);
  }
}

std::string sse(std::string_view event, const json& data) {
  std::string m = "event: ";
  m += event;
  m += "\ndata: ";
  m += data.dump(-1, ' ', false, json::error_handler_t::replace);
  m += "\n\n";
  return m;
}

constexpr std::int64_t kStatusEveryNs = 1'000'000'000;

}  // namespace

std::string sample_event(const Frame& f) {
  static const std::vector<const ipc::TelemetryField*> rows = [] {
    std::vector<const ipc::TelemetryField*> v;
    for (std::string_view path : kSampleEventFields) v.push_back(&field(path));
    return v;
  }();
  json d = json::object();
  for (const ipc::TelemetryField* row : rows) {
    // A field the line does not have is left out (the page tells an older
    // tankd's telemetry by what is missing).
    std::visit(
        [&](const auto& v) {
          if constexpr (!std::is_same_v<std::decay_t<decltype(v)>, std::monostate>) node_at(d, row->path) = v;
        },
        f[*row]);
  }
  return sse("sample", d);
}

std::string status_event(bool up, const std::string& reason, double wall_s) {
  return sse("status", json{{"up", up}, {"reason", reason}, {"wall_s", wall_s}});
}

TelemetryClient::TelemetryClient(TelemetryClientOptions options, MetricsStore& metrics, EventHub& events)
    : opt_(std::move(options)), metrics_(metrics), events_(events), stop_fd_(::eventfd(0, EFD_CLOEXEC)) {
  if (!stop_fd_) throw std::system_error(errno, std::generic_category(), "eventfd");
}

TelemetryClient::~TelemetryClient() { stop(); }

void TelemetryClient::start() {
  thread_ = std::thread([this] { run(); });
}

void TelemetryClient::stop() {
  if (!thread_.joinable()) return;
  const std::uint64_t one = 1;
  [[maybe_unused]] const ssize_t w = ::write(stop_fd_.get(), &one, sizeof one);
  thread_.join();
}

void TelemetryClient::run() {
  const std::int64_t event_period_ns = static_cast<std::int64_t>(1e9 / opt_.events_hz);
  const auto wall = [] { return static_cast<double>(sys::realtime_ns()) * 1e-9; };
  sys::Fd sock;
  ipc::LineReader reader(-1, opt_.max_line_bytes);
  std::string reason = "not connected yet";
  std::string logged_reason;
  std::int64_t next_attempt_ns = 0;
  std::int64_t next_event_ns = 0;
  std::int64_t next_status_ns = 0;
  std::optional<Frame> pending;  // the newest frame not yet sent as an event

  auto disconnect = [&](std::string why) {
    sock.reset();
    reader.reset(-1);
    pending.reset();
    metrics_.on_disconnected(sys::monotonic_ns());
    reason = std::move(why);
    spdlog::warn("telemetry: {}; retrying every {} ms", reason, opt_.retry_ms);
    logged_reason = reason;
    events_.push(status_event(false, reason, wall()));
    next_status_ns = sys::monotonic_ns() + kStatusEveryNs;
    next_attempt_ns = sys::monotonic_ns() + std::int64_t{opt_.retry_ms} * 1'000'000;
  };

  auto handle_line = [&](std::string_view line) {
    if (line.empty()) return;
    ParsedLine p = parse_line(line);
    switch (p.kind) {
      case ParsedLine::Kind::frame:
        metrics_.on_frame(p.frame, sys::monotonic_ns());
        pending = std::move(p.frame);
        break;
      case ParsedLine::Kind::refused:
        metrics_.on_refused();
        disconnect("tankd refused the telemetry client: " + p.error);
        break;
      case ParsedLine::Kind::invalid: metrics_.on_invalid_line(); break;
    }
  };

  for (;;) {
    const std::int64_t now = sys::monotonic_ns();
    if (!sock && now >= next_attempt_ns) {
      try {
        sock = ipc::connect_unix(opt_.socket_path);
        ipc::set_nonblocking(sock.get());
        reader.reset(sock.get());
        metrics_.on_connected(now);
        spdlog::info("telemetry: connected to {}", opt_.socket_path);
        logged_reason.clear();
        events_.push(status_event(true, "connected", wall()));
        next_event_ns = now;
      } catch (const std::system_error& e) {
        const int err = e.code().value();
        if (err == ENOENT || err == ECONNREFUSED) {
          reason = "tankd not running (" + std::string(err == ENOENT ? "no socket at " : "nobody listens at ") +
                   opt_.socket_path + ")";
        } else {
          reason = std::string("cannot connect to ") + opt_.socket_path + ": " + std::strerror(err);
        }
        if (reason != logged_reason) {
          spdlog::warn("telemetry: {}; retrying every {} ms", reason, opt_.retry_ms);
          logged_reason = reason;
        }
        next_attempt_ns = now + std::int64_t{opt_.retry_ms} * 1'000'000;
      }
    }
    if (!sock && now >= next_status_ns) {
      events_.push(status_event(false, reason, wall()));
      next_status_ns = now + kStatusEveryNs;
    }
    if (sock && pending && now >= next_event_ns) {
      events_.push(sample_event(*pending));
      pending.reset();
      // On the grid; after a pause longer than a period, a new grid from now.
      next_event_ns += event_period_ns;
      if (next_event_ns <= now) next_event_ns = now + event_period_ns;
    }

    pollfd fds[2] = {{stop_fd_.get(), POLLIN, 0}, {sock ? sock.get() : -1, POLLIN, 0}};
    std::int64_t wait_ns = 100'000'000;
    if (sock && pending) wait_ns = std::min(wait_ns, std::max<std::int64_t>(next_event_ns - now, 0));
    const int r = ::poll(fds, 2, static_cast<int>((wait_ns + 999'999) / 1'000'000));
    if (r < 0 && errno != EINTR) {
      spdlog::error("telemetry: poll: {}", std::strerror(errno));
      return;
    }
    if (fds[0].revents != 0) return;
    if (!sock || fds[1].revents == 0) continue;
    // Drain what is there (bounded per pass, so events and stop stay timely).
    for (int pass = 0; pass < 16 && sock; ++pass) {
      const ssize_t n = reader.fill();
      if (n == 0) {
        disconnect("tankd closed the telemetry connection");
        break;
      }
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) break;
        disconnect(std::string("telemetry read: ") + std::strerror(errno));
        break;
      }
      std::string_view line;
      while (sock) {  // a refusal line disconnects
        const ipc::LineReader::Result got = reader.take(line);
        if (got == ipc::LineReader::Result::none) break;
        if (got == ipc::LineReader::Result::too_long) {
          metrics_.on_invalid_line();
        } else {
          handle_line(line);
        }
      }
    }
  }
}

}  // namespace tank::monitor
