// What the validation tests share: the shipped config inline, the problems a
// ConfigError carries, and a table row of one malformed document.
#pragma once

#include <filesystem>
#include <ostream>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tank/config/config.hpp"
#include "tank/config/fault_table.hpp"
#include "tank/control/control_mode.hpp"

namespace tank::config::validation_test {

namespace fs = std::filesystem;
using tank::config::Config;
using tank::config::ConfigError;
using tank::config::FaultSpec;
using tank::config::FaultType;
using testing::AllOf;
using testing::HasSubstr;
using testing::Matcher;
using testing::StartsWith;

inline const fs::path kSourceDir{TANK_SOURCE_DIR};

// "a, b, c": the names a "must be one of" problem lists, from their table.
template <typename Rows>
std::string one_of(const Rows& rows) {
  std::string s;
  for (const auto& r : rows) {
    if (!s.empty()) s += ", ";
    if constexpr (std::is_convertible_v<decltype(r), std::string_view>) {
      s += r;
    } else {
      s += r.name;
    }
  }
  return s;
}
inline const std::string kModes = one_of(tank::control::kControlModeNames);
inline const std::string kFaultTypes = one_of(tank::config::fault_types());
inline const std::string kBusFaultTypes = one_of(tank::config::bus_fault_types());

// The shipped config/tankd.json, inline so that scenario cases do not depend
// on the file.
inline constexpr const char* kValidConfig = R"({
  "model": {
    "tank_area_m2": 0.0154,
    "outlet_area_m2": 2.0e-5,
    "inlet_gain_coeffs": [0.68, -0.6614, 0.7857],
    "gravity_m_s2": 9.81,
    "delay_s": 2.0
  },
  "control": {
    "mode": "ftc",
    "setpoint_m": 0.4,
    "gain_k": 0.2,
    "gamma_gain": 1.0,
    "pump_max_m3_s": 2.0e-4
  },
  "sim": {
    "x0_m": 0.0,
    "input_delay_s": 0.0,
    "sensor_noise_m": 0.0,
    "seed": 1,
    "step_s": 0.001
  }
})";

// The problems of the ConfigError `f` throws; a test failure if it throws none.
// Any other exception escapes and fails the test with its message.
template <typename F>
std::vector<std::string> problems_of(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.problems();
  }
  ADD_FAILURE() << "expected a ConfigError, but the document was accepted";
  return {};
}

// One malformed document and the problems it must produce: each matcher
// matches exactly one problem and no problem is left over. Most are exact
// strings; syntax errors come from nlohmann and are matched by their parts.
struct BadDocument {
  const char* name;
  const char* text;
  std::vector<Matcher<const std::string&>> problems;

  friend void PrintTo(const BadDocument& d, std::ostream* os) { *os << d.name << ": " << d.text; }
};

inline std::string case_name(const testing::TestParamInfo<BadDocument>& info) { return info.param.name; }

}  // namespace tank::config::validation_test
