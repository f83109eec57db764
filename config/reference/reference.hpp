// tank-config-reference's parts. text.cpp writes the tables' values, ranges
// and keys as a reader of the docs reads them; one writer per generated file
// uses it: markdown.cpp (docs/configuration.md's blocks), man_page.cpp
// (man/tankd.json.5), schema.cpp (config/tankd.schema.json,
// config/scenario.schema.json and config/experiment.schema.json); tank_config_reference.cpp is the command line.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "tank/config/keys.hpp"

namespace tank::config::reference {

// A generated file cannot be made: a malformed doc, a stale example.
struct GenerateError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// --- text.cpp ------------------------------------------------------------------

// The shortest text that reads back as v (0.0154, 60, 2e-5, 1e6).
std::string number_text(double v);
// [a, b], (a, b], >= a, < b or "finite".
std::string range_text(const Range& r);
// A JSON value as a reader of the docs writes it.
std::string value_text(const nlohmann::json& v);
std::string default_text(const KeySpec& k);
// What leaving the key at its default means, when the value alone does not say.
std::string default_note(const KeySpec& k);
std::string type_text(const KeySpec& k);
// The key's own range, without the rules that span keys.
std::string own_valid_text(const KeySpec& k);
// The rules that name the key.
std::vector<const ConfigRule*> rules_of(const KeySpec& k);
std::string reload_text(const KeySpec& k);
std::string unit_or_dash(std::string_view unit);
// The example problems the docs show, from the reader itself.
std::vector<std::string> example_problems();
// The same for an experiment file (over an empty config).
std::vector<std::string> example_experiment_problems();

// The example config the man page shows; it is checked to be valid.
inline constexpr const char* kExampleConfig = R"({
  "control": {"mode": "ftc", "setpoint_m": 0.4, "allowed_gids": [0]},
  "loop": {"period_ms": 10, "rt_priority": 80},
  "driver": {"type": "socketcan", "socketcan": {"interface": "can0"}}
})";

// --- the writers -------------------------------------------------------------

// markdown.cpp: `doc` with every generated block's content replaced; throws
// GenerateError naming name_for_errors and the line of a malformed block.
std::string rewrite_doc(const std::string& doc, const std::string& name_for_errors);
// man_page.cpp: tankd.json(5) in mdoc.
std::string man_page();
// schema.cpp: the JSON Schemas (2020-12) of tankd.json, of a scenario file and
// of an experiment file (a scenario's keys and its schedule).
std::string schema();
std::string scenario_schema();
std::string experiment_schema();

}  // namespace tank::config::reference
