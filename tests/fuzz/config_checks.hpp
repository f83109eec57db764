// Invariants of the config loader shared by the config and scenario targets.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "tank/config/config.hpp"

namespace tank::fuzz {

// Every field of an accepted config, as a config document: parsing its dump
// must give the same config back.
nlohmann::json config_to_json(const config::Config& c);

// A fault as a scenario's fault object (the input format of parse_fault).
nlohmann::json fault_to_json(const config::FaultSpec& f);

// What validation promises of any config it accepts: every number finite,
// in its documented range, and the cross-section rules.
void check_accepted_config(const config::Config& c);
void check_accepted_fault(const config::FaultSpec& f, const std::string& where);
// What the experiment reader promises of a schedule it accepts (experiment.hpp):
// within capacity, times in order and within the run, setpoints within the
// run's limits, ramps over by the next entry and by the end, known laws.
void check_accepted_experiment(const config::ExperimentRun& run);

// What a rejection promises: at least one problem, each one line that starts
// by naming what it is about: one of `heads` (origins, key paths, section
// names) followed by '.', '[', ':', ' ' or the end.
void check_rejection(const config::ConfigError& e, const std::vector<std::string>& heads);

// The keys of a document's root object (raw and as a JSON string), when the
// text parses as an object; problems about unknown keys start with them.
std::vector<std::string> root_keys(std::string_view text);

// The root sections of a config document.
const std::vector<std::string>& config_sections();

}  // namespace tank::fuzz
