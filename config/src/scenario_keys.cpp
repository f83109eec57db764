// The keys of a scenario file (scenario_keys(), keys.hpp).
#include "tank/config/faults.hpp"
#include "tank/config/keys.hpp"

namespace tank::config {

namespace {

// clang-format off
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

}  // namespace tank::config
