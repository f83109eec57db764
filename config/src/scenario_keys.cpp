// The keys of a scenario file and of an experiment file (scenario_keys(),
// keys.hpp), with the fields of an experiment's schedule entries.
#include <cstdlib>

#include "tank/config/experiment.hpp"
#include "tank/config/faults.hpp"
#include "tank/config/keys.hpp"
#include "tank/control/control_mode.hpp"

namespace tank::config {

namespace {

// clang-format off
constexpr EntryKey kSetpointEntryKeys[] = {
    {.key = "at_s", .type = "number", .unit = "s", .required = true, .range = Range::non_negative(),
     .rule = "> the previous entry's at_s; < duration_s",
     .meaning = "when the step (or the ramp) starts, from the start of the run"},
    {.key = "m", .type = "number", .unit = "m", .required = true, .range = Range::closed(0.0, kCheckedLevelMax_m),
     .rule = "in [control.setpoint_min_m, control.setpoint_max_m] of the run's config (overrides applied)",
     .meaning = "the setpoint from then on (from the ramp's end), held until the next entry"},
    {.key = "ramp_s", .type = "number", .unit = "s", .absent = "0 (a step)", .range = Range::non_negative(),
     .rule = "at_s + ramp_s <= the next entry's at_s, and <= duration_s",
     .meaning = "the setpoint moves linearly from the one in effect at at_s to m over ramp_s"},
};
constexpr EntryKey kModeEntryKeys[] = {
    {.key = "at_s", .type = "number", .unit = "s", .required = true, .range = Range::non_negative(),
     .rule = "> the previous entry's at_s; < duration_s",
     .meaning = "when the law is switched, from the start of the run"},
    {.key = "law", .type = "string", .required = true, .choices = control::kControlModeNames,
     .meaning = "the law from then on (control.mode's names), until the next entry"},
};

constexpr ScenarioKey kScenarioKeys[] = {
    {.key = "name", .role = ScenarioKeyRole::name, .type = "string", .unit = "", .absent = "the file's stem",
     .meaning = "the scenario's name in results"},
    {.key = "description", .role = ScenarioKeyRole::description, .type = "any value", .unit = "", .absent = "",
     .meaning = "text for people reading the file (not read)"},
    {.key = "$schema", .role = ScenarioKeyRole::schema, .type = "any value", .unit = "", .absent = "",
     .meaning = "editors' hint (not read)"},
    {.key = "duration_s", .role = ScenarioKeyRole::duration, .type = "number", .unit = "s", .required = true,
     .range = Range::open_closed(0.0, 1.0e6),
     .meaning = "run length of tank-sim and (without --duration) tank-plant; tankd's sim driver ignores it"},
    {.key = "overrides", .role = ScenarioKeyRole::overrides, .type = "object (a partial config)", .unit = "",
     .absent = "none",
     .meaning = "keys applied on top of the config and validated like it (tank-sim and tank-plant; tankd's sim "
                "driver rejects a scenario that has them)"},
    {.key = "faults", .role = ScenarioKeyRole::faults, .type = "array of fault objects", .unit = "",
     .absent = "none", .max_items = kMaxFaults, .meaning = "plant and sensor faults (below)"},
    {.key = "bus_faults", .role = ScenarioKeyRole::bus_faults, .type = "array of bus fault objects", .unit = "",
     .absent = "none", .max_items = kMaxFaults,
     .meaning = "faults tank-plant injects on the CAN bus (below); tank-sim and the sim driver ignore them"},
    {.key = "setpoint", .role = ScenarioKeyRole::setpoint, .type = "array of setpoint steps", .unit = "",
     .absent = "control.setpoint_m throughout", .max_items = kMaxSetpointSteps,
     .meaning = "the setpoint profile: steps, ramps and holds (below); before its first entry control.setpoint_m holds",
     .experiment_only = true, .entries = kSetpointEntryKeys},
    {.key = "mode", .role = ScenarioKeyRole::mode, .type = "array of law switches", .unit = "",
     .absent = "control.mode throughout", .max_items = kMaxModeSwitches,
     .meaning = "the law switches (below); before the first entry control.mode holds",
     .experiment_only = true, .entries = kModeEntryKeys},
};
// clang-format on

}  // namespace

std::span<const ScenarioKey> scenario_keys() { return kScenarioKeys; }

const ScenarioKey& scenario_key(ScenarioKeyRole role) {
  for (const auto& k : kScenarioKeys) {
    if (k.role == role) return k;
  }
  return kScenarioKeys[0];  // unreachable: every role has a row (tested)
}

const EntryKey& entry_key(ScenarioKeyRole role, std::string_view key) {
  for (const auto& k : scenario_key(role).entries) {
    if (k.key == key) return k;
  }
  std::abort();  // a field the table does not have: a bug in the reader
}

}  // namespace tank::config
