// The enumerations' name tables (tank/control/name_table.hpp) and the tables
// of tank::control: each value has its row, its name round-trips, and a value
// or a name outside the table is refused, not guessed.
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <set>
#include <string>
#include <string_view>

#include "tank/control/control_mode.hpp"
#include "tank/control/name_table.hpp"
#include "tank/control/safety.hpp"

namespace tank::control {
namespace {

enum class Colour : std::uint8_t { red, green };
struct ColourRow {
  Colour value;
  std::string_view name;
};
constexpr ColourRow kColours[] = {{Colour::red, "red"}, {Colour::green, "green"}};
constexpr ColourRow kSwapped[] = {{Colour::green, "green"}, {Colour::red, "red"}};
constexpr ColourRow kTwice[] = {{Colour::red, "red"}, {Colour::green, "red"}};
constexpr ColourRow kNotSnake[] = {{Colour::red, "Red"}, {Colour::green, "green"}};

TEST(NameTable, ChecksOrderUniquenessAndSpelling) {
  static_assert(valid_name_table(kColours));
  static_assert(!valid_name_table(kSwapped), "a row out of the enum's order");
  static_assert(!valid_name_table(kTwice), "a name twice");
  static_assert(!valid_name_table(kNotSnake), "a name that is not snake_case");
}

TEST(NameTable, LooksUpBothWaysAndRefusesWhatIsNotThere) {
  EXPECT_STREQ(name_of(kColours, Colour::green), "green");
  EXPECT_STREQ(name_of(kColours, static_cast<Colour>(7)), "unknown");
  EXPECT_EQ(value_named(kColours, "red"), Colour::red);
  EXPECT_EQ(value_named(kColours, "blue"), std::nullopt);
  EXPECT_EQ(value_named(kColours, "Red"), std::nullopt);  // case matters
  EXPECT_EQ(&row_of(kColours, Colour::green), &kColours[1]);
  constexpr auto names = names_of(kColours);
  EXPECT_EQ(names[0], "red");
  EXPECT_EQ(names[1], "green");
}

// Every row of `rows`: its name parses back to its value and to_string gives it.
template <typename Rows, typename Parse>
void expect_round_trip(const Rows& rows, Parse parse) {
  std::set<std::string_view> seen;
  for (const auto& r : rows) {
    EXPECT_EQ(parse(r.name), r.value) << r.name;
    EXPECT_EQ(std::string(to_string(r.value)), r.name);
    EXPECT_TRUE(seen.insert(r.name).second) << r.name << " twice";
  }
}

TEST(ControlTables, EveryNameRoundTrips) {
  expect_round_trip(kSafetyStates, safety_state_from);
  expect_round_trip(kControlModes, control_mode_from);
  expect_round_trip(kControlStatuses, control_status_from);
  EXPECT_STREQ(to_string(static_cast<SafetyState>(kSafetyStateCount)), "unknown");
  EXPECT_STREQ(to_string(static_cast<ControlMode>(kControlModeCount)), "unknown");
  EXPECT_EQ(safety_state_from("unknown"), std::nullopt);
  EXPECT_EQ(control_mode_from(""), std::nullopt);
}

TEST(ControlTables, EveryRowSaysWhatItIs) {
  for (const auto& s : kSafetyStates) {
    EXPECT_FALSE(s.meaning.empty()) << s.name;
    EXPECT_EQ(is_fault(s.value), s.fault) << s.name;
    // The dashboard's colours are CSS hex colours.
    for (std::string_view c : {s.colour, s.badge_colour}) {
      EXPECT_EQ(c.size(), 7U) << s.name;
      EXPECT_EQ(c.find_first_not_of("#0123456789abcdef"), std::string_view::npos) << s.name << ": " << c;
    }
  }
  for (const auto& m : kControlModes) {
    EXPECT_FALSE(m.meaning.empty() || m.label.empty() || m.short_label.empty() || m.plot_colour.empty()) << m.name;
  }
  for (const auto& s : kControlStatuses) EXPECT_FALSE(s.meaning.empty()) << s.name;
}

// The layer lets the law's flow through exactly in the states whose row says
// so: every state is reached from a sample that makes it, and its flow is
// checked against its row.
TEST(ControlTables, TheSafetyLayerForcesTheFlowItsRowSays) {
  const SafetyParams p{};
  std::set<SafetyState> checked;
  const auto check = [&](SafetyLayer& layer, const SafetyInput& in) {
    const SafetyDecision d = layer.step(in);
    const bool passes = safety_state_info(d.state).flow == SafetyFlow::requested;
    EXPECT_EQ(d.flow_m3_s, passes ? in.requested_flow_m3_s : 0.0) << to_string(d.state);
    EXPECT_EQ(d.safe, !passes) << to_string(d.state);
    checked.insert(d.state);
  };
  SafetyInput good{.now_ns = 1'000'000, .level_m = 0.4, .sample_stamp_ns = 1'000'000, .sample_valid = true,
                   .have_sample = true, .new_sample = true, .requested_flow_m3_s = 1e-4};
  SafetyInput none = good;
  none.have_sample = false;
  SafetyInput old = good;
  old.now_ns += 2 * p.sensor_timeout_ns;
  SafetyInput invalid = good;
  invalid.sample_valid = false;
  SafetyInput nan = good;
  nan.level_m = std::numeric_limits<double>::quiet_NaN();
  SafetyInput high = good;
  high.level_m = p.level_high_high_m;
  SafetyInput unreachable = good;
  unreachable.driver_available = false;
  SafetyInput babble = good;
  babble.bus_babbling = true;
  SafetyInput jump = good;
  jump.sensor_verdict = SensorVerdict::jump;
  SafetyInput flat = good;
  flat.sensor_verdict = SensorVerdict::flatline;
  SafetyInput implausible = good;
  implausible.sensor_verdict = SensorVerdict::implausible;
  SafetyInput pump = good;
  pump.pump_reported_fault = true;
  SafetyInput missing = good;
  missing.pump_status_missing = true;
  SafetyInput stop = good;
  stop.fault_stop = true;
  SafetyInput limit = good;
  limit.accommodation_limit = true;
  SafetyInput impossible = good;
  impossible.accommodation_impossible = true;
  SafetyInput foreign = good;
  foreign.foreign_commander = true;
  SafetyInput holds = good;
  holds.pump_timeout_too_long = true;
  for (const SafetyInput* fault : {&old, &invalid, &nan, &high, &unreachable, &babble, &jump, &flat, &implausible,
                                   &pump, &missing, &stop, &limit, &impossible, &foreign, &holds}) {
    SafetyLayer layer(p);
    check(layer, none);   // startup
    check(layer, good);   // running
    check(layer, *fault);
  }
  SafetyLayer layer(p);
  layer.stop();
  check(layer, good);  // stopped
  EXPECT_EQ(checked.size(), kSafetyStateCount) << "a state the test does not reach";
}

}  // namespace
}  // namespace tank::control
