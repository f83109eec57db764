#include "tank/monitor/metrics.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <initializer_list>
#include <span>
#include <string_view>
#include <vector>

#include "tank/config/fault_table.hpp"
#include "tank/control/control_mode.hpp"
#include "tank/control/safety.hpp"
#include "tank/drivers/can_protocol.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/ipc/telemetry_json.hpp"
#include "tank/sys/clock.hpp"

namespace tank::monitor {

namespace {

// The names a state set always lists, from their tables (the safety states,
// the control modes, the law's and the driver's statuses, the CAN bus states,
// the fault types); a value a newer tankd sends beyond them is listed too,
// while it lasts.
// The faults telemetry's `faults` can list: the safety states that are
// faults, then the plant's fault types.
std::vector<std::string_view> fault_names() {
  std::vector<std::string_view> v;
  for (const auto& s : control::kSafetyStates) {
    if (s.fault) v.push_back(s.name);
  }
  for (const auto& t : config::fault_types()) v.push_back(t.name);
  return v;
}
constexpr std::span<const std::string_view> kSafetyStates = control::kSafetyStateNames;
constexpr std::span<const std::string_view> kModes = control::kControlModeNames;
const std::vector<std::string_view> kFaults = fault_names();
constexpr std::span<const std::string_view> kLawStatuses = control::kControlStatusNames;
constexpr std::span<const std::string_view> kDriverStatuses = drivers::kDriverStatusNames;
constexpr std::span<const std::string_view> kBusStates = drivers::can::kBusStateNames;

class Exposition {
 public:
  explicit Exposition(std::string& out) : out_(out) {}

  void family(std::string_view name, std::string_view type, std::string_view help) {
    out_ += "# HELP ";
    out_ += name;
    out_ += ' ';
    out_ += help;
    out_ += "\n# TYPE ";
    out_ += name;
    out_ += ' ';
    out_ += type;
    out_ += '\n';
  }
  // `labels` is "" or `key="value"` pairs without braces; values are
  // [a-z0-9_] names or numbers, which need no escaping.
  void sample(std::string_view name, std::string_view labels, double v) {
    out_ += name;
    if (!labels.empty()) {
      out_ += '{';
      out_ += labels;
      out_ += '}';
    }
    out_ += ' ';
    out_ += format_value(v);
    out_ += '\n';
  }
  void gauge(std::string_view name, std::string_view help, double v) {
    family(name, "gauge", help);
    sample(name, "", v);
  }
  void gauge(std::string_view name, std::string_view help, const std::optional<double>& v, double scale = 1.0) {
    if (v) gauge(name, help, *v * scale);
  }
  void counter(std::string_view name, std::string_view help, double v) {
    family(name, "counter", help);
    sample(name, "", v);
  }
  void counter(std::string_view name, std::string_view help, const std::optional<std::uint64_t>& v) {
    if (v) counter(name, help, static_cast<double>(*v));
  }
  // A state set: one series per known value (and `current` if unknown), the
  // current one 1, the others 0.
  void state_set(std::string_view name, std::string_view label, std::string_view help,
                 std::span<const std::string_view> known, const std::string& current) {
    if (current.empty()) return;
    family(name, "gauge", help);
    bool listed = false;
    for (std::string_view k : known) {
      sample(name, label_pair(label, k), k == current ? 1.0 : 0.0);
      listed = listed || k == current;
    }
    if (!listed) sample(name, label_pair(label, current), 1.0);
  }

  static std::string label_pair(std::string_view key, std::string_view value) {
    std::string s(key);
    s += "=\"";
    s += value;
    s += '"';
    return s;
  }

 private:
  std::string& out_;
};

}  // namespace

std::string format_value(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

void MetricsStore::on_connected(std::int64_t /*now_ns*/) {
  std::lock_guard lock(mu_);
  connected_ = true;
  have_frame_ = false;
  ++connects_;
}

void MetricsStore::on_disconnected(std::int64_t /*now_ns*/) {
  std::lock_guard lock(mu_);
  connected_ = false;
  have_frame_ = false;
}

void MetricsStore::on_frame(const Frame& f, std::int64_t now_ns) {
  std::lock_guard lock(mu_);
  // A seq gap on this connection: lines tankd published that this client
  // lost (it was too slow). A new connection starts a new count.
  if (have_frame_ && f.seq && last_.seq && *f.seq > *last_.seq + 1) lines_lost_ += *f.seq - *last_.seq - 1;
  last_ = f;
  have_frame_ = true;
  last_line_ns_ = now_ns;
  ++lines_;
  if (f.latency_us && *f.latency_us >= 0.0) {
    const double s = *f.latency_us * 1e-6;
    for (std::size_t i = 0; i < kLatencyBuckets_s.size(); ++i) {
      if (s <= kLatencyBuckets_s[i]) ++latency_buckets_[i];
    }
    ++latency_count_;
    latency_sum_s_ += s;
  }
}

void MetricsStore::on_invalid_line() {
  std::lock_guard lock(mu_);
  ++invalid_lines_;
}

void MetricsStore::on_refused() {
  std::lock_guard lock(mu_);
  ++refusals_;
}

bool MetricsStore::up() const {
  std::lock_guard lock(mu_);
  return connected_ && have_frame_;
}

std::uint64_t MetricsStore::lines() const {
  std::lock_guard lock(mu_);
  return lines_;
}

std::string MetricsStore::render(std::int64_t now_ns, const HttpStats& http) const {
  std::string out;
  out.reserve(16384);
  Exposition e(out);
  std::lock_guard lock(mu_);
  const bool up = connected_ && have_frame_;

  e.gauge("tank_up",
          "1 while tank-monitor is connected to tankd's telemetry socket and has received a line on "
          "this connection, else 0",
          up ? 1.0 : 0.0);
  // Before any line: the time since the monitor started, so that a
  // never-seen tankd looks stale too.
  const std::int64_t since_ns = lines_ > 0 ? last_line_ns_ : start_ns_;
  e.gauge("tank_telemetry_age_seconds",
          "seconds since the newest telemetry line was received (since tank-monitor started, before the first)",
          static_cast<double>(now_ns - since_ns) * 1e-9);
  e.counter("tank_telemetry_lines_total", "telemetry lines tank-monitor received", static_cast<double>(lines_));
  e.counter("tank_telemetry_lines_lost_total",
            "telemetry lines tankd published that tank-monitor did not receive (seq gaps)",
            static_cast<double>(lines_lost_));
  e.counter("tank_telemetry_invalid_lines_total", "telemetry lines that were not a JSON object, or too long",
            static_cast<double>(invalid_lines_));
  e.counter("tank_telemetry_connects_total", "connections tank-monitor made to the telemetry socket",
            static_cast<double>(connects_));
  e.counter("tank_telemetry_refusals_total", "times tankd refused the connection (too many telemetry clients)",
            static_cast<double>(refusals_));

  e.family("tank_loop_latency_seconds", "histogram",
           "wake-up latency of the RT loop's cycles that were published in telemetry (a sample at the telemetry "
           "rate, not every cycle)");
  for (std::size_t i = 0; i < kLatencyBuckets_s.size(); ++i) {
    e.sample("tank_loop_latency_seconds_bucket", "le=\"" + format_value(kLatencyBuckets_s[i]) + "\"",
             static_cast<double>(latency_buckets_[i]));
  }
  e.sample("tank_loop_latency_seconds_bucket", "le=\"+Inf\"", static_cast<double>(latency_count_));
  e.sample("tank_loop_latency_seconds_sum", "", latency_sum_s_);
  e.sample("tank_loop_latency_seconds_count", "", static_cast<double>(latency_count_));

  e.gauge("tank_monitor_sse_clients", "GET /events clients connected now", static_cast<double>(http.sse_clients));
  e.counter("tank_monitor_sse_clients_refused_total", "GET /events clients refused (monitor.max_clients reached)",
            static_cast<double>(http.sse_clients_refused));
  e.counter("tank_monitor_sse_clients_dropped_total", "GET /events clients dropped for falling behind the event ring",
            static_cast<double>(http.sse_clients_dropped));
  e.counter("tank_monitor_http_requests_total", "HTTP requests answered", static_cast<double>(http.requests));
  e.counter("tank_monitor_http_errors_total", "HTTP requests answered with an error (4xx, 5xx)",
            static_cast<double>(http.requests_rejected));
  e.family("tank_monitor_build_info", "gauge", "tank-monitor's version, as the label");
  e.sample("tank_monitor_build_info", "version=\"" TANK_VERSION "\"", 1.0);
  e.gauge("tank_monitor_start_time_seconds", "when tank-monitor started, as Unix time",
          static_cast<double>(sys::realtime_ns() - (sys::monotonic_ns() - start_ns_)) * 1e-9);

  if (!up) return out;
  const Frame& f = last_;
  e.gauge("tank_telemetry_schema_version", "the telemetry line's schema version (field v)",
          f.schema_version ? std::optional<double>(static_cast<double>(*f.schema_version)) : std::nullopt);
  e.gauge("tank_sample_timestamp_seconds", "CLOCK_REALTIME of the newest line's cycle (wall), as Unix time", f.wall_s);
  e.gauge("tank_level_meters", "level x the newest cycle used", f.x_m);
  e.gauge("tank_level_delayed_meters", "delayed level x(t - d) from the controller's history", f.xd_m);
  e.gauge("tank_setpoint_meters", "setpoint x_ref", f.xref_m);
  e.gauge("tank_u_nom_cubic_meters_per_second", "nominal law term u_nom (eq. 37)", f.u_nom_m3_s);
  e.gauge("tank_u_add_cubic_meters_per_second", "additive FTC term u_add (eq. 9)", f.u_add_m3_s);
  e.gauge("tank_law_output_cubic_meters_per_second", "law output u after saturation", f.u_m3_s);
  e.gauge("tank_pump_flow_cubic_meters_per_second", "flow commanded to the pump, after the safety layer", f.flow_m3_s);
  e.gauge("tank_lyapunov_square_meters", "Lyapunov function V = e^2/2 (eq. 36)", f.v_m2);
  e.gauge("tank_lyapunov_rate_square_meters_per_second", "the model's predicted dV/dt", f.vdot_m2_s);
  e.gauge("tank_sensor_age_seconds", "age of the level sample the cycle used", f.sensor_age_ms, 1e-3);
  if (f.rt) e.gauge("tank_loop_realtime", "1 when the RT thread runs under SCHED_FIFO, 0 best-effort", *f.rt ? 1 : 0);
  e.state_set("tank_safety_state", "state", "the safety layer's state (a state set: the current state is 1)",
              kSafetyStates, f.state);
  e.state_set("tank_control_mode", "mode", "the control law (a state set)", kModes, f.mode);
  e.state_set("tank_law_status", "status", "the control law's status this cycle (a state set)", kLawStatuses, f.law);
  e.state_set("tank_driver_read_status", "status", "result of the cycle's driver read (a state set)", kDriverStatuses,
              f.read_status);
  e.state_set("tank_driver_write_status", "status", "result of the cycle's pump command (a state set)", kDriverStatuses,
              f.write_status);
  e.state_set("tank_can_bus_state", "state", "the CAN bus state the driver last saw (a state set)", kBusStates,
              f.bus_state);
  // Faults: the safety state's fault and the plant's (sim ground truth).
  e.family("tank_fault_active", "gauge",
           "1 for each fault telemetry lists as active now (the safety state's, and the sim plant's ground truth)");
  for (std::string_view k : kFaults) {
    const bool on = std::find(f.faults.begin(), f.faults.end(), k) != f.faults.end();
    e.sample("tank_fault_active", Exposition::label_pair("fault", k), on ? 1.0 : 0.0);
  }
  for (const std::string& name : f.faults) {
    if (std::find(kFaults.begin(), kFaults.end(), name) == kFaults.end()) {
      e.sample("tank_fault_active", Exposition::label_pair("fault", name), 1.0);
    }
  }
  // The active FTC's estimate and detector (present only when tankd has them).
  e.gauge("tank_fault_estimate_meters_per_second", "the observer's lumped fault estimate delta_hat, as a level rate",
          f.delta_hat_m_s);
  e.gauge("tank_predicted_level_meters", "the predictor's level P one dead time ahead", f.prediction_m);
  if (f.fault_detected) {
    e.gauge("tank_fault_detected", "1 while the fault detector reports a fault", *f.fault_detected ? 1 : 0);
  }
  e.gauge("tank_fault_since_seconds", "fault.since_s of the detected fault, as telemetry gives it", f.fault_since_s);
  e.gauge("tank_fault_lost_flow_cubic_meters_per_second", "the detected fault as a lost pump flow",
          f.fault_lost_flow_m3_s);
  e.gauge("tank_fault_apparent_effectiveness_ratio", "the detected fault as an apparent pump effectiveness alpha",
          f.fault_alpha_apparent);

  e.gauge("tank_loop_latency_p50_seconds", "median wake-up latency since tankd started", f.latency_p50_us, 1e-6);
  e.gauge("tank_loop_latency_p99_seconds", "99th percentile of the wake-up latency since tankd started",
          f.latency_p99_us, 1e-6);
  e.gauge("tank_loop_latency_max_seconds", "largest wake-up latency since tankd started", f.latency_max_us, 1e-6);
  e.gauge("tank_loop_compute_p99_seconds", "99th percentile of the cycle's work since tankd started", f.compute_p99_us,
          1e-6);
  e.counter("tank_loop_cycles_total", "RT loop cycles since tankd started (the newest line's cycle)", f.cycle);
  e.counter("tank_loop_overruns_total", "cycles skipped because their deadline had passed, since tankd started",
            f.overruns);
  e.counter("tank_driver_samples_total", "level samples the driver delivered", f.samples);
  e.counter("tank_driver_commands_total", "pump commands written", f.commands);
  e.counter("tank_driver_rx_discarded_total", "older level frames superseded within one read", f.rx_discarded);
  e.counter("tank_driver_reattaches_total", "times the CAN interface came back and was attached again", f.reattaches);
  e.counter("tank_driver_rx_bound_hits_total", "cycles whose CAN drain stopped at driver.socketcan.max_rx_per_cycle",
            f.rx_bound_hits);
  e.counter("tank_driver_rx_overflows_total", "frames the kernel dropped on a full receive buffer (SO_RXQ_OVFL)",
            f.rx_overflows);
  if (f.babbling) e.gauge("tank_bus_babbling", "1 while a node babbles on the level sensor's ID", *f.babbling ? 1 : 0);
  e.counter("tank_bus_babble_events_total", "babbling-node episodes since tankd started", f.babble_events);
  e.gauge("tank_bus_sensor_frame_rate_hertz", "frames per second on the level sensor's ID, over the detector's window",
          f.sensor_frames_hz);
  if (f.tx_dropped || f.io_errors || f.error_frames) {
    e.family("tank_driver_errors_total", "counter", "driver errors by class");
    if (f.tx_dropped) e.sample("tank_driver_errors_total", "class=\"tx_dropped\"", static_cast<double>(*f.tx_dropped));
    if (f.io_errors) e.sample("tank_driver_errors_total", "class=\"io_error\"", static_cast<double>(*f.io_errors));
    if (f.error_frames) {
      e.sample("tank_driver_errors_total", "class=\"error_frame\"", static_cast<double>(*f.error_frames));
    }
  }
  bool e2e_family = false;
  for (const auto& [cls, n] : f.e2e) {
    if (cls == "lost_frames") continue;
    if (!e2e_family) {
      e.family("tank_e2e_errors_total", "counter",
               "level frames failing an end-to-end check, by IEC 61784-3 class (driver.e2e)");
      e2e_family = true;
    }
    e.sample("tank_e2e_errors_total", Exposition::label_pair("class", cls), static_cast<double>(n));
  }
  for (const auto& [cls, n] : f.e2e) {
    if (cls == "lost_frames") e.counter("tank_e2e_lost_frames_total", "level frames missing in counter jumps", n);
  }
  return out;
}

}  // namespace tank::monitor
