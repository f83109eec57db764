// The CAN protocol's codec: the CRC (its check value and the errors it
// detects), physical <-> wire units, the documented byte layout, round trips.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "can_test_support.hpp"
#include "tank/drivers/can_protocol.hpp"

namespace {

using namespace tank::drivers::can;
using namespace tank::drivers::can::test;

// The documented CRC, from the plain CRC-8 over the bytes spelled out: the
// data ID's low byte, its high byte, then bytes 0-6.
std::uint8_t crc_with_data_id(std::uint16_t data_id, const std::array<std::uint8_t, 7>& body) {
  std::array<std::uint8_t, 9> m{static_cast<std::uint8_t>(data_id & 0xFF), static_cast<std::uint8_t>(data_id >> 8)};
  for (std::size_t i = 0; i < body.size(); ++i) m[i + 2] = body[i];
  return crc8_j1850(m.data(), m.size());
}

// -------------------------------------------------------------------------------------
// CRC
// -------------------------------------------------------------------------------------

TEST(Crc8J1850, CheckValueOf123456789Is0x4B) {
  const std::string s = "123456789";
  EXPECT_EQ(crc8_j1850(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()), 0x4B);
}

TEST(Crc8J1850, EmptyInputGivesInitXorOut) { EXPECT_EQ(crc8_j1850(nullptr, 0), 0x00); }

TEST(Crc8J1850, MatchesABitwiseReferenceOnRandomInputs) {
  const auto reference = [](const std::vector<std::uint8_t>& v) {
    unsigned c = 0xFF;
    for (std::uint8_t byte : v) {
      c ^= byte;
      for (int i = 0; i < 8; ++i) c = (c & 0x80U) != 0 ? ((c << 1) ^ 0x1DU) & 0xFFU : (c << 1) & 0xFFU;
    }
    return static_cast<std::uint8_t>(c ^ 0xFFU);
  };
  std::mt19937 rng(20240611);
  for (int n = 0; n < 500; ++n) {
    std::vector<std::uint8_t> v(static_cast<std::size_t>(rng() % 16));
    for (auto& byte : v) byte = static_cast<std::uint8_t>(rng());
    ASSERT_EQ(crc8_j1850(v.data(), v.size()), reference(v));
  }
}

// Flips bit `k` of the 64-bit codeword in transmission order (byte 0 MSB first).
void flip_bit(CanFrame& f, int k) {
  f.data[static_cast<std::size_t>(k / 8)] ^= static_cast<std::uint8_t>(0x80U >> (k % 8));
}

TEST(Crc8J1850, EveryOneAndTwoBitErrorInAFrameIsDetected) {
  const CanFrame good = level_frame(987654, true, 9);
  int checked = 0;
  for (int i = 0; i < 64; ++i) {
    CanFrame f = good;
    flip_bit(f, i);
    ASSERT_EQ(decode_level_sensor(f).status, RxStatus::crc_mismatch) << "bit " << i;
    for (int j = i + 1; j < 64; ++j) {
      CanFrame g = f;
      flip_bit(g, j);
      ASSERT_EQ(decode_level_sensor(g).status, RxStatus::crc_mismatch) << "bits " << i << "," << j;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 64 * 63 / 2);
}

TEST(Crc8J1850, EveryBurstErrorOfAtMostEightBitsIsDetected) {
  const CanFrame good = level_frame(42, false, 3);
  for (int len = 1; len <= 8; ++len) {
    // A burst of length len: first and last bit flipped, any pattern between.
    const unsigned inner = len > 2 ? 1U << (len - 2) : 1U;
    for (int start = 0; start + len <= 64; ++start) {
      for (unsigned pattern = 0; pattern < inner; ++pattern) {
        CanFrame f = good;
        flip_bit(f, start);
        if (len > 1) flip_bit(f, start + len - 1);
        for (int b = 0; b + 2 < len; ++b)
          if ((pattern >> b) & 1U) flip_bit(f, start + 1 + b);
        ASSERT_NE(frame_crc(f, MessageType::level_sensor), f.data[7]) << "burst len " << len << " at " << start << " pattern " << pattern;
      }
    }
  }
}

// -------------------------------------------------------------------------------------
// Physical <-> wire units
// -------------------------------------------------------------------------------------

TEST(CanQuantize, LevelRoundsToTheNearestMicrometre) {
  EXPECT_EQ(level_m_to_um(0.0).value, 0U);
  EXPECT_EQ(level_m_to_um(0.5).value, 500000U);
  EXPECT_EQ(level_m_to_um(0.1234564).value, 123456U);
  EXPECT_EQ(level_m_to_um(0.1234566).value, 123457U);
  EXPECT_EQ(level_m_to_um(1.0000004e-6).value, 1U);
  EXPECT_EQ(level_m_to_um(1.6e-6).value, 2U);
  EXPECT_EQ(level_m_to_um(-0.4e-6).value, 0U);
  EXPECT_EQ(level_m_to_um(-0.4e-6).conversion, Conversion::ok);  // rounds to 0, nothing saturated
  EXPECT_EQ(level_m_to_um(0.5).conversion, Conversion::ok);
}

TEST(CanQuantize, LevelSaturatesAtZeroAndAtTheU32Range) {
  EXPECT_EQ(level_m_to_um(-0.01).value, 0U);
  EXPECT_EQ(level_m_to_um(-0.01).conversion, Conversion::saturated_low);
  EXPECT_EQ(level_m_to_um(-std::numeric_limits<double>::infinity()).conversion, Conversion::saturated_low);
  EXPECT_EQ(level_m_to_um(4294.967295).value, kU32Max);
  EXPECT_EQ(level_m_to_um(4294.967295).conversion, Conversion::ok);
  EXPECT_EQ(level_m_to_um(4294.9673).value, kU32Max);
  EXPECT_EQ(level_m_to_um(4294.9673).conversion, Conversion::saturated_high);
  EXPECT_EQ(level_m_to_um(1e300).value, kU32Max);
  EXPECT_EQ(level_m_to_um(std::numeric_limits<double>::infinity()).conversion, Conversion::saturated_high);
}

TEST(CanQuantize, NanBecomesZeroAndIsFlagged) {
  const Quantized l = level_m_to_um(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(l.value, 0U);
  EXPECT_EQ(l.conversion, Conversion::not_a_number);
  const Quantized q = flow_m3_s_to_ul_s(-std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(q.value, 0U);
  EXPECT_EQ(q.conversion, Conversion::not_a_number);
  const EncodedFrame e = encode_pump_command(std::numeric_limits<double>::quiet_NaN(), true, PumpMode::ftc, false, 1);
  EXPECT_EQ(e.conversion, Conversion::not_a_number);
  const auto d = decode_pump_command(e.frame);
  ASSERT_EQ(d.status, RxStatus::accepted);
  EXPECT_EQ(d.data.flow_ul_s, 0U);
  EXPECT_STREQ(to_string(Conversion::not_a_number), "not_a_number");
}

TEST(CanQuantize, FlowRoundsToTheNearestMicrolitrePerSecondAndSaturates) {
  EXPECT_EQ(flow_m3_s_to_ul_s(1e-4).value, 100000U);  // 0.1 L/s
  EXPECT_EQ(flow_m3_s_to_ul_s(1.4e-9).value, 1U);
  EXPECT_EQ(flow_m3_s_to_ul_s(2.5e-9).value, 3U);  // half away from zero
  EXPECT_EQ(flow_m3_s_to_ul_s(-1e-6).conversion, Conversion::saturated_low);
  EXPECT_EQ(flow_m3_s_to_ul_s(-1e-6).value, 0U);
  EXPECT_EQ(flow_m3_s_to_ul_s(4.3).conversion, Conversion::saturated_high);
  EXPECT_EQ(flow_m3_s_to_ul_s(4.3).value, kU32Max);
  EXPECT_DOUBLE_EQ(ul_s_to_m3_s(100000), 1e-4);
  EXPECT_DOUBLE_EQ(um_to_m(500000), 0.5);
}

// -------------------------------------------------------------------------------------
// Encoders: the documented byte layout
// -------------------------------------------------------------------------------------

TEST(CanEncode, LevelSensorFrameHasTheDocumentedLayout) {
  const EncodedFrame e = encode_level_sensor(0.305419896, true, 7);  // 305420 um = 0x0004A90C
  EXPECT_EQ(e.conversion, Conversion::ok);
  const CanFrame& f = e.frame;
  EXPECT_EQ(f.id, 0x110U);
  EXPECT_FALSE(f.extended || f.rtr || f.fd || f.error);
  EXPECT_EQ(f.dlc, 8);
  const std::array<std::uint8_t, 7> body{0x0C, 0xA9, 0x04, 0x00, 0x01, 0x00, 0x07};
  for (std::size_t i = 0; i < body.size(); ++i) EXPECT_EQ(f.data[i], body[i]) << "byte " << i;
  EXPECT_EQ(f.data[7], crc_with_data_id(0x5401, body));
}

TEST(CanEncode, PumpCommandFrameHasTheDocumentedLayout) {
  const EncodedFrame e = encode_pump_command(2.5e-4, true, PumpMode::ftc, true, 15);  // 250000 uL/s = 0x0003D090
  EXPECT_EQ(e.conversion, Conversion::ok);
  const CanFrame& f = e.frame;
  EXPECT_EQ(f.id, 0x210U);
  EXPECT_EQ(f.dlc, 8);
  const std::array<std::uint8_t, 7> body{0x90, 0xD0, 0x03, 0x00, 0x01 | 0x02 | 0x08, 0x00, 0x0F};
  for (std::size_t i = 0; i < body.size(); ++i) EXPECT_EQ(f.data[i], body[i]) << "byte " << i;
  EXPECT_EQ(f.data[7], crc_with_data_id(0x5402, body));
  EXPECT_EQ(encode(PumpCommandData{0, false, PumpMode::nominal, false}, 0).data[4], 0x00);
  EXPECT_EQ(encode(PumpCommandData{0, false, PumpMode::nominal, true}, 0).data[4], 0x08);
}

TEST(CanEncode, PumpStatusFrameHasTheDocumentedLayout) {
  const EncodedFrame e = encode_pump_status(1e-9 * 0x01020304, 0xA5, 2);
  const CanFrame& f = e.frame;
  EXPECT_EQ(f.id, 0x211U);
  const std::array<std::uint8_t, 7> body{0x04, 0x03, 0x02, 0x01, 0xA5, 0x00, 0x02};
  for (std::size_t i = 0; i < body.size(); ++i) EXPECT_EQ(f.data[i], body[i]) << "byte " << i;
  EXPECT_EQ(f.data[7], crc_with_data_id(0x5403, body));
}

TEST(CanEncode, PumpStatusByte5CarriesThePumpsCommandTimeout) {
  const CanFrame f = encode_pump_status(1e-6, 0, 3, kDefaultCanIds.pump_status, 25).frame;
  EXPECT_EQ(f.data[5], 25);
  const auto d = decode_pump_status(f);
  ASSERT_EQ(d.status, RxStatus::accepted);
  EXPECT_EQ(d.data.command_timeout_10ms, 25);
  EXPECT_EQ(d.data.command_timeout_ms(), 250U);
  EXPECT_EQ(decode_pump_status(encode_pump_status(1e-6, 0, 3).frame).data.command_timeout_ms(), 0U);
}

// -------------------------------------------------------------------------------------
// Masquerade: a valid frame of one type never validates on another type's ID
// -------------------------------------------------------------------------------------

TEST(CanDataId, TheDataIdsAreTheDocumentedOnes) {
  EXPECT_EQ(kProtocolVersion, 2U);
  EXPECT_EQ(data_id_of(MessageType::level_sensor), 0x5401);
  EXPECT_EQ(data_id_of(MessageType::pump_command), 0x5402);
  EXPECT_EQ(data_id_of(MessageType::pump_status), 0x5403);
}

// Decodes `f`, whatever it carries, as a frame of type `t` on its own default ID.
RxStatus decode_as_type(CanFrame f, MessageType t) {
  switch (t) {
    case MessageType::level_sensor: f.id = kDefaultCanIds.level_sensor; return decode_level_sensor(f).status;
    case MessageType::pump_command: f.id = kDefaultCanIds.pump_command; return decode_pump_command(f).status;
    case MessageType::pump_status: f.id = kDefaultCanIds.pump_status; return decode_pump_status(f).status;
  }
  return RxStatus::accepted;
}

TEST(CanDataId, AValidPayloadOfOneTypeFailsTheCrcOnEveryOtherTypesId) {
  constexpr std::uint32_t kSeed = 0x5402;
  std::mt19937 rng(kSeed);
  SCOPED_TRACE("seed " + std::to_string(kSeed));
  int checked = 0;
  for (int i = 0; i < 100000; ++i) {
    // A random payload made valid for type `from` (its CRC over from's data ID);
    // the reserved bits random too, so layouts that differ there are covered.
    CanFrame f;
    f.dlc = 8;
    for (auto& b : f.data) b = static_cast<std::uint8_t>(rng());
    if ((rng() & 1U) != 0) {  // mostly well-formed: the fields valid, reserved bits 0
      f.data[4] &= 0x09;
      f.data[5] = 0;
      f.data[6] &= 0x0F;
    }
    for (const auto& from : kMessages) {
      f.data[7] = frame_crc(f, from.value);
      for (const auto& to : kMessages) {
        if (to.value == from.value) continue;
        ASSERT_EQ(decode_as_type(f, to.value), RxStatus::crc_mismatch)
            << "iteration " << i << ": a " << from.frame << " frame " << hex(f) << " on " << to.frame << "'s ID";
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 100000 * 6);
}

TEST(CanDataId, AValidLevelSensorFrameOnThePumpCommandIdIsNoPumpCommand) {
  // The probe that found the masquerade: 150000 um, valid, every counter.
  for (std::uint8_t c = 0; c < 16; ++c) {
    const CanFrame level = encode(LevelSensorData{150000, true}, c, kDefaultCanIds.pump_command);
    EXPECT_EQ(decode_pump_command(level).status, RxStatus::crc_mismatch) << "counter " << int{c};
    PumpCommandReceiver pump(kDefaultCanIds.pump_command, 100'000'000);
    EXPECT_FALSE(pump.receive(level, 0).value.has_value());
    EXPECT_EQ(pump.counters().crc, 1U);
  }
}

TEST(CanEncode, CounterIsMaskedToFourBits) {
  EXPECT_EQ(level_frame(1, true, 0x1F).data[6], 0x0F);
  EXPECT_EQ(level_frame(1, true, 0x30).data[6], 0x00);
  EXPECT_EQ(decode_level_sensor(level_frame(1, true, 0x1F)).status, RxStatus::accepted);
}

TEST(CanEncode, SaturatedLevelIsSentAsTheLimitAndFlagged) {
  const EncodedFrame lo = encode_level_sensor(-1.0, true, 0);
  EXPECT_EQ(lo.conversion, Conversion::saturated_low);
  EXPECT_EQ(decode_level_sensor(lo.frame).data.level_um, 0U);
  const EncodedFrame hi = encode_level_sensor(1e6, true, 0);
  EXPECT_EQ(hi.conversion, Conversion::saturated_high);
  EXPECT_EQ(decode_level_sensor(hi.frame).data.level_um, kU32Max);
  const EncodedFrame nan = encode_level_sensor(std::nan(""), true, 0);
  EXPECT_EQ(nan.conversion, Conversion::not_a_number);
  EXPECT_EQ(decode_level_sensor(nan.frame).data.level_um, 0U);
}

// -------------------------------------------------------------------------------------
// Round trips
// -------------------------------------------------------------------------------------

TEST(CanRoundTrip, LevelSensorRoundTripsWithinHalfAMicrometre) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> level(0.0, 4294.0);
  for (int i = 0; i < 2000; ++i) {
    const double m = i < 1000 ? level(rng) : level(rng) * 1e-3;
    const bool valid = (i % 3) != 0;
    const auto counter = static_cast<std::uint8_t>(i & 0x0F);
    const EncodedFrame e = encode_level_sensor(m, valid, counter);
    ASSERT_EQ(e.conversion, Conversion::ok);
    const auto d = decode_level_sensor(e.frame);
    ASSERT_EQ(d.status, RxStatus::accepted);
    EXPECT_EQ(d.counter, counter);
    EXPECT_EQ(d.data.valid, valid);
    EXPECT_LE(std::abs(d.data.level_m() - m), 0.5e-6 + 1e-12) << m;
  }
  for (std::uint32_t um : {0U, 1U, 0x7FFFFFFFU, 0x80000000U, kU32Max}) {
    const auto d = decode_level_sensor(level_frame(um));
    ASSERT_EQ(d.status, RxStatus::accepted);
    EXPECT_EQ(d.data.level_um, um);
  }
}

TEST(CanRoundTrip, PumpCommandRoundTripsEveryFlagCombination) {
  for (int bits = 0; bits < 8; ++bits) {
    const PumpCommandData c{123456789U, (bits & 1) != 0, (bits & 2) != 0 ? PumpMode::ftc : PumpMode::nominal,
                            (bits & 4) != 0};
    const auto d = decode_pump_command(encode(c, static_cast<std::uint8_t>(bits)));
    ASSERT_EQ(d.status, RxStatus::accepted);
    EXPECT_EQ(d.data, c);
    EXPECT_EQ(d.counter, bits);
  }
  const EncodedFrame e = encode_pump_command(3.3e-4, true, PumpMode::nominal, false, 4);
  const auto d = decode_pump_command(e.frame);
  ASSERT_EQ(d.status, RxStatus::accepted);
  EXPECT_NEAR(d.data.flow_m3_s(), 3.3e-4, 0.5e-9);
}

TEST(CanRoundTrip, PumpStatusRoundTripsEveryFaultByte) {
  for (int faults = 0; faults < 256; ++faults) {
    const PumpStatusData s{static_cast<std::uint32_t>(faults) * 1000003U, static_cast<std::uint8_t>(faults)};
    const auto d = decode_pump_status(encode(s, static_cast<std::uint8_t>(faults)));
    ASSERT_EQ(d.status, RxStatus::accepted);
    EXPECT_EQ(d.data, s);
  }
}

TEST(CanRoundTrip, CustomIdsAreUsedAndChecked) {
  const CanIds ids{0x7FF, 0x001, 0x000};
  EXPECT_TRUE(valid_ids(ids));
  EXPECT_TRUE(valid_ids(kDefaultCanIds));
  EXPECT_FALSE(valid_ids(CanIds{0x800, 0x210, 0x211}));
  EXPECT_FALSE(valid_ids(CanIds{0x110, 0x110, 0x211}));
  EXPECT_FALSE(valid_ids(CanIds{0x110, 0x210, 0x210}));
  const CanFrame f = encode(LevelSensorData{5, true}, 1, ids.level_sensor);
  EXPECT_EQ(f.id, 0x7FFU);
  EXPECT_EQ(decode_level_sensor(f, ids.level_sensor).status, RxStatus::accepted);
  EXPECT_EQ(decode_level_sensor(f).status, RxStatus::foreign_id);
}

}  // namespace
