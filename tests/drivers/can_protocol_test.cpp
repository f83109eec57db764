#include "tank/drivers/can_protocol.hpp"

#include <gtest/gtest.h>

TEST(Crc8J1850, CheckValueOf123456789Is0x4B) {
  const char* s = "123456789";
  EXPECT_EQ(tank::drivers::can::crc8_j1850(reinterpret_cast<const std::uint8_t*>(s), 9), 0x4B);
}
