// Scenario files: the bytes as a scenario over config/tankd.json
// (parse_run), as an experiment (parse_experiment), and as one fault object
// (parse_fault, as the inject_fault command uses it). Checks: only
// ConfigError escapes; accepted runs hold a valid config (overrides included)
// and valid faults, each of which reads back as itself through parse_fault;
// accepted experiments hold a valid schedule, and every accepted scenario is
// the same run as an experiment; rejections name a key path.
#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>

#include "config_checks.hpp"
#include "fuzz_targets.hpp"
#include "tank/config/keys.hpp"

namespace tank::fuzz {

namespace {

constexpr std::string_view kConfigOrigin = "tankd.json";
constexpr std::string_view kScenarioOrigin = "scenario.json";

const std::string& base_config() {
  static const std::string text = config::read_text_file(TANK_SOURCE_DIR "/config/tankd.json");
  return text;
}

bool same_fault(const config::FaultSpec& a, const config::FaultSpec& b) {
  return a.type == b.type && a.start_s == b.start_s && a.end_s == b.end_s && a.alpha == b.alpha &&
         a.area_m2 == b.area_m2 && a.amplitude_m3_s == b.amplitude_m3_s && a.period_s == b.period_s;
}

void check_fault_round_trip(const config::FaultSpec& f, const std::string& where) {
  check_accepted_fault(f, where);
  const std::string text = fault_to_json(f).dump();
  try {
    const config::FaultSpec again = config::parse_fault(text);
    FUZZ_CHECK(same_fault(f, again), where + " changed through parse_fault: " + text);
  } catch (const config::ConfigError& e) {
    FUZZ_CHECK(false, where + " accepted in a scenario, rejected by parse_fault: " + text + ": " + e.what());
  }
}

void check_bus_fault(const config::BusFaultSpec& f, const std::string& where) {
  FUZZ_CHECK(static_cast<std::size_t>(f.type) < config::kBusFaultTypeCount, where + ": type out of range");
  FUZZ_CHECK(std::isfinite(f.start_s) && f.start_s >= 0.0, where + ".start_s");
  FUZZ_CHECK(!std::isnan(f.end_s) && f.end_s > f.start_s, where + ".end_s");
}

// The problems' possible heads: the document's own keys, both origins, every
// key of a scenario or experiment file and every config section.
std::vector<std::string> rejection_heads(std::string_view text) {
  std::vector<std::string> heads = root_keys(text);
  heads.emplace_back(kConfigOrigin);
  heads.emplace_back(kScenarioOrigin);
  for (const auto& k : config::scenario_keys()) heads.emplace_back(k.key);
  for (const auto& s : config_sections()) heads.push_back(s);
  return heads;
}

// The same bytes as an experiment: what it accepts holds its schedule's
// promises, and a scenario is an experiment (with an empty schedule) and
// nothing else changes; without schedule keys the two readers agree.
void run_experiment(std::string_view text, bool scenario_accepted, const config::Run* as_scenario) {
  bool has_schedule_keys = false;
  for (const auto& key : root_keys(text)) has_schedule_keys |= key == "setpoint" || key == "mode";
  try {
    const config::ExperimentRun run = config::parse_experiment(base_config(), kConfigOrigin, text, kScenarioOrigin);
    check_accepted_config(run.config);
    check_accepted_experiment(run);
    FUZZ_CHECK(scenario_accepted || has_schedule_keys, "an experiment without a schedule the scenario reader refuses");
    if (as_scenario != nullptr) {
      FUZZ_CHECK(run.experiment.empty(), "a scenario read as an experiment has a schedule");
      FUZZ_CHECK(config::changed_keys(as_scenario->config, run.config).empty(),
                 "a scenario's config differs when read as an experiment");
      FUZZ_CHECK(run.scenario.faults.size() == as_scenario->scenario.faults.size() &&
                     run.scenario.bus_faults.size() == as_scenario->scenario.bus_faults.size() &&
                     run.scenario.duration_s == as_scenario->scenario.duration_s,
                 "a scenario's faults or duration differ when read as an experiment");
    }
  } catch (const config::ConfigError& e) {
    FUZZ_CHECK(!scenario_accepted, "a scenario the experiment reader refuses: " + std::string(e.what()));
    check_rejection(e, rejection_heads(text));
  }
}

void run_scenario(std::string_view text) {
  try {
    const config::Run run = config::parse_run(base_config(), kConfigOrigin, text, kScenarioOrigin);
    run_experiment(text, true, &run);
    check_accepted_config(run.config);
    FUZZ_CHECK(
        std::isfinite(run.scenario.duration_s) && run.scenario.duration_s > 0.0 && run.scenario.duration_s <= 1.0e6,
        "duration_s");
    FUZZ_CHECK(run.scenario.faults.size() <= config::kMaxFaults, "too many faults");
    FUZZ_CHECK(run.scenario.bus_faults.size() <= config::kMaxFaults, "too many bus faults");
    for (std::size_t i = 0; i < run.scenario.faults.size(); ++i) {
      check_fault_round_trip(run.scenario.faults[i], "faults[" + std::to_string(i) + "]");
    }
    for (std::size_t i = 0; i < run.scenario.bus_faults.size(); ++i) {
      check_bus_fault(run.scenario.bus_faults[i], "bus_faults[" + std::to_string(i) + "]");
    }
  } catch (const config::ConfigError& e) {
    check_rejection(e, rejection_heads(text));
    run_experiment(text, false, nullptr);
  }
}

void run_fault(std::string_view text) {
  try {
    check_fault_round_trip(config::parse_fault(text), "fault");
  } catch (const config::ConfigError& e) {
    // parse_fault prefixes every path with "fault": nothing else may start a problem.
    check_rejection(e, {"fault"});
  }
}

}  // namespace

int scenario_one_input(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  run_scenario(text);
  run_fault(text);
  return 0;
}

}  // namespace tank::fuzz
