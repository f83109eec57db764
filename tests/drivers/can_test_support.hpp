// What the CAN protocol's tests share: readable statuses in GoogleTest's
// messages, the test clock's units and the frames they start from.
#pragma once

#include <cstdint>
#include <cstdio>
#include <limits>
#include <ostream>
#include <string>

#include "tank/drivers/can_protocol.hpp"

namespace tank::drivers::can {
inline void PrintTo(RxStatus s, std::ostream* os) { *os << to_string(s); }
inline void PrintTo(Conversion c, std::ostream* os) { *os << to_string(c); }
inline void PrintTo(BusState s, std::ostream* os) { *os << to_string(s); }
}  // namespace tank::drivers::can

namespace tank::drivers::can::test {

inline constexpr std::int64_t kMs = 1'000'000;
inline constexpr std::int64_t kTimeout = 50 * kMs;
inline constexpr std::uint32_t kU32Max = std::numeric_limits<std::uint32_t>::max();

// The payload as hex, for messages.
inline std::string hex(const CanFrame& f) {
  std::string s;
  char b[4];
  for (std::size_t i = 0; i < f.dlc && i < 8; ++i) {
    std::snprintf(b, sizeof b, "%02x", f.data[i]);
    s += b;
  }
  return s;
}

// Re-computes byte 7 as a frame of type `t` (for frames crafted to fail a
// check other than the CRC).
inline CanFrame with_crc(CanFrame f, MessageType t = MessageType::level_sensor) {
  f.data[7] = frame_crc(f, t);
  return f;
}

inline CanFrame level_frame(std::uint32_t um = 123456, bool valid = true, std::uint8_t counter = 0) {
  return encode(LevelSensorData{um, valid}, counter);
}

}  // namespace tank::drivers::can::test
