// docs/configuration.md's generated blocks, from the key and fault tables.
#include <map>
#include <sstream>
#include <string>
#include <string_view>

#include "reference.hpp"

#include "tank/cli/generated_files.hpp"
#include "tank/config/fault_table.hpp"
#include "tank/config/keys.hpp"

namespace tank::config::reference {

namespace cfg = tank::config;

namespace {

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
  std::string s = "| key | in | type | unit | default | valid | meaning |\n|---|---|---|---|---|---|---|\n";
  for (const auto& k : cfg::scenario_keys()) {
    std::string valid = k.type == "number" ? range_text(k.range) : "";
    if (k.max_items > 0) valid = "at most " + std::to_string(k.max_items) + " entries";
    if (valid.empty()) valid = "–";
    s += "| " + code(k.key) + " | " + (k.experiment_only ? "experiment" : "scenario, experiment") + " | " +
         md_cell(std::string(k.type)) + " | " + unit_or_dash(k.unit) + " | " +
         (k.required         ? std::string("required")
          : k.absent.empty() ? std::string("–")
                             : md_cell(std::string(k.absent))) +
         " | " + valid + " | " + md_cell(std::string(k.meaning)) + " |\n";
  }
  return s;
}

// The fields of one entry of a list-valued key (an experiment's setpoint and mode).
std::string md_entry_keys(const cfg::ScenarioKey& list) {
  std::string s = "| key | type | unit | default | valid | meaning |\n|---|---|---|---|---|---|\n";
  for (const auto& k : list.entries) {
    std::string valid;
    if (!k.choices.empty()) {
      for (auto c : k.choices) valid += (valid.empty() ? "\"" : ", \"") + std::string(c) + "\"";
      valid = code(valid);
    } else {
      valid = range_text(k.range);
    }
    if (!k.rule.empty()) valid += "; " + code(k.rule);
    s += "| " + code(k.key) + " | " + std::string(k.type) + " | " + unit_or_dash(k.unit) + " | " +
         (k.required         ? std::string("required")
          : k.absent.empty() ? std::string("–")
                             : md_cell(std::string(k.absent))) +
         " | " + md_cell(valid) + " | " + md_cell(std::string(k.meaning)) + " |\n";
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

std::string md_experiment_errors() {
  std::string s = "```\n";
  for (const auto& p : example_experiment_problems()) s += p + "\n";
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
  for (const auto& k : cfg::scenario_keys()) {
    if (!k.entries.empty()) blocks["entry-keys:" + std::string(k.key)] = md_entry_keys(k);
  }
  blocks["fault-keys"] = md_fault_keys();
  blocks["faults"] = md_fault_types(cfg::fault_types());
  blocks["bus-faults"] = md_fault_types(cfg::bus_fault_types());
  blocks["errors"] = md_errors();
  blocks["experiment-errors"] = md_experiment_errors();
  return blocks;
}

}  // namespace

// `doc` with every generated block's content replaced.
std::string rewrite_doc(const std::string& doc, const std::string& name_for_errors) {
  return tank::cli::rewrite_generated_blocks(doc, doc_blocks(), name_for_errors);
}

}  // namespace tank::config::reference
