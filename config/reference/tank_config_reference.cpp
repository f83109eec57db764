// tank-config-reference: the configuration reference, generated from the key
// and fault tables (config/src/keys.cpp, config/src/fault_table.cpp), so that
// the docs, the man page and the editors' schema cannot drift from the reader.
//
//   --doc FILE      FILE (docs/configuration.md) with its generated blocks
//                   (<!-- BEGIN GENERATED name --> ... <!-- END GENERATED name -->)
//                   rewritten, on stdout; the prose around them is kept
//   --man           man/tankd.json.5 (mdoc) on stdout
//   --schema        config/tankd.schema.json (JSON Schema 2020-12) on stdout
//   --scenario-schema  config/scenario.schema.json on stdout
//   --write DIR     rewrites these four files under the source tree DIR
//   --check DIR     exit 1, naming each file and how to regenerate it, when a
//                   committed file differs from what the tables give
//   --validate F..  parses each F as tankd.json: "F: valid" or its problems
//                   (exit 78), for the tests that compare schema and reader
//   --validate-scenario F..  the same for scenario files
//
// Not installed: a build and test tool.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "tank/config/config.hpp"
#include "tank/config/fault_table.hpp"
#include "tank/config/json_reader.hpp"
#include "tank/config/keys.hpp"

namespace {

namespace cfg = tank::config;
using nlohmann::ordered_json;

constexpr const char* kDocPath = "docs/configuration.md";
constexpr const char* kManPath = "man/tankd.json.5";
constexpr const char* kSchemaPath = "config/tankd.schema.json";
constexpr const char* kScenarioSchemaPath = "config/scenario.schema.json";
// The man page's date: the last change of its text (not of the tables).
constexpr const char* kManDate = "December 15, 2026";
constexpr int kExitConfig = 78;

// --- Formatting -------------------------------------------------------------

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

// The example config the man page shows; it is checked to be valid.
constexpr const char* kExampleConfig = R"({
  "control": {"mode": "ftc", "setpoint_m": 0.4, "allowed_gids": [0]},
  "loop": {"period_ms": 10, "rt_priority": 80},
  "driver": {"type": "socketcan", "socketcan": {"interface": "can0"}}
})";

// --- Markdown -----------------------------------------------------------------

std::string md_cell(std::string s) {
  std::string out;
  for (char ch : s) {
    if (ch == '|') out += '\\';
    out += ch;
  }
  return out;
}

std::string code(std::string_view s) { return "`" + std::string(s) + "`"; }

std::string md_keys(std::string_view section) {
  std::string s = "| key | unit | default | valid | reload | meaning |\n|---|---|---|---|---|---|\n";
  for (const auto& k : cfg::config_keys()) {
    if (k.section() != section) continue;
    std::string def = cfg::default_value(k).is_null() ? default_text(k) : code(default_text(k));
    if (const std::string note = default_note(k); !note.empty()) def += " (" + note + ")";
    std::string valid = own_valid_text(k);
    if (k.type() == cfg::KeyType::choice) valid = code(valid);
    for (const auto* rule : rules_of(k)) valid += "; " + code(rule->text);
    s += "| " + code(k.path) + " | " + md_cell(unit_or_dash(k.unit)) + " | " + md_cell(def) + " | " + md_cell(valid) +
         " | " + (k.reloadable ? "yes" : "restart") + " | " + md_cell(std::string(k.meaning)) + " |\n";
  }
  return s;
}

std::string md_rules() {
  std::string s = "| rule | checked | why |\n|---|---|---|\n";
  for (const auto& rule : cfg::config_rules()) {
    const std::string when = rule.section.empty() ? "on the whole config, once every key is valid"
                                                  : "after " + code(rule.section) + " is read";
    s += "| " + code(rule.text) + " | " + md_cell(when) + " | " + md_cell(std::string(rule.why)) + " |\n";
  }
  return s;
}

std::string md_scenario_keys() {
  std::string s = "| key | type | unit | default | valid | meaning |\n|---|---|---|---|---|---|\n";
  for (const auto& k : cfg::scenario_keys()) {
    std::string valid = k.type == "number" ? range_text(k.range) : "";
    if (k.max_items > 0) valid = "at most " + std::to_string(k.max_items) + " entries";
    if (valid.empty()) valid = "–";
    s += "| " + code(k.key) + " | " + md_cell(std::string(k.type)) + " | " + unit_or_dash(k.unit) + " | " +
         (k.required         ? std::string("required")
          : k.absent.empty() ? std::string("–")
                             : md_cell(std::string(k.absent))) +
         " | " + valid + " | " + md_cell(std::string(k.meaning)) + " |\n";
  }
  return s;
}

std::string md_fault_keys() {
  std::string s = "| key | type | unit | default | valid | meaning |\n|---|---|---|---|---|---|\n";
  for (const auto& k : cfg::fault_object_keys()) {
    std::string valid = k.type == "number" ? range_text(k.range) : "–";
    if (!k.rule.empty()) valid += "; " + code(k.rule);
    s += "| " + code(k.key) + " | " + std::string(k.type) + " | " + unit_or_dash(k.unit) + " | " +
         (k.required         ? std::string("required")
          : k.absent.empty() ? std::string("–")
                             : std::string(k.absent)) +
         " | " + valid + " | " + md_cell(std::string(k.meaning)) + " |\n";
  }
  return s;
}

template <typename Table>
std::string md_fault_types(const Table& table) {
  std::string s = "| `type` | parameters | effect |\n|---|---|---|\n";
  for (const auto& kind : table) {
    std::string params;
    for (const auto& p : kind.params) {
      if (!params.empty()) params += "; ";
      params += code(p.key) + " (" + (p.unit.empty() ? "" : std::string(p.unit) + ", ") +
                (p.required ? "required" : "optional") + ", " + range_text(p.range) +
                (p.required ? "" : "; absent: " + std::string(p.absent)) + "): " + std::string(p.meaning);
    }
    if (params.empty()) params = "none";
    s += "| " + code(kind.name) + " | " + md_cell(params) + " | " + md_cell(std::string(kind.effect)) + " |\n";
  }
  return s;
}

std::string md_errors() {
  std::string s = "```\n";
  for (const auto& p : example_problems()) s += "tankd: " + p + "\n";
  return s + "```\n";
}

// name -> generated text of every block docs/configuration.md must have.
std::map<std::string, std::string> doc_blocks() {
  std::map<std::string, std::string> blocks;
  for (const auto& section : cfg::config_sections()) {
    blocks["keys:" + std::string(section.path)] = md_keys(section.path);
  }
  blocks["rules"] = md_rules();
  blocks["scenario-keys"] = md_scenario_keys();
  blocks["fault-keys"] = md_fault_keys();
  blocks["faults"] = md_fault_types(cfg::fault_types());
  blocks["bus-faults"] = md_fault_types(cfg::bus_fault_types());
  blocks["errors"] = md_errors();
  return blocks;
}

struct GenerateError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// `doc` with every generated block's content replaced.
std::string rewrite_doc(const std::string& doc, const std::string& name_for_errors) {
  const auto blocks = doc_blocks();
  std::map<std::string, int> seen;
  std::istringstream in(doc);
  std::string out;
  std::string line;
  int line_no = 0;
  constexpr std::string_view kBegin = "<!-- BEGIN GENERATED ";
  constexpr std::string_view kEnd = "<!-- END GENERATED ";
  while (std::getline(in, line)) {
    ++line_no;
    out += line + "\n";
    if (!line.starts_with(kBegin)) {
      if (line.starts_with(kEnd)) {
        throw GenerateError(name_for_errors + ":" + std::to_string(line_no) + ": END without BEGIN: " + line);
      }
      continue;
    }
    const std::string name = line.substr(kBegin.size(), line.rfind(" -->") - kBegin.size());
    const auto it = blocks.find(name);
    if (it == blocks.end() || line != std::string(kBegin) + name + " -->") {
      throw GenerateError(name_for_errors + ":" + std::to_string(line_no) + ": unknown generated block: " + line);
    }
    ++seen[name];
    out += it->second;
    const std::string end = std::string(kEnd) + name + " -->";
    bool closed = false;
    while (std::getline(in, line)) {
      ++line_no;
      if (line == end) {
        out += line + "\n";
        closed = true;
        break;
      }
      if (line.starts_with(kBegin) || line.starts_with(kEnd)) {
        throw GenerateError(name_for_errors + ":" + std::to_string(line_no) + ": expected " + end + ", got " + line);
      }
    }
    if (!closed) throw GenerateError(name_for_errors + ": block " + name + " has no " + end);
  }
  std::string missing;
  for (const auto& [name, text] : blocks) {
    if (seen[name] == 0) missing += (missing.empty() ? "" : ", ") + name;
    if (seen[name] > 1) throw GenerateError(name_for_errors + ": block " + name + " appears more than once");
  }
  if (!missing.empty()) throw GenerateError(name_for_errors + ": missing generated blocks: " + missing);
  return out;
}

// --- Man page (mdoc) ------------------------------------------------------------

// Text for a roff text line: backslashes escaped, non-ASCII as \[uXXXX].
std::string roff(std::string_view s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto ch = static_cast<unsigned char>(s[i]);
    if (ch == '\\') {
      out += "\\e";
    } else if (ch < 0x80) {
      out += static_cast<char>(ch);
    } else {
      // Decode one UTF-8 sequence (the tables are UTF-8).
      unsigned cp = 0;
      int extra = 0;
      if ((ch & 0xE0) == 0xC0) {
        cp = ch & 0x1F;
        extra = 1;
      } else if ((ch & 0xF0) == 0xE0) {
        cp = ch & 0x0F;
        extra = 2;
      } else {
        cp = ch & 0x07;
        extra = 3;
      }
      for (int k = 0; k < extra && i + 1 < s.size(); ++k) cp = (cp << 6) | (static_cast<unsigned char>(s[++i]) & 0x3F);
      char buf[16];
      std::snprintf(buf, sizeof buf, "\\[u%04X]", cp);
      out += buf;
    }
  }
  // A text line must not start with a control character.
  if (!out.empty() && (out[0] == '.' || out[0] == '\'')) out = "\\&" + out;
  return out;
}

// A value or range on a text line: minus signs as \-.
std::string roff_value(const std::string& s) {
  std::string out = roff(s);
  std::string r;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const bool minus =
        out[i] == '-' && (i + 1 < out.size() && (std::isdigit(static_cast<unsigned char>(out[i + 1])) != 0));
    r += minus ? "\\-" : std::string(1, out[i]);
  }
  return r;
}

std::string man_page() {
  std::ostringstream m;
  m << ".\\\" Generated by tank-config-reference from config/src/keys.cpp and\n"
       ".\\\" config/src/fault_table.cpp; do not edit: cmake --build BUILD --target config-reference\n";
  m << ".Dd " << kManDate << "\n.Dt TANKD.JSON 5\n.Os\n";
  m << ".Sh NAME\n.Nm tankd.json\n.Nd configuration of tankd, tank-sim and tank-plant\n";
  m << ".Sh SYNOPSIS\n.Pa /etc/tankd/tankd.json\n";
  m << ".Sh DESCRIPTION\n"
       "The configuration of\n.Xr tankd 8 ,\n.Xr tank-sim 1\nand\n.Xr tank-plant 1\n"
       "is one JSON object of sections, each an object of keys.\n"
       "Every key is optional and has the default shown below;\n"
       "the shipped file sets a few of them to their defaults.\n"
       "At the top level\n.Ic $schema\nis allowed and ignored, as an editor's hint\n"
       "(tankd's source has JSON Schemas for editors:\n.Pa config/tankd.schema.json\nfor this file,\n.Pa "
       "config/scenario.schema.json\nfor scenario files).\n"
       ".Pp\n"
       "Loading validates the whole document and reports every problem at once,\n"
       "one line each, naming the key path and the value found.\n"
       "Unknown keys and duplicate keys are errors; a misspelt key names the key it was probably meant to be.\n"
       "A program that finds a problem prints it as\n.Dq Ar program : Ar problem\n"
       "and exits 78\n.Pq Dv EX_CONFIG ;\n"
       ".Xr tankd 8\nwith\n.Fl -check-config\nvalidates a file without running.\n"
       ".Pp\n"
       "On\n.Dv SIGHUP ,\n.Xr tankd 8\nre-reads and validates the file.\n"
       "If it is valid, the keys marked\n.Dq applied on reload\ntake effect at the next cycle\n"
       "(the file's setpoint and mode replace those set with\n.Xr tankctl 1 ) ;\n"
       "every other key needs a restart.\n"
       "An invalid file is rejected and the running configuration stays.\n"
       ".Pp\n"
       "Numbers are JSON numbers; an integer must be written without a fraction\n"
       "(10, not 10.0).\n"
       "Ranges are written\n.Li [a, b]\n(closed) and\n.Li (a, b]\n(open at a).\n";
  for (const auto& section : cfg::config_sections()) {
    m << ".Ss " << section.path << "\n" << roff(section.meaning) << ".\n.Bl -tag -width Ds\n";
    for (const auto& k : cfg::config_keys()) {
      if (k.section() != section.path) continue;
      m << ".It Ic " << k.path << "\n" << roff(k.meaning) << ".\n";
      m << ".br\n" << type_text(k);
      if (!k.unit.empty()) m << ", " << roff(k.unit);
      std::string valid = own_valid_text(k);
      for (const auto* rule : rules_of(k)) valid += "; " + std::string(rule->text);
      m << "; default " << roff_value(default_text(k));
      if (const std::string note = default_note(k); !note.empty()) m << " (" << roff(note) << ")";
      m << "; valid " << roff_value(valid) << "; " << reload_text(k) << ".\n";
    }
    m << ".El\n";
  }
  m << ".Ss Rules that span keys\n"
       "Checked once every key is valid, except the CAN IDs' rule, which is checked with its section.\n"
       ".Bl -bullet\n";
  for (const auto& rule : cfg::config_rules()) {
    m << ".It\n.Li " << roff(rule.text) << "\n.br\n" << roff(rule.why) << ".\n";
  }
  m << ".El\n";

  m << ".Sh FAULTS\n"
       "A scenario file\n.Pq Pa /usr/share/tankd/scenarios/*.json\n"
       "is one JSON object with these keys:\n.Bl -tag -width Ds\n";
  for (const auto& k : cfg::scenario_keys()) {
    m << ".It Ic " << k.key << "\n" << roff(k.meaning) << ".\n.br\n" << roff(k.type);
    if (!k.unit.empty()) m << ", " << roff(k.unit);
    if (k.required) m << "; required";
    if (!k.absent.empty()) m << "; default " << roff(k.absent);
    if (k.type == "number") m << "; valid " << roff_value(range_text(k.range));
    if (k.max_items > 0) m << "; at most " << k.max_items << " entries";
    m << ".\n";
  }
  m << ".El\n.Pp\nEvery fault object has:\n.Bl -tag -width Ds\n";
  for (const auto& k : cfg::fault_object_keys()) {
    m << ".It Ic " << k.key << "\n" << roff(k.meaning) << ".\n.br\n" << k.type;
    if (!k.unit.empty()) m << ", " << roff(k.unit);
    if (k.required) m << "; required";
    if (!k.absent.empty()) m << "; default " << roff(k.absent);
    if (k.type == "number") m << "; valid " << roff_value(range_text(k.range));
    if (!k.rule.empty()) m << " and " << roff(k.rule);
    m << ".\n";
  }
  m << ".El\n.Pp\n"
       "A fault is active for\n.Li start_s <= t < end_s .\n"
       "When faults overlap, the alphas multiply, and the leak areas and the additive flows F add up.\n"
       "A parameter of another fault type is an unknown key.\n"
       "The fault types of\n.Ic faults :\n.Bl -tag -width Ds\n";
  auto fault_rows = [&m](const auto& table) {
    for (const auto& kind : table) {
      m << ".It Ic " << kind.name << "\n" << roff(kind.effect) << ".\n";
      for (const auto& p : kind.params) {
        m << ".br\n.Ic " << p.key << " :\n" << roff(p.meaning) << "; number";
        if (!p.unit.empty()) m << ", " << roff(p.unit);
        m << "; " << (p.required ? "required" : "optional") << "; valid " << roff_value(range_text(p.range));
        if (!p.required) m << "; absent: " << roff(p.absent);
        m << ".\n";
      }
    }
  };
  fault_rows(cfg::fault_types());
  m << ".El\n.Pp\n"
       "The bus fault types of\n.Ic bus_faults ,\nwhich only\n.Xr tank-plant 1\ninjects\n"
       "(a parameter of another type is reported as only for that type):\n.Bl -tag -width Ds\n";
  fault_rows(cfg::bus_fault_types());
  m << ".El\n";

  m << ".Sh FILES\n.Bl -tag -width Ds\n"
       ".It Pa /etc/tankd/tankd.json\nthe configuration\n.Xr tankd 8\nreads by default.\n"
       ".It Pa /usr/share/tankd/scenarios/\nthe shipped scenario files.\n.El\n";

  m << ".Sh EXAMPLES\nA daemon on the rig's CAN bus, commands allowed to root's group:\n.Bd -literal -offset indent\n"
    << roff(kExampleConfig) << "\n.Ed\n.Pp\nValidating a file:\n.Bd -literal -offset indent\n"
    << "$ tankd --check-config --config /etc/tankd/tankd.json\ntankd: /etc/tankd/tankd.json is valid\n.Ed\n"
    << ".Pp\nProblems, as\n.Xr tankd 8\nreports them:\n.Bd -literal -offset indent\n";
  for (const auto& p : example_problems()) m << "tankd: " << roff(p) << "\n";
  m << ".Ed\n";
  m << ".Sh SEE ALSO\n.Xr tank-plant 1 ,\n.Xr tank-sim 1 ,\n.Xr tankctl 1 ,\n.Xr tankd 8\n";
  return m.str();
}

// --- JSON Schema ----------------------------------------------------------------

void range_keywords(ordered_json& s, const cfg::Range& r) {
  if (!std::isinf(r.lo)) s[r.lo_open ? "exclusiveMinimum" : "minimum"] = r.lo;
  if (!std::isinf(r.hi)) s[r.hi_open ? "exclusiveMaximum" : "maximum"] = r.hi;
}

ordered_json key_schema(const cfg::KeySpec& k) {
  ordered_json s;
  switch (k.type()) {
    case cfg::KeyType::number:
    case cfg::KeyType::optional_number:
      s["type"] = "number";
      range_keywords(s, k.range);
      break;
    case cfg::KeyType::integer:
      s["type"] = "integer";
      s["minimum"] = k.int_min;
      s["maximum"] = k.int_max;
      break;
    case cfg::KeyType::unsigned64:
      s["type"] = "integer";
      s["minimum"] = 0;
      s["maximum"] = std::numeric_limits<std::uint64_t>::max();
      break;
    case cfg::KeyType::boolean: s["type"] = "boolean"; break;
    case cfg::KeyType::string:
      s["type"] = "string";
      if (k.max_length > 0) {
        s["minLength"] = k.min_length;
        s["maxLength"] = k.max_length;
      }
      break;
    case cfg::KeyType::choice: {
      s["type"] = "string";
      ordered_json names = ordered_json::array();
      for (auto c : k.choices) names.push_back(std::string(c));
      s["enum"] = std::move(names);
      break;
    }
    case cfg::KeyType::id_list:
    case cfg::KeyType::optional_id_list:
      s["type"] = "array";
      s["items"] = {{"type", "integer"}, {"minimum", 0}, {"maximum", cfg::kMaxId}};
      break;
    case cfg::KeyType::coeffs3:
    case cfg::KeyType::optional_coeffs3:
      s["type"] = "array";
      s["items"] = {{"type", "number"}};
      s["minItems"] = 3;
      s["maxItems"] = 3;
      break;
  }
  const nlohmann::json d = cfg::default_value(k);
  if (!d.is_null()) s["default"] = ordered_json::parse(d.dump());
  std::string description = std::string(k.meaning);
  if (!k.unit.empty()) description += " [" + std::string(k.unit) + "]";
  for (const auto* rule : rules_of(k)) description += "; must hold: " + std::string(rule->text);
  if (const std::string note = default_note(k); !note.empty()) description += "; default: " + note;
  description += "; " + reload_text(k);
  s["description"] = description;
  return s;
}

ordered_json section_schema(const cfg::SectionSpec& section) {
  ordered_json s;
  s["type"] = "object";
  s["description"] = std::string(section.meaning);
  s["additionalProperties"] = false;
  ordered_json props = ordered_json::object();
  for (const auto& k : cfg::config_keys()) {
    if (k.section() == section.path) props[std::string(k.name())] = key_schema(k);
  }
  for (const auto& child : cfg::config_sections()) {
    if (child.parent() == section.path) props[std::string(child.name())] = section_schema(child);
  }
  s["properties"] = std::move(props);
  return s;
}

// The config's schema as an object (also the scenario schema's `overrides`).
ordered_json config_schema() {
  ordered_json s;
  s["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  s["title"] = "tankd.json";
  s["description"] =
      "Configuration of tankd, tank-sim and tank-plant (tankd.json(5)). Generated by tank-config-reference from "
      "config/src/keys.cpp; do not edit. Editors' aid: tankd's own checks are the reference (e.g. an integer "
      "written as 10.0 is rejected there).";
  s["type"] = "object";
  s["additionalProperties"] = false;
  ordered_json props = ordered_json::object();
  props["$schema"] = {{"description", "editors' hint; allowed and ignored"}};
  for (const auto& section : cfg::config_sections()) {
    if (section.parent().empty()) props[std::string(section.path)] = section_schema(section);
  }
  s["properties"] = std::move(props);
  return s;
}

std::string schema() { return config_schema().dump(2) + "\n"; }

ordered_json param_schema(const cfg::Range& range, std::string_view unit, std::string description) {
  ordered_json p;
  p["type"] = "number";
  range_keywords(p, range);
  if (!unit.empty()) description += " [" + std::string(unit) + "]";
  p["description"] = description;
  return p;
}

// One object of `faults` or `bus_faults`: the window keys, every type's
// parameters, and per type which parameters it requires and which it has not.
template <typename Table>
ordered_json fault_item_schema(const Table& table, std::string_view what) {
  ordered_json s;
  s["type"] = "object";
  s["description"] = "one " + std::string(what) + " (see tankd.json(5), FAULTS)";
  s["required"] = ordered_json::array({"type"});
  s["additionalProperties"] = false;
  ordered_json props = ordered_json::object();
  std::vector<std::string> params;
  for (const auto& k : cfg::fault_object_keys()) {
    ordered_json p;
    if (k.key == "type") {
      p["type"] = "string";
      ordered_json names = ordered_json::array();
      for (const auto& kind : table) names.push_back(std::string(kind.name));
      p["enum"] = std::move(names);
      p["description"] = std::string(k.meaning);
    } else if (k.type == "number") {
      std::string description = std::string(k.meaning);
      if (!k.rule.empty()) description += "; must hold: " + std::string(k.rule);
      if (!k.absent.empty()) description += "; default: " + std::string(k.absent);
      p = param_schema(k.range, k.unit, description);
      if (k.key == "start_s") p["default"] = 0;
    } else {
      p["description"] = std::string(k.meaning);
    }
    props[std::string(k.key)] = std::move(p);
  }
  for (const auto& kind : table) {
    for (const auto& param : kind.params) {
      const std::string key(param.key);
      if (std::find(params.begin(), params.end(), key) != params.end()) continue;
      params.push_back(key);
      std::string description = std::string(param.meaning) + " (type " + std::string(kind.name) + ")";
      if (!param.required) description += "; absent: " + std::string(param.absent);
      props[key] = param_schema(param.range, param.unit, description);
    }
  }
  s["properties"] = std::move(props);
  ordered_json rules = ordered_json::array();
  for (const auto& kind : table) {
    ordered_json then;
    ordered_json required = ordered_json::array();
    ordered_json others = ordered_json::object();
    for (const auto& key : params) {
      const auto& own = kind.params;
      const auto it = std::find_if(own.begin(), own.end(), [&key](const auto& p) { return p.key == key; });
      if (it == own.end()) {
        others[key] = false;
      } else if (it->required) {
        required.push_back(key);
      }
    }
    if (!required.empty()) then["required"] = std::move(required);
    if (!others.empty()) then["properties"] = std::move(others);
    if (then.empty()) continue;
    rules.push_back({{"if",
                      {{"properties", {{"type", {{"const", std::string(kind.name)}}}}},
                       {"required", ordered_json::array({"type"})}}},
                     {"then", std::move(then)}});
  }
  if (!rules.empty()) s["allOf"] = std::move(rules);
  return s;
}

std::string scenario_schema() {
  ordered_json s;
  s["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  s["title"] = "tankd scenario";
  s["description"] =
      "A scenario file of tank-sim, tank-plant and tankd's sim driver (tankd.json(5), FAULTS). Generated by "
      "tank-config-reference from config/src/keys.cpp and config/src/fault_table.cpp; do not edit. Editors' aid: "
      "the reader's checks are the reference (e.g. end_s > start_s is checked there only).";
  s["type"] = "object";
  s["additionalProperties"] = false;
  ordered_json props = ordered_json::object();
  ordered_json required = ordered_json::array();
  for (const auto& k : cfg::scenario_keys()) {
    ordered_json p;
    std::string description(k.meaning);
    if (!k.absent.empty()) description += "; default: " + std::string(k.absent);
    switch (k.role) {
      case cfg::ScenarioKeyRole::name: p["type"] = "string"; break;
      case cfg::ScenarioKeyRole::description:
      case cfg::ScenarioKeyRole::schema: break;
      case cfg::ScenarioKeyRole::duration: p = param_schema(k.range, k.unit, ""); break;
      case cfg::ScenarioKeyRole::overrides: p["$ref"] = "#/$defs/config"; break;
      case cfg::ScenarioKeyRole::faults:
        p["type"] = "array";
        p["maxItems"] = k.max_items;
        p["items"] = {{"$ref", "#/$defs/fault"}};
        break;
      case cfg::ScenarioKeyRole::bus_faults:
        p["type"] = "array";
        p["maxItems"] = k.max_items;
        p["items"] = {{"$ref", "#/$defs/bus_fault"}};
        break;
    }
    if (!k.unit.empty()) description += " [" + std::string(k.unit) + "]";
    p["description"] = description;
    if (k.required) required.push_back(std::string(k.key));
    props[std::string(k.key)] = std::move(p);
  }
  s["required"] = std::move(required);
  s["properties"] = std::move(props);
  ordered_json config = config_schema();
  config.erase("$schema");
  config["description"] = "a partial config, applied on top of the config file and validated like it";
  s["$defs"] = {{"config", std::move(config)},
                {"fault", fault_item_schema(cfg::fault_types(), "plant or sensor fault")},
                {"bus_fault", fault_item_schema(cfg::bus_fault_types(), "bus fault (tank-plant)")}};
  return s.dump(2) + "\n";
}

// --- Files ------------------------------------------------------------------------

std::optional<std::string> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void check_examples() {
  (void)cfg::parse_config(kExampleConfig, "the man page's example");  // throws when it went stale
  if (example_problems().size() != 3) throw GenerateError("the example problems changed in number");
}

// path relative to the source tree -> its generated text.
std::vector<std::pair<std::string, std::string>> generated(const std::string& dir) {
  const std::string doc_path = dir + "/" + kDocPath;
  const auto doc = read_file(doc_path);
  if (!doc) throw GenerateError(doc_path + ": cannot read (the prose around the generated blocks lives there)");
  return {{kDocPath, rewrite_doc(*doc, doc_path)},
          {kManPath, man_page()},
          {kSchemaPath, schema()},
          {kScenarioSchemaPath, scenario_schema()}};
}

// The first line where two texts differ, for the check's message.
std::string first_difference(const std::string& want, const std::string& have) {
  std::istringstream a(want);
  std::istringstream b(have);
  std::string la;
  std::string lb;
  for (int n = 1;; ++n) {
    const bool ga = static_cast<bool>(std::getline(a, la));
    const bool gb = static_cast<bool>(std::getline(b, lb));
    if (!ga && !gb) return "";
    if (!ga || !gb || la != lb) {
      return "line " + std::to_string(n) + ": generated \"" + (ga ? la : "<end>") + "\", committed \"" +
             (gb ? lb : "<end>") + "\"";
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "tank-config-reference: docs/configuration.md's tables, tankd.json(5) and tankd.schema.json from the "
      "config key and fault tables"};
  std::string doc;
  bool man = false;
  bool want_schema = false;
  bool want_scenario_schema = false;
  std::vector<std::string> validate_scenario;
  std::string write_dir;
  std::string check_dir;
  std::vector<std::string> validate;
  std::string hint = "cmake --build BUILD --target config-reference";
  auto* modes = app.add_option_group("mode")->require_option(1);
  modes->add_option("--doc", doc, "print FILE with its generated blocks rewritten");
  modes->add_flag("--man", man, "print man/tankd.json.5");
  modes->add_flag("--schema", want_schema, "print config/tankd.schema.json");
  modes->add_option("--write", write_dir, "rewrite the generated files under the source tree DIR");
  modes->add_option("--check", check_dir, "fail when a file under DIR differs from the generated one");
  modes->add_flag("--scenario-schema", want_scenario_schema, "print config/scenario.schema.json");
  modes->add_option("--validate", validate, "parse each FILE as tankd.json and report");
  modes->add_option("--validate-scenario", validate_scenario,
                    "parse each FILE as a scenario (over an empty config) and report");
  app.add_option("--regenerate-hint", hint, "the command --check names to regenerate");
  CLI11_PARSE(app, argc, argv);

  try {
    check_examples();
    if (!validate.empty()) {
      int rc = 0;
      for (const auto& f : validate) {
        try {
          (void)cfg::load_config(f);
          std::cout << f << ": valid\n";
        } catch (const cfg::ConfigError& e) {
          for (const auto& p : e.problems()) std::cout << f << ": " << p << "\n";
          rc = kExitConfig;
        }
      }
      return rc;
    }
    if (!validate_scenario.empty()) {
      int rc = 0;
      for (const auto& f : validate_scenario) {
        try {
          (void)cfg::parse_run("{}", "config", cfg::read_text_file(f), f);
          std::cout << f << ": valid\n";
        } catch (const cfg::ConfigError& e) {
          for (const auto& p : e.problems()) std::cout << f << ": " << p << "\n";
          rc = kExitConfig;
        }
      }
      return rc;
    }
    if (want_scenario_schema) {
      std::cout << scenario_schema();
      return 0;
    }
    if (!doc.empty()) {
      const auto text = read_file(doc);
      if (!text) throw GenerateError(doc + ": cannot read");
      std::cout << rewrite_doc(*text, doc);
      return 0;
    }
    if (man) {
      std::cout << man_page();
      return 0;
    }
    if (want_schema) {
      std::cout << schema();
      return 0;
    }
    if (!write_dir.empty()) {
      for (const auto& [path, text] : generated(write_dir)) {
        const std::string full = write_dir + "/" + path;
        if (read_file(full) == text) continue;
        std::ofstream out(full, std::ios::binary);
        out << text;
        if (!out.flush()) throw GenerateError(full + ": cannot write");
        std::cout << "tank-config-reference: wrote " << full << "\n";
      }
      return 0;
    }
    int rc = 0;
    for (const auto& [path, text] : generated(check_dir)) {
      const std::string full = check_dir + "/" + path;
      const auto have = read_file(full);
      if (have == text) {
        std::cout << "tank-config-reference: " << path << " is up to date\n";
        continue;
      }
      std::cerr << "tank-config-reference: " << path << " differs from what the tables give ("
                << (have ? first_difference(text, *have) : std::string("the file is missing")) << ")\n";
      rc = 1;
    }
    if (rc != 0) {
      std::cerr << "tank-config-reference: the tables (config/src/keys.cpp, config/src/fault_table.cpp) are the "
                   "source; regenerate with: "
                << hint << "\n";
    }
    return rc;
  } catch (const GenerateError& e) {
    std::cerr << "tank-config-reference: " << e.what() << "\n";
    return 1;
  } catch (const cfg::ConfigError& e) {
    std::cerr << "tank-config-reference: " << e.what() << "\n";
    return 1;
  }
}
