#include "tank/monitor/telemetry_frame.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

namespace tank::monitor {

namespace {

using nlohmann::json;

const json* member(const json& o, const char* key) {
  if (!o.is_object()) return nullptr;
  const auto it = o.find(key);
  return it == o.end() ? nullptr : &*it;
}

// A number (null and anything else: absent). Non-finite numbers cannot come
// from JSON; tankd writes them as null.
std::optional<double> number(const json& o, const char* key) {
  const json* v = member(o, key);
  if (v == nullptr || !v->is_number()) return std::nullopt;
  return v->get<double>();
}

std::optional<std::uint64_t> count(const json& o, const char* key) {
  const json* v = member(o, key);
  if (v == nullptr) return std::nullopt;
  if (v->is_number_unsigned()) return v->get<std::uint64_t>();
  if (v->is_number_integer() && v->get<std::int64_t>() >= 0) return static_cast<std::uint64_t>(v->get<std::int64_t>());
  return std::nullopt;
}

std::optional<bool> boolean(const json& o, const char* key) {
  const json* v = member(o, key);
  if (v == nullptr || !v->is_boolean()) return std::nullopt;
  return v->get<bool>();
}

std::string name(const json& o, const char* key) {
  const json* v = member(o, key);
  if (v == nullptr || !v->is_string()) return {};
  const auto& s = v->get_ref<const std::string&>();
  return is_label_name(s) ? s : std::string{};
}

}  // namespace

bool is_label_name(std::string_view s) noexcept {
  if (s.empty() || s.size() > 32) return false;
  for (char c : s) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
  }
  return true;
}

ParsedLine parse_line(std::string_view line) {
  ParsedLine out;
  json j = json::parse(line.begin(), line.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    out.error = "not JSON";
    return out;
  }
  if (!j.is_object()) {
    out.error = "not a JSON object";
    return out;
  }
  if (const json* e = member(j, "error"); e != nullptr && !j.contains("seq")) {
    out.kind = ParsedLine::Kind::refused;
    out.error = e->is_string() ? e->get<std::string>() : e->dump();
    return out;
  }
  Frame& f = out.frame;
  f.schema_version = count(j, "v");
  f.seq = count(j, "seq");
  f.cycle = count(j, "cycle");
  f.t_s = number(j, "t");
  f.wall_s = number(j, "wall");
  f.state = name(j, "state");
  f.mode = name(j, "mode");
  f.law = name(j, "law");
  f.x_m = number(j, "x");
  f.xd_m = number(j, "xd");
  f.xref_m = number(j, "xref");
  f.u_nom_m3_s = number(j, "u_nom");
  f.u_add_m3_s = number(j, "u_add");
  f.u_m3_s = number(j, "u");
  f.flow_m3_s = number(j, "flow");
  f.v_m2 = number(j, "V");
  f.vdot_m2_s = number(j, "Vdot");
  f.sensor_age_ms = number(j, "sensor_age_ms");
  if (const json* faults = member(j, "faults"); faults != nullptr && faults->is_array()) {
    for (const json& v : *faults) {
      if (f.faults.size() >= kMaxNames) break;
      if (v.is_string() && is_label_name(v.get_ref<const std::string&>())) f.faults.push_back(v.get<std::string>());
    }
  }
  f.rt = boolean(j, "rt");
  if (const json* d = member(j, "driver"); d != nullptr && d->is_object()) {
    f.read_status = name(*d, "read");
    f.write_status = name(*d, "write");
    f.bus_state = name(*d, "bus_state");
    f.samples = count(*d, "samples");
    f.commands = count(*d, "commands");
    f.tx_dropped = count(*d, "tx_dropped");
    f.rx_discarded = count(*d, "rx_discarded");
    f.io_errors = count(*d, "io_errors");
    f.reattaches = count(*d, "reattaches");
    f.error_frames = count(*d, "error_frames");
    f.rx_bound_hits = count(*d, "rx_bound_hits");
    f.rx_overflows = count(*d, "rx_overflows");
    f.babbling = boolean(*d, "babbling");
    f.babble_events = count(*d, "babble_events");
    f.sensor_frames_hz = number(*d, "sensor_frames_hz");
    if (const json* e2e = member(*d, "e2e"); e2e != nullptr && e2e->is_object()) {
      for (const auto& [key, value] : e2e->items()) {
        if (f.e2e.size() >= kMaxNames) break;
        if (!is_label_name(key)) continue;
        if (auto n = count(*e2e, key.c_str())) f.e2e.emplace_back(key, *n);
      }
    }
  }
  if (const json* t = member(j, "timing"); t != nullptr && t->is_object()) {
    f.latency_us = number(*t, "latency_us");
    f.compute_us = number(*t, "compute_us");
    f.overruns = count(*t, "overruns");
    f.latency_p50_us = number(*t, "latency_p50_us");
    f.latency_p99_us = number(*t, "latency_p99_us");
    f.latency_max_us = number(*t, "latency_max_us");
    f.compute_p99_us = number(*t, "compute_p99_us");
  }
  f.delta_hat_m_s = number(j, "delta_hat");
  f.prediction_m = number(j, "P");
  if (const json* fault = member(j, "fault"); fault != nullptr && fault->is_object()) {
    f.fault_detected = boolean(*fault, "detected");
    f.fault_since_s = number(*fault, "since_s");
    f.fault_lost_flow_m3_s = number(*fault, "lost_flow_m3_s");
    f.fault_alpha_apparent = number(*fault, "alpha_apparent");
  }
  out.kind = ParsedLine::Kind::frame;
  return out;
}

}  // namespace tank::monitor
