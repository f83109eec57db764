#include "tank/monitor/metrics.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string_view>
#include <vector>

#include "tank/ipc/telemetry_fields.hpp"
#include "tank/sys/clock.hpp"

namespace tank::monitor {

namespace {

using ipc::FieldType;
using ipc::TelemetryField;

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
  void counter(std::string_view name, std::string_view help, double v) {
    family(name, "counter", help);
    sample(name, "", v);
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

// The metric families of the telemetry field table, in the order of their
// first row: rows that share a metric name are one family (one HELP and TYPE,
// from the first row) whose samples differ in their label.
struct Family {
  const ipc::Metric* metric;  // the first row's
  std::vector<const TelemetryField*> rows;
};

const std::vector<Family>& table_families() {
  static const std::vector<Family> families = [] {
    std::vector<Family> v;
    for (const TelemetryField& row : ipc::telemetry_fields()) {
      if (!row.metric.exported()) continue;
      const auto same = [&](const Family& f) { return f.metric->name == row.metric.name; };
      if (auto it = std::find_if(v.begin(), v.end(), same); it != v.end()) {
        it->rows.push_back(&row);
      } else {
        v.push_back({&row.metric, {&row}});
      }
    }
    return v;
  }();
  return families;
}

std::string_view type_name(ipc::MetricType t) { return t == ipc::MetricType::counter ? "counter" : "gauge"; }

// The samples of one row, as telemetry_fields.hpp's Metric says to read them;
// none while the line does not have the field.
void row_samples(Exposition& e, const TelemetryField& row, const Frame& f) {
  const ipc::Metric& m = row.metric;
  const std::string label = m.label_value.empty() ? std::string{} : Exposition::label_pair(m.label, m.label_value);
  switch (row.type()) {
    case FieldType::object: break;
    case FieldType::number:
      if (const double* v = f.get<double>(row)) e.sample(m.name, label, *v * m.scale);
      break;
    case FieldType::count:
      if (const std::uint64_t* v = f.get<std::uint64_t>(row)) {
        e.sample(m.name, label, static_cast<double>(*v) * m.scale);
      }
      break;
    case FieldType::flag:
      if (const bool* v = f.get<bool>(row)) e.sample(m.name, label, *v ? 1.0 : 0.0);
      break;
    case FieldType::name:
      // A state set: every value the row lists, the current one 1; a current
      // value beyond them (a newer tankd's) is listed too, while it lasts.
      if (const std::string* current = f.get<std::string>(row)) {
        for (std::string_view k : row.names) {
          e.sample(m.name, Exposition::label_pair(m.label, k), k == *current ? 1.0 : 0.0);
        }
        if (std::find(row.names.begin(), row.names.end(), *current) == row.names.end()) {
          e.sample(m.name, Exposition::label_pair(m.label, *current), 1.0);
        }
      }
      break;
    case FieldType::names:
      // 1 for each name the list holds, 0 for the row's others.
      if (const auto* listed = f.get<std::vector<std::string>>(row)) {
        const auto on = [&](std::string_view k) {
          return std::find(listed->begin(), listed->end(), k) != listed->end();
        };
        for (std::string_view k : row.names) e.sample(m.name, Exposition::label_pair(m.label, k), on(k) ? 1.0 : 0.0);
        for (const std::string& k : *listed) {
          if (std::find(row.names.begin(), row.names.end(), k) == row.names.end()) {
            e.sample(m.name, Exposition::label_pair(m.label, k), 1.0);
          }
        }
      }
      break;
  }
}

// Every family of the table the line has at least one field of.
void table_metrics(Exposition& e, const Frame& f) {
  for (const Family& family : table_families()) {
    if (std::none_of(family.rows.begin(), family.rows.end(), [&](const TelemetryField* r) { return f.has(*r); })) {
      continue;
    }
    e.family(family.metric->name, type_name(family.metric->type), family.metric->help);
    for (const TelemetryField* row : family.rows) row_samples(e, *row, f);
  }
}

// The fields the monitor reads for its own metrics.
const TelemetryField& seq_field() {
  static const TelemetryField& row = field("seq");
  return row;
}
const TelemetryField& latency_field() {  // µs
  static const TelemetryField& row = field("timing.latency_us");
  return row;
}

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
  const std::uint64_t* seq = f.get<std::uint64_t>(seq_field());
  const std::uint64_t* last_seq = last_.get<std::uint64_t>(seq_field());
  if (have_frame_ && seq != nullptr && last_seq != nullptr && *seq > *last_seq + 1) lines_lost_ += *seq - *last_seq - 1;
  last_ = f;
  have_frame_ = true;
  last_line_ns_ = now_ns;
  ++lines_;
  if (const double* latency_us = f.get<double>(latency_field()); latency_us != nullptr && *latency_us >= 0.0) {
    const double s = *latency_us * 1e-6;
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
  table_metrics(e, last_);
  return out;
}

}  // namespace tank::monitor
