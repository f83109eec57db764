// The drivers' name tables (driver statuses, CAN bus states, value
// conversions) and the pump's wire modes: each name round-trips, and each law
// has a wire value of its own that the PumpCommand decoder accepts.
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <string_view>

#include "tank/control/control_mode.hpp"
#include "tank/drivers/can_protocol.hpp"
#include "tank/drivers/driver.hpp"

namespace tank::drivers {
namespace {

template <typename Rows, typename Parse>
void expect_round_trip(const Rows& rows, Parse parse) {
  std::set<std::string_view> seen;
  for (const auto& r : rows) {
    EXPECT_EQ(parse(r.name), r.value) << r.name;
    EXPECT_EQ(std::string(to_string(r.value)), r.name);
    EXPECT_FALSE(r.meaning.empty()) << r.name;
    EXPECT_TRUE(seen.insert(r.name).second) << r.name << " twice";
  }
}

TEST(DriverTables, EveryNameRoundTrips) {
  expect_round_trip(kDriverStatuses, driver_status_from);
  expect_round_trip(can::kBusStates, can::bus_state_from);
  EXPECT_STREQ(to_string(static_cast<DriverStatus>(std::size(kDriverStatuses))), "unknown");
  EXPECT_EQ(driver_status_from("offline"), std::nullopt);
  // BusCounters::bus_state is 0 before the driver has seen a state.
  EXPECT_STREQ(can::to_string(static_cast<can::BusState>(BusCounters{}.bus_state)), "unknown");
  for (const auto& c : can::kConversions) EXPECT_EQ(std::string(can::to_string(c.value)), c.name);
}

TEST(DriverTables, EveryLawHasAWireModeOfItsOwnThatDecodes) {
  std::set<can::PumpMode> used;
  for (const auto& m : control::kControlModes) {
    const can::PumpMode wire = can::pump_mode_of(m.value);
    EXPECT_TRUE(used.insert(wire).second) << m.name << " shares its wire mode";
    const auto d = can::decode_pump_command(can::encode(can::PumpCommandData{1000, true, wire, false}, 1));
    ASSERT_EQ(d.status, can::RxStatus::accepted) << m.name;
    EXPECT_EQ(d.data.mode, wire) << m.name;
  }
  EXPECT_EQ(used.size(), std::size(can::kPumpModes));
}

}  // namespace
}  // namespace tank::drivers
