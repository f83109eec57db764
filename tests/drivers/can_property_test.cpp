// Seeded randomized properties of the CAN protocol: a corrupted frame is
// accepted only when it is still valid, against an independent oracle.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string>

#include "can_test_support.hpp"
#include "tank/drivers/can_protocol.hpp"

namespace {

using namespace tank::drivers::can;
using namespace tank::drivers::can::test;

// -------------------------------------------------------------------------------------
// Seeded randomized property: corruption is never accepted
// -------------------------------------------------------------------------------------

// Independent oracle: is this a valid LevelSensor frame?
bool oracle_valid_level_frame(const CanFrame& f) {
  if (f.error || f.extended || f.rtr || f.fd || f.id != 0x110 || f.dlc != 8) return false;
  // CRC over the data ID (low, high) and bytes 0-6, computed bit by bit here.
  std::array<std::uint8_t, 9> msg{0x01, 0x54};
  for (std::size_t i = 0; i < 7; ++i) msg[i + 2] = f.data[i];
  const std::uint8_t crc = crc8_j1850(msg.data(), msg.size());
  if (crc != f.data[7]) return false;
  return (f.data[4] & 0xFE) == 0 && f.data[5] == 0 && (f.data[6] & 0xF0) == 0;
}

TEST(CanProperty, RandomCorruptionIsAcceptedOnlyWhenTheFrameIsStillValid) {
  constexpr std::uint32_t kSeed = 0x7A4BD;
  std::mt19937 rng(kSeed);
  SCOPED_TRACE("seed " + std::to_string(kSeed));
  int rejected = 0;
  int still_valid = 0;
  for (int i = 0; i < 200000; ++i) {
    const CanFrame good =
        level_frame(static_cast<std::uint32_t>(rng()), (rng() & 1U) != 0, static_cast<std::uint8_t>(rng() & 0x0FU));
    ASSERT_EQ(decode_level_sensor(good).status, RxStatus::accepted);
    CanFrame f = good;
    switch (rng() % 6) {
      case 0: {  // one random bit
        const unsigned bit = rng() % 64;
        f.data[bit / 8] ^= static_cast<std::uint8_t>(1U << (bit % 8));
        break;
      }
      case 1: {  // a few random bytes replaced
        const unsigned n = 1 + rng() % 4;
        for (unsigned k = 0; k < n; ++k) f.data[rng() % 8] = static_cast<std::uint8_t>(rng());
        break;
      }
      case 2:  // every byte random
        for (auto& b : f.data) b = static_cast<std::uint8_t>(rng());
        break;
      case 3:  // random bytes, then a correct CRC (the corruption may leave the frame valid or hit reserved bits)
        f.data[rng() % 7] = static_cast<std::uint8_t>(rng());
        f.data[7] = frame_crc(f, MessageType::level_sensor);
        break;
      case 4:  // stuck-at: a byte all zeros or all ones
        f.data[rng() % 8] = (rng() & 1U) != 0 ? 0xFF : 0x00;
        break;
      default:  // header damage: id, dlc, flags
        f.id ^= 1U << (rng() % 11);
        if ((rng() & 3U) == 0) f.dlc = static_cast<std::uint8_t>(rng() % 16);
        if ((rng() & 7U) == 0) f.rtr = true;
        break;
    }
    const auto d = decode_level_sensor(f);
    const bool valid = oracle_valid_level_frame(f);
    ASSERT_EQ(d.status == RxStatus::accepted, valid) << "iteration " << i << " frame " << hex(f) << " id " << f.id
                                                     << " dlc " << int{f.dlc} << ": " << to_string(d.status);
    if (d.status == RxStatus::accepted) {
      ++still_valid;
      ASSERT_EQ(frame_crc(f, MessageType::level_sensor), f.data[7]);
      EXPECT_EQ(d.data.level_um, std::uint32_t{f.data[0]} | std::uint32_t{f.data[1]} << 8 |
                                     std::uint32_t{f.data[2]} << 16 | std::uint32_t{f.data[3]} << 24);
    } else {
      ++rejected;
      EXPECT_EQ(d.data, LevelSensorData{});
    }
  }
  // The generator does produce both outcomes (so the oracle is exercised both ways).
  EXPECT_GT(rejected, 100000);
  EXPECT_GT(still_valid, 1000);
}

TEST(CanProperty, ReceiverNeverAcceptsAFrameWhoseCrcDoesNotMatch) {
  constexpr std::uint32_t kSeed = 424242;
  std::mt19937 rng(kSeed);
  SCOPED_TRACE("seed " + std::to_string(kSeed));
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  TxSequencer tx;
  rx.reset(0);
  std::int64_t t = 0;
  int repetitions = 0;
  for (int i = 0; i < 50000; ++i) {
    t += kMs;
    CanFrame f = level_frame(static_cast<std::uint32_t>(rng()), true, tx.next());
    const unsigned n = rng() % 3;  // 0: untouched
    for (unsigned k = 0; k < n; ++k) f.data[rng() % 8] ^= static_cast<std::uint8_t>(1 + rng() % 255);
    const auto r = rx.receive(f, t);
    if (frame_crc(f, MessageType::level_sensor) != f.data[7]) {
      ASSERT_NE(r.status, RxStatus::accepted) << "iteration " << i << " frame " << hex(f);
      ASSERT_FALSE(r.value.has_value());
    }
    if (n == 0) {
      // Untouched: accepted, unless an earlier corruption went undetected (a
      // CRC-8 lets about 1 in 256 random multi-byte corruptions through) and
      // gave its counter to the receiver.
      ASSERT_TRUE(r.status == RxStatus::accepted || r.status == RxStatus::repetition) << "iteration " << i;
      if (r.status == RxStatus::repetition) ++repetitions;
    }
  }
  const E2eCounters& c = rx.counters();
  EXPECT_EQ(c.accepted + c.rejected(), 50000U);
  EXPECT_GT(c.sequence, 0U);
  EXPECT_LT(repetitions, 100);
  EXPECT_EQ(c.timeouts, 0U);
}

}  // namespace
