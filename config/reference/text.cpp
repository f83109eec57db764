// The key and fault tables' values, ranges and keys as text (reference.hpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "reference.hpp"
#include "tank/config/config.hpp"
#include "tank/config/json_reader.hpp"
#include "tank/config/keys.hpp"

namespace tank::config::reference {

namespace cfg = tank::config;

// The shortest text that reads back as v, plain between 1e-4 and 1e6 and
// with a short exponent outside: 0.0154, 60, 2e-5, 1e6.
std::string number_text(double v) {
  char buf[64];
  int digits = 1;
  for (; digits < 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*e", digits - 1, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  const int exponent = v == 0.0 ? 0 : static_cast<int>(std::floor(std::log10(std::fabs(v))));
  if (exponent >= -4 && exponent < 6) {
    std::snprintf(buf, sizeof buf, "%.*f", std::max(0, digits - 1 - exponent), v);
    return buf;
  }
  std::snprintf(buf, sizeof buf, "%.*e", digits - 1, v);
  std::string s = buf;
  const auto e = s.find('e');
  std::string mantissa = s.substr(0, e);
  std::string exp_digits = s.substr(e + 1);
  const bool negative = exp_digits[0] == '-';
  exp_digits.erase(0, exp_digits.find_first_not_of("+-0"));
  return mantissa + "e" + (negative ? "-" : "") + (exp_digits.empty() ? "0" : exp_digits);
}

std::string range_text(const cfg::Range& r) {
  const bool lo_inf = std::isinf(r.lo);
  const bool hi_inf = std::isinf(r.hi);
  if (lo_inf && hi_inf) return "finite";
  if (hi_inf) return (r.lo_open ? "> " : ">= ") + number_text(r.lo);
  if (lo_inf) return (r.hi_open ? "< " : "<= ") + number_text(r.hi);
  return std::string(r.lo_open ? "(" : "[") + number_text(r.lo) + ", " + number_text(r.hi) + (r.hi_open ? ")" : "]");
}

// A JSON value as a reader of the docs writes it: numbers as number_text,
// arrays with ", ".
std::string value_text(const nlohmann::json& v) {
  if (v.is_number_float()) return number_text(v.get<double>());
  if (v.is_array()) {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i == 0 ? "" : ", ") + value_text(v[i]);
    return s + "]";
  }
  return v.dump();
}

std::string default_text(const cfg::KeySpec& k) {
  const nlohmann::json d = cfg::default_value(k);
  if (d.is_null()) return "absent";
  std::string s = value_text(d);
  if (k.hex) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "0x%llX", d.get<unsigned long long>());
    s = std::string(buf) + " (" + s + ")";
  }
  return s;
}

// What leaving the key at its default means, when the value alone does not say.
std::string default_note(const cfg::KeySpec& k) { return std::string(k.absent_means); }

std::string type_text(const cfg::KeySpec& k) {
  switch (k.type()) {
    case cfg::KeyType::number:
    case cfg::KeyType::optional_number: return "number";
    case cfg::KeyType::integer: return "integer";
    case cfg::KeyType::unsigned64: return "integer";
    case cfg::KeyType::boolean: return "boolean";
    case cfg::KeyType::string: return "string";
    case cfg::KeyType::choice: return "string";
    case cfg::KeyType::id_list:
    case cfg::KeyType::optional_id_list: return "array of integers";
    case cfg::KeyType::coeffs3:
    case cfg::KeyType::optional_coeffs3: return "array of 3 numbers";
  }
  return "";
}

// The key's own range, without the rules that span keys.
std::string own_valid_text(const cfg::KeySpec& k) {
  switch (k.type()) {
    case cfg::KeyType::number:
    case cfg::KeyType::optional_number: return range_text(k.range);
    case cfg::KeyType::integer:
      return "integer in [" + std::to_string(k.int_min) + ", " + std::to_string(k.int_max) + "]";
    case cfg::KeyType::unsigned64: return "integer in [0, 2^64 - 1]";
    case cfg::KeyType::boolean: return "true or false";
    case cfg::KeyType::string:
      return k.max_length > 0 ? std::to_string(k.min_length) + ".." + std::to_string(k.max_length) + " characters"
                              : "string";
    case cfg::KeyType::choice: {
      std::string s;
      for (auto c : k.choices) s += (s.empty() ? "\"" : ", \"") + std::string(c) + "\"";
      return s;
    }
    case cfg::KeyType::id_list:
    case cfg::KeyType::optional_id_list: return "ids in [0, " + std::to_string(cfg::kMaxId) + "]";
    case cfg::KeyType::coeffs3:
    case cfg::KeyType::optional_coeffs3: return "3 finite numbers";
  }
  return "";
}

std::vector<const cfg::ConfigRule*> rules_of(const cfg::KeySpec& k) {
  std::vector<const cfg::ConfigRule*> rules;
  for (const auto& rule : cfg::config_rules()) {
    if (std::find(rule.keys.begin(), rule.keys.end(), k.path) != rule.keys.end()) rules.push_back(&rule);
  }
  return rules;
}

std::string reload_text(const cfg::KeySpec& k) { return k.reloadable ? "applied on reload" : "needs a restart"; }

std::string unit_or_dash(std::string_view unit) { return unit.empty() ? "–" : std::string(unit); }

// The example problems the docs show, from the reader itself.
std::vector<std::string> example_problems() {
  std::vector<std::string> lines;
  for (const char* doc : {R"({"control": {"setpont_m": 0.4}})", R"({"loop": {"period_ms": 0.1}})",
                          R"({"safety": {"level_high_high_m": 0.5}})"}) {
    try {
      (void)cfg::parse_config(doc, "/etc/tankd/tankd.json");
    } catch (const cfg::ConfigError& e) {
      for (const auto& p : e.problems()) lines.push_back(p);
    }
  }
  return lines;
}

std::vector<std::string> example_experiment_problems() {
  constexpr const char* kDoc = R"({"duration_s": 240, "setpoint": [{"at_s": 0, "m": 0.2, "ramp": 10},
    {"at_s": 120, "m": 0.6}, {"at_s": 120, "m": 0.3}], "mode": [{"at_s": 0, "law": "pid"}]})";
  try {
    (void)cfg::parse_experiment("{}", "tankd.json", kDoc, "staircase.json");
  } catch (const cfg::ConfigError& e) {
    return e.problems();
  }
  return {};
}

}  // namespace tank::config::reference
