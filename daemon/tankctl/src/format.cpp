#include "format.hpp"

#include <cmath>
#include <cstdio>

#include "tank/control/diagnosis_types.hpp"
#include "tank/control/safety.hpp"

namespace tank::tankctl {

using nlohmann::json;

std::string string_or_unknown(const json& j, const char* key) {
  if (!j.contains(key) || !j[key].is_string()) return "?";
  return j[key].get<std::string>();
}

std::string faults_text(const json& j) {
  if (!j.contains("faults") || !j["faults"].is_array()) return "?";
  std::string out;
  for (const auto& f : j["faults"]) {
    if (!out.empty()) out += ',';
    out += f.is_string() ? f.get<std::string>() : f.dump();
  }
  return out.empty() ? "-" : out;
}

double number_or_nan(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return std::nan("");
  return j[key].get<double>();
}

std::string format_number(const char* format, double v) {
  if (!std::isfinite(v)) return "-";
  char out[64];
  std::snprintf(out, sizeof out, format, v);
  return out;
}

std::string mm_text(double m) { return format_number("%.1f mm", m * 1e3); }
std::string l_min_text(double m3_s) { return format_number("%.2f L/min", m3_s * 6e4); }

std::string duration_text(double s) {
  if (!std::isfinite(s) || s < 0) return "-";
  const auto total = static_cast<long long>(s);
  const long long d = total / 86400;
  const long long h = total % 86400 / 3600;
  const long long m = total % 3600 / 60;
  const long long sec = total % 60;
  char out[64];
  if (d > 0) {
    std::snprintf(out, sizeof out, "%lldd %02lldh %02lldm %02llds", d, h, m, sec);
  } else if (h > 0) {
    std::snprintf(out, sizeof out, "%lldh %02lldm %02llds", h, m, sec);
  } else if (m > 0) {
    std::snprintf(out, sizeof out, "%lldm %02llds", m, sec);
  } else {
    std::snprintf(out, sizeof out, "%.1f s", s);
  }
  return out;
}

namespace {

const json& object_at(const json& j, const char* key) {
  static const json empty = json::object();
  return j.is_object() && j.contains(key) && j[key].is_object() ? j[key] : empty;
}

// The magnitude of the isolated class, as the telemetry field table defines
// it; `brief` leaves out what the class's name already says.
std::string magnitude_text(const json& fault, const std::string& cls, bool brief = false) {
  const auto c = control::fault_class_from(cls);
  if (!c) return "";
  switch (*c) {
    case control::FaultClass::pump: return "alpha " + format_number("%.2f", number_or_nan(fault, "alpha"));
    case control::FaultClass::leak:
    case control::FaultClass::pump_or_leak:
      return (brief ? "" : "lost ") + l_min_text(number_or_nan(fault, "leak_flow_m3_s"));
    case control::FaultClass::sensor:
      return (brief ? "" : "offset ") + format_number("%+.1f mm", number_or_nan(fault, "sensor_offset_m") * 1e3);
    case control::FaultClass::unknown: return brief ? "" : "no structured residual explains it";
    case control::FaultClass::none: break;
  }
  return "";
}

}  // namespace

std::string state_text(const json& j) {
  const std::string state = string_or_unknown(j, "state");
  const auto s = control::safety_state_from(state);
  if (s && control::is_latched(*s)) return state + " (latched: tankctl acknowledge)";
  return state;
}

std::string pump_text(const json& j) {
  if (!j.is_object() || !j.contains("pump") || !j["pump"].is_object()) return "- (this tankd reports none)";
  const json& p = j["pump"];
  const double flow = number_or_nan(p, "flow_m3_s");
  if (!std::isfinite(flow)) return "- (no PumpStatus yet)";
  const double bits = number_or_nan(p, "fault_bits");
  char hex[16] = "-";
  if (std::isfinite(bits)) std::snprintf(hex, sizeof hex, "0x%02X", static_cast<unsigned>(bits));
  return "delivers " + l_min_text(flow) + ", report " + format_number("%.0f ms", number_or_nan(p, "age_ms")) +
         " old, fault bits " + hex + (std::isfinite(bits) && bits != 0.0 ? " (PUMP FAULT)" : "");
}

std::string diagnosis_text(const json& j) {
  const json& f = object_at(j, "fault");
  if (!f.contains("class") || !f["class"].is_string()) return "- (this tankd reports none)";
  const std::string cls = f["class"].get<std::string>();
  const std::string check = string_or_unknown(f, "sensor_check");
  std::string out = cls == "none" ? std::string("nothing isolated") : cls;
  const std::string m = magnitude_text(f, cls);
  if (!m.empty()) out += ": " + m;
  if (cls != "none") {
    out += ", onset t = " + format_number("%.1f", number_or_nan(f, "onset_s")) + " s, isolated t = " +
           format_number("%.1f", number_or_nan(f, "isolated_s")) + " s";
  }
  out += "; sensor check " + check;
  return out;
}

std::string residuals_text(const json& j) {
  const json& r = object_at(j, "residual");
  if (r.empty()) return "- (this tankd reports none)";
  std::string out = "pump " + format_number("%+.2f L/min", number_or_nan(r, "pump_m3_s") * 6e4) + ", mass " +
                    format_number("%+.3f mm/s", number_or_nan(r, "mass_m_s") * 1e3) + ", jump " +
                    format_number("%.1f mm", number_or_nan(r, "jump_m") * 1e3);
  const double twin = number_or_nan(r, "twin_level_m");
  if (std::isfinite(twin)) out += ", twin level " + mm_text(twin);
  return out;
}

std::string diagnosis_brief(const json& j) {
  const json& f = object_at(j, "fault");
  if (!f.contains("class") || !f["class"].is_string()) return "-";
  const std::string cls = f["class"].get<std::string>();
  const std::string check = string_or_unknown(f, "sensor_check");
  if (cls == "none") return check == "ok" ? "-" : "sensor " + check;
  const std::string m = magnitude_text(f, cls, true);
  std::string out = cls;
  if (!m.empty()) out += " " + m;
  if (check != "ok") out += " " + check;
  return out;
}

}  // namespace tank::tankctl
