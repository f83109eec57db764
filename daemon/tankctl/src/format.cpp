#include "format.hpp"

#include <cmath>
#include <cstdio>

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

}  // namespace tank::tankctl
