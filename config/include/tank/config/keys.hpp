// The one declarative table of tankd.json's keys, and of a scenario file's.
//
// Every key of config/tankd.json is one KeySpec row: its path, unit, range,
// whether a reload (SIGHUP) applies it, its meaning, and where it lives in
// Config. The reader (parse_config) reads the document by walking these rows,
// the daemon's reload diff (changed_keys) compares Configs by them, and the
// generator (config/reference/tank_config_reference.cpp) writes
// docs/configuration.md's tables, man/tankd.json.5 and config/tankd.schema.json
// from them; a test fails when a committed file differs from its output.
//
// Defaults are not in the table: they are read from a default-constructed
// Config, so the struct initialisers in config.hpp stay their one source.
// Rules that span keys (e.g. high-high above the setpoint limit) are rows of
// config_rules(), each with the text the docs show and the check itself.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "tank/config/config.hpp"
#include "tank/config/range.hpp"

namespace tank::config {

class Problems;

// Where a key's value lives in a Config: a capture-less lambda returning a
// reference to the field. The alternative held also says the key's type.
using FieldRef = std::variant<double& (*)(Config&),                                     // number
                              int& (*)(Config&),                                        // integer
                              std::uint32_t& (*)(Config&),                              // integer
                              std::uint64_t& (*)(Config&),                              // unsigned 64
                              bool& (*)(Config&),                                       // boolean
                              std::string& (*)(Config&),                                // string
                              control::ControlMode& (*)(Config&),                       // choice
                              DriverType& (*)(Config&),                                 // choice
                              std::vector<std::uint32_t>& (*)(Config&),                 // id list
                              std::optional<std::vector<std::uint32_t>>& (*)(Config&),  // optional id list
                              std::array<double, 3>& (*)(Config&),                      // 3 coefficients
                              std::optional<double>& (*)(Config&),                      // optional number
                              std::optional<std::array<double, 3>>& (*)(Config&),       // optional 3 coefficients
                              control::PumpStatusMode& (*)(Config&),                    // choice
                              control::FaultReaction& (*)(Config&)>;                    // choice

enum class KeyType : std::uint8_t {
  number,      // a finite double in `range`
  integer,     // an integer in [int_min, int_max], written without a fraction
  unsigned64,  // an integer in [0, 2^64 - 1]
  boolean,
  string,            // optionally of min_length..max_length bytes
  choice,            // one of `choices` (in the enum's order)
  id_list,           // array of uid/gid numbers in [0, 4294967294]
  optional_id_list,  // the same, or absent
  coeffs3,           // array of 3 finite numbers
  optional_number,   // a number in `range`, or absent (`absent_means` says what then)
  optional_coeffs3,  // 3 coefficients, or absent
};

// The largest uid/gid an id list accepts ((uid_t)-1 means "no id").
constexpr std::uint32_t kMaxId = 0xFFFFFFFEU;

struct KeySpec {
  std::string_view path;  // "model.tank_area_m2"; the section is all before the last '.'
  std::string_view unit;  // "" for none
  FieldRef field;
  bool reloadable{false};  // SIGHUP applies it to the running daemon; else it needs a restart
  std::string_view meaning;
  Range range{};         // number
  long long int_min{0};  // integer
  long long int_max{0};
  std::span<const std::string_view> choices{};  // choice; index = the enum's value
  std::size_t min_length{0};                    // string; max_length 0 = any length
  std::size_t max_length{0};
  std::string_view length_what{};   // string with a length: "an interface name"
  bool hex{false};                  // integer: the docs show it in hex too (CAN IDs)
  std::string_view absent_means{};  // optional_*: what leaving it out means; string: what "" means

  KeyType type() const noexcept;
  std::string_view section() const noexcept;  // "model", "driver.socketcan"
  std::string_view name() const noexcept;     // "tank_area_m2"
};

// A JSON object of the document, in the order the reader takes them; nested
// sections come after their parent.
struct SectionSpec {
  std::string_view path;  // "driver.socketcan"
  std::string_view meaning;
  std::string_view name() const noexcept;    // "socketcan"
  std::string_view parent() const noexcept;  // "driver"; "" at the top level
};

// Every key, in the reader's order (which is what keeps the order of its
// problems, and so of its messages, as it was).
std::span<const KeySpec> config_keys();
std::span<const SectionSpec> config_sections();
// The row of `path`, or null.
const KeySpec* find_key(std::string_view path);

// A key's value in `c` as JSON (choices as their names; an absent optional
// id list as null).
nlohmann::json key_value(const KeySpec& key, const Config& c);
// key_value of a default-constructed Config.
nlohmann::json default_value(const KeySpec& key);

// `c` as a tankd.json document: every key of the table at its path, with its
// value (an absent optional key left out), which parse_config reads back to
// the same values. What a running tankd reports as its configuration (a
// reload's mix of the file's reloadable keys and the running restart-only
// ones is in no file).
nlohmann::ordered_json config_document(const Config& c);

// A rule that spans keys.
struct ConfigRule {
  // Empty: checked on the whole config once every key read without a
  // problem (parse_config's consistency pass). Else: checked right after
  // this section has been read (also in a scenario's overrides).
  std::string_view section;
  std::vector<std::string_view> keys;  // the keys whose valid range the docs extend by `text`
  std::string_view text;               // the rule, as the docs show it
  std::string_view why;                // one line: why the rule exists
  bool only_if_previous_holds{false};  // skipped when the rule before it was violated
  // Adds the problem (naming the keys and values) and returns false when the
  // rule is violated; `section_path` is the section's path in the document
  // (e.g. "overrides.driver.socketcan"), empty for whole-config rules.
  bool (*check)(const Config& c, const std::string& section_path, Problems& problems){nullptr};
};
std::span<const ConfigRule> config_rules();

// One key whose value differs between two configs.
struct KeyChange {
  std::string key;        // "control.setpoint_m"
  std::string old_value;  // as JSON text: 0.4, "ftc", [0], null for an absent optional key
  std::string new_value;
  bool reloadable{false};  // true: SIGHUP applies it; false: it takes effect only after a restart
};
// Every key that differs, in table order.
std::vector<KeyChange> changed_keys(const Config& before, const Config& after);

// What a reload runs: `running` with every reloadable key taken from `next`
// (the restart-only keys keep their running values).
Config with_reloadable(const Config& running, const Config& next);

// Every rule of config_rules() that `c` violates (the problems parse_config
// would report for it, section rules under their section's path). For a
// Config assembled in code, e.g. with_reloadable's.
std::vector<std::string> rule_problems(const Config& c);

// A field of one entry of a list-valued scenario key (an experiment's
// `setpoint` and `mode` entries), in the reader's order.
struct EntryKey {
  std::string_view key;
  std::string_view type{};  // "number" or "string", as the docs show it
  std::string_view unit{};
  bool required{false};
  std::string_view absent{};                    // what leaving it out means
  Range range{};                                // number
  std::span<const std::string_view> choices{};  // string: one of these
  std::string_view rule{};                      // checked beyond the range, as the docs show it
  std::string_view meaning{};
};

// The keys of a scenario file (config/scenarios/*.json) and of an experiment
// file (config/experiments/*.json), in the reader's order. An experiment is a
// scenario plus the experiment_only keys (its schedule): every scenario file
// is a valid experiment file; a scenario reader (parse_run) refuses the
// experiment_only keys rather than ignore a schedule it would not play.
enum class ScenarioKeyRole : std::uint8_t {
  name,
  description,
  schema,
  duration,
  overrides,
  faults,
  bus_faults,
  setpoint,
  mode
};
struct ScenarioKey {
  std::string_view key;
  ScenarioKeyRole role{};
  std::string_view type{};  // as the docs show it
  std::string_view unit{};
  bool required{false};
  std::string_view absent{};  // what leaving it out means
  Range range{};              // duration
  std::size_t max_items{0};   // faults, bus_faults, setpoint, mode
  std::string_view meaning{};
  bool experiment_only{false};
  std::span<const EntryKey> entries{};  // setpoint, mode: the fields of one entry
};
std::span<const ScenarioKey> scenario_keys();
const ScenarioKey& scenario_key(ScenarioKeyRole role);
// The field `key` of an entry of `role`'s list (a programming error if absent).
const EntryKey& entry_key(ScenarioKeyRole role, std::string_view key);

// Levels over which g(xd) = (1 + A(xd))/S must stay positive for the nominal
// law (eq. 37) to be defined: the tank's whole plausible range. Also the top
// of every level key's range.
constexpr double kCheckedLevelMax_m = 2.0;

}  // namespace tank::config
