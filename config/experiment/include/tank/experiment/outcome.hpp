// How an experiment ended, for both runners (tank-sim's and tankd's): the
// name table is the one source of the names telemetry's experiment.ended,
// tankctl's summary and the docs use.
#pragma once

#include <cstdint>
#include <string_view>

#include "tank/control/name_table.hpp"

namespace tank::experiment {

enum class ExperimentEnd : std::uint8_t {
  none,              // no experiment has ended yet
  completed,         // it ran to its duration_s
  aborted_operator,  // tankctl experiment abort (or tankctl's Ctrl-C)
  aborted_safety,    // the safety layer entered a fault state
  fault_rejected,    // the plant refused one of its faults at the start (the injected-fault table was full)
};

struct ExperimentEndInfo {
  ExperimentEnd value;
  std::string_view name;
  std::string_view meaning;
};

inline constexpr ExperimentEndInfo kExperimentEnds[] = {
    {ExperimentEnd::none, "none", "no experiment has ended since tankd started"},
    {ExperimentEnd::completed, "completed", "it ran to its duration_s"},
    {ExperimentEnd::aborted_operator, "aborted_operator", "tankctl experiment abort, or tankctl's Ctrl-C"},
    {ExperimentEnd::aborted_safety, "aborted_safety", "the safety layer entered a fault state"},
    {ExperimentEnd::fault_rejected, "fault_rejected",
     "the simulated plant refused one of its faults at the start (its table of injected faults was full)"},
};
static_assert(control::valid_name_table(kExperimentEnds), "one row per ExperimentEnd, in its order, with unique names");
inline constexpr auto kExperimentEndNames = control::names_of(kExperimentEnds);

constexpr const char* to_string(ExperimentEnd e) noexcept { return control::name_of(kExperimentEnds, e); }

}  // namespace tank::experiment
