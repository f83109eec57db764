// The rig's CAN protocol: CRC, encoders/decoders, the E2E receivers (every
// IEC 61784-3 error class detected and counted), error-frame classification
// and the DBC (byte-identical to config/tank.dbc, and decoded by canmatrix to
// the values the C++ codec gives).
#include "tank/drivers/can_protocol.hpp"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <new>
#include <ostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#if __has_include(<linux/can/error.h>)
#include <linux/can.h>
#include <linux/can/error.h>
#define TANK_HAVE_LINUX_CAN_ERROR_H 1
#endif

// --- Counting global allocation functions (count only while enabled). ---
namespace {
std::atomic<bool> g_count_allocations{false};
std::atomic<std::uint64_t> g_allocations{0};

// Out of line, so that GCC does not see malloc/free meet operator new/delete
// after inlining (-Wmismatched-new-delete).
[[gnu::noinline]] void* counted_alloc(std::size_t size) {
  if (g_count_allocations.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(size == 0 ? 1 : size);
}
[[gnu::noinline]] void* counted_aligned_alloc(std::size_t size, std::align_val_t align) {
  if (g_count_allocations.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  const auto a = static_cast<std::size_t>(align);
  const std::size_t rounded = (size + a - 1) / a * a;
  return std::aligned_alloc(a, rounded == 0 ? a : rounded);
}
[[gnu::noinline]] void counted_free(void* p) noexcept { std::free(p); }
}  // namespace

void* operator new(std::size_t size) {
  if (void* p = counted_alloc(size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  if (void* p = counted_alloc(size)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return counted_alloc(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return counted_alloc(size); }
void* operator new(std::size_t size, std::align_val_t align) {
  if (void* p = counted_aligned_alloc(size, align)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t align) {
  if (void* p = counted_aligned_alloc(size, align)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { counted_free(p); }
void operator delete[](void* p) noexcept { counted_free(p); }
void operator delete(void* p, std::size_t) noexcept { counted_free(p); }
void operator delete[](void* p, std::size_t) noexcept { counted_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { counted_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { counted_free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { counted_free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { counted_free(p); }

namespace tank::drivers::can {
// Readable statuses in GoogleTest's messages.
void PrintTo(RxStatus s, std::ostream* os) { *os << to_string(s); }
void PrintTo(Conversion c, std::ostream* os) { *os << to_string(c); }
void PrintTo(BusState s, std::ostream* os) { *os << to_string(s); }
}  // namespace tank::drivers::can

namespace {

using namespace tank::drivers::can;

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kTimeout = 50 * kMs;
constexpr std::uint32_t kU32Max = std::numeric_limits<std::uint32_t>::max();

std::string hex(const CanFrame& f) {
  std::string s;
  char b[4];
  for (std::size_t i = 0; i < f.dlc && i < 8; ++i) {
    std::snprintf(b, sizeof b, "%02x", f.data[i]);
    s += b;
  }
  return s;
}

// Re-computes byte 7 (for frames crafted to fail a check other than the CRC).
CanFrame with_crc(CanFrame f) {
  f.data[7] = frame_crc(f);
  return f;
}

CanFrame level_frame(std::uint32_t um = 123456, bool valid = true, std::uint8_t counter = 0) {
  return encode(LevelSensorData{um, valid}, counter);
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
        ASSERT_NE(frame_crc(f), f.data[7]) << "burst len " << len << " at " << start << " pattern " << pattern;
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
  EXPECT_EQ(f.data[7], crc8_j1850(body.data(), body.size()));
}

TEST(CanEncode, PumpCommandFrameHasTheDocumentedLayout) {
  const EncodedFrame e = encode_pump_command(2.5e-4, true, PumpMode::ftc, true, 15);  // 250000 uL/s = 0x0003D090
  EXPECT_EQ(e.conversion, Conversion::ok);
  const CanFrame& f = e.frame;
  EXPECT_EQ(f.id, 0x210U);
  EXPECT_EQ(f.dlc, 8);
  const std::array<std::uint8_t, 7> body{0x90, 0xD0, 0x03, 0x00, 0x01 | 0x02 | 0x08, 0x00, 0x0F};
  for (std::size_t i = 0; i < body.size(); ++i) EXPECT_EQ(f.data[i], body[i]) << "byte " << i;
  EXPECT_EQ(f.data[7], crc8_j1850(body.data(), body.size()));
  EXPECT_EQ(encode(PumpCommandData{0, false, PumpMode::nominal, false}, 0).data[4], 0x00);
  EXPECT_EQ(encode(PumpCommandData{0, false, PumpMode::nominal, true}, 0).data[4], 0x08);
}

TEST(CanEncode, PumpStatusFrameHasTheDocumentedLayout) {
  const EncodedFrame e = encode_pump_status(1e-9 * 0x01020304, 0xA5, 2);
  const CanFrame& f = e.frame;
  EXPECT_EQ(f.id, 0x211U);
  const std::array<std::uint8_t, 7> body{0x04, 0x03, 0x02, 0x01, 0xA5, 0x00, 0x02};
  for (std::size_t i = 0; i < body.size(); ++i) EXPECT_EQ(f.data[i], body[i]) << "byte " << i;
  EXPECT_EQ(f.data[7], crc8_j1850(body.data(), body.size()));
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

// -------------------------------------------------------------------------------------
// Decoders and receivers: every error class, from a table of crafted frames
// -------------------------------------------------------------------------------------

struct CraftedFrame {
  const char* name;
  std::function<CanFrame()> make;
  RxStatus expected;
  std::uint64_t E2eCounters::*counter;  // the one counter it must raise
};

std::vector<CraftedFrame> crafted_frames() {
  return {
      {"valid", [] { return level_frame(); }, RxStatus::accepted, &E2eCounters::accepted},
      {"crc byte wrong",
       [] {
         CanFrame f = level_frame();
         f.data[7] ^= 0x01;
         return f;
       },
       RxStatus::crc_mismatch, &E2eCounters::crc},
      {"payload bit flipped",
       [] {
         CanFrame f = level_frame();
         f.data[1] ^= 0x10;
         return f;
       },
       RxStatus::crc_mismatch, &E2eCounters::crc},
      {"all zero payload",
       [] {
         CanFrame f = level_frame();
         f.data = {};
         return f;
       },
       RxStatus::crc_mismatch, &E2eCounters::crc},
      {"dlc 7",
       [] {
         CanFrame f = level_frame();
         f.dlc = 7;
         return f;
       },
       RxStatus::wrong_dlc, &E2eCounters::dlc},
      {"dlc 0",
       [] {
         CanFrame f = level_frame();
         f.dlc = 0;
         return f;
       },
       RxStatus::wrong_dlc, &E2eCounters::dlc},
      {"dlc 15 (len8_dlc)",
       [] {
         CanFrame f = level_frame();
         f.dlc = 15;
         return f;
       },
       RxStatus::wrong_dlc, &E2eCounters::dlc},
      {"status bit 1 set",
       [] {
         CanFrame f = level_frame();
         f.data[4] |= 0x02;
         return with_crc(f);
       },
       RxStatus::reserved_nonzero, &E2eCounters::reserved},
      {"status bit 7 set",
       [] {
         CanFrame f = level_frame();
         f.data[4] |= 0x80;
         return with_crc(f);
       },
       RxStatus::reserved_nonzero, &E2eCounters::reserved},
      {"byte 5 non-zero",
       [] {
         CanFrame f = level_frame();
         f.data[5] = 0x01;
         return with_crc(f);
       },
       RxStatus::reserved_nonzero, &E2eCounters::reserved},
      {"counter high nibble non-zero",
       [] {
         CanFrame f = level_frame();
         f.data[6] |= 0x10;
         return with_crc(f);
       },
       RxStatus::reserved_nonzero, &E2eCounters::reserved},
      {"foreign id (pump command id: masquerade)",
       [] {
         return encode(LevelSensorData{123456, true}, 0, kDefaultCanIds.pump_command);
       },
       RxStatus::foreign_id, &E2eCounters::foreign_id},
      {"foreign id (0x111)",
       [] {
         return encode(LevelSensorData{123456, true}, 0, 0x111);
       },
       RxStatus::foreign_id, &E2eCounters::foreign_id},
      {"extended id with the same number",
       [] {
         CanFrame f = level_frame();
         f.extended = true;
         return f;
       },
       RxStatus::extended_id, &E2eCounters::extended_id},
      {"extended id 0x18FF1100",
       [] {
         CanFrame f = level_frame();
         f.extended = true;
         f.id = 0x18FF1100;
         return f;
       },
       RxStatus::extended_id, &E2eCounters::extended_id},
      {"remote frame",
       [] {
         CanFrame f;
         f.id = 0x110;
         f.rtr = true;
         f.dlc = 8;
         return f;
       },
       RxStatus::rtr, &E2eCounters::rtr},
      {"remote frame with a valid payload",
       [] {
         CanFrame f = level_frame();
         f.rtr = true;
         return f;
       },
       RxStatus::rtr, &E2eCounters::rtr},
      {"can fd frame with a valid payload",
       [] {
         CanFrame f = level_frame();
         f.fd = true;
         return f;
       },
       RxStatus::fd, &E2eCounters::fd},
      {"can fd frame of 64 bytes",
       [] {
         CanFrame f = level_frame();
         f.fd = true;
         f.dlc = 64;
         return f;
       },
       RxStatus::fd, &E2eCounters::fd},
      {"error frame",
       [] {
         CanFrame f;
         f.error = true;
         f.id = err::kBusOff;
         f.dlc = 8;
         return f;
       },
       RxStatus::error_frame, &E2eCounters::error_frames},
  };
}

TEST(CanDecode, CraftedFramesGetTheExpectedStatus) {
  for (const CraftedFrame& c : crafted_frames()) {
    const auto d = decode_level_sensor(c.make());
    EXPECT_EQ(d.status, c.expected) << c.name << ": got " << to_string(d.status);
    if (d.status != RxStatus::accepted) {
      EXPECT_EQ(d.data, LevelSensorData{}) << c.name;
    }
  }
}

TEST(E2eReceiver, EveryErrorClassIsDetectedAndCountedByItsOwnCounter) {
  for (const CraftedFrame& c : crafted_frames()) {
    LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
    rx.reset(0);
    // A valid frame first, so that the crafted one (counter 0) is not a repetition.
    ASSERT_EQ(rx.receive(level_frame(1, true, 15), 1 * kMs).status, RxStatus::accepted);
    const E2eCounters before = rx.counters();
    const RxResult<LevelSensorData> r = rx.receive(c.make(), 2 * kMs);
    EXPECT_EQ(r.status, c.expected) << c.name << ": got " << to_string(r.status);
    EXPECT_EQ(r.value.has_value(), c.expected == RxStatus::accepted) << c.name;
    E2eCounters expected = before;
    ++(expected.*c.counter);
    EXPECT_EQ(rx.counters(), expected) << c.name;
    if (c.expected != RxStatus::accepted) {
      EXPECT_EQ(rx.counters().rejected(), before.rejected() + 1) << c.name;
    }
  }
}

TEST(E2eReceiver, RejectedFrameNeverGivesAValueAndKeepsTheLastAccepted) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  rx.reset(0);
  ASSERT_TRUE(rx.receive(level_frame(111, true, 0), 1 * kMs).value.has_value());
  for (const CraftedFrame& c : crafted_frames()) {
    if (c.expected == RxStatus::accepted) continue;
    const auto r = rx.receive(c.make(), 2 * kMs);
    EXPECT_FALSE(r.value.has_value()) << c.name;
    ASSERT_TRUE(rx.last_value().has_value());
    EXPECT_EQ(rx.last_value()->level_um, 111U) << c.name;
  }
}

TEST(E2eReceiver, PumpCommandModeValueTwoIsActiveFtcAndThreeIsReserved) {
  PumpCommandReceiver rx(kDefaultCanIds.pump_command, kTimeout);
  const CanFrame active = encode(PumpCommandData{1000, true, PumpMode::active_ftc, false}, 1);
  EXPECT_EQ((active.data[4] >> 1) & 0x03, 2);
  const auto d = decode_pump_command(active);
  ASSERT_EQ(d.status, RxStatus::accepted);
  EXPECT_EQ(d.data.mode, PumpMode::active_ftc);
  CanFrame f = encode(PumpCommandData{1000, true, PumpMode::nominal, false}, 2);
  f.data[4] = static_cast<std::uint8_t>(f.data[4] | (3 << 1));
  f = with_crc(f);
  EXPECT_EQ(decode_pump_command(f).status, RxStatus::reserved_nonzero);
  EXPECT_EQ(rx.receive(f, 0).status, RxStatus::reserved_nonzero);
  CanFrame g = encode(PumpCommandData{1000, true, PumpMode::nominal, false}, 5);
  g.data[4] |= 0x10;
  EXPECT_EQ(decode_pump_command(with_crc(g)).status, RxStatus::reserved_nonzero);
  EXPECT_EQ(rx.counters().reserved, 1U);
}

TEST(E2eReceiver, PumpStatusUsesAllEightFaultBitsAndItsOwnId) {
  PumpStatusReceiver rx(kDefaultCanIds.pump_status, kTimeout);
  const auto r = rx.receive(encode(PumpStatusData{77, 0xFF}, 0), 0);
  ASSERT_EQ(r.status, RxStatus::accepted);
  EXPECT_EQ(r.value->faults, 0xFF);
  EXPECT_EQ(rx.receive(level_frame(1, true, 1), 0).status, RxStatus::foreign_id);
  EXPECT_EQ(rx.counters().foreign_id, 1U);
}

TEST(E2eReceiver, CounterWrapsFrom15To0) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  rx.reset(0);
  std::int64_t t = 0;
  for (int i = 0; i < 40; ++i) {
    const auto counter = static_cast<std::uint8_t>((13 + i) & 0x0F);
    t += 10 * kMs;
    const auto r = rx.receive(level_frame(static_cast<std::uint32_t>(i), true, counter), t);
    ASSERT_EQ(r.status, RxStatus::accepted) << "counter " << int{counter};
    EXPECT_EQ(r.skipped, 0);
    EXPECT_EQ(r.resynchronised, i == 0);
  }
  EXPECT_EQ(rx.counters().accepted, 40U);
  EXPECT_EQ(rx.counters().sequence, 0U);
  EXPECT_EQ(rx.counters().lost_frames, 0U);
}

TEST(E2eReceiver, RepetitionIsRejectedAndCounted) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  rx.reset(0);
  ASSERT_EQ(rx.receive(level_frame(10, true, 4), 1 * kMs).status, RxStatus::accepted);
  const auto r = rx.receive(level_frame(20, true, 4), 2 * kMs);  // new data, same counter: still a repetition
  EXPECT_EQ(r.status, RxStatus::repetition);
  EXPECT_FALSE(r.value.has_value());
  EXPECT_EQ(rx.receive(level_frame(10, true, 4), 3 * kMs).status, RxStatus::repetition);
  EXPECT_EQ(rx.counters().repetition, 2U);
  // The sequence goes on from the last accepted frame.
  const auto next = rx.receive(level_frame(30, true, 5), 4 * kMs);
  EXPECT_EQ(next.status, RxStatus::accepted);
  EXPECT_EQ(next.skipped, 0);
  EXPECT_EQ(rx.counters().sequence, 0U);
  EXPECT_EQ(rx.last_value()->level_um, 30U);
}

TEST(E2eReceiver, CounterJumpIsAcceptedAndTheSkippedFramesAreCountedAsLost) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  rx.reset(0);
  ASSERT_EQ(rx.receive(level_frame(1, true, 14), 1 * kMs).status, RxStatus::accepted);
  const auto r = rx.receive(level_frame(2, true, 2), 2 * kMs);  // 14 -> 2: skipped 15, 0, 1
  ASSERT_EQ(r.status, RxStatus::accepted);
  EXPECT_EQ(r.skipped, 3);
  EXPECT_FALSE(r.resynchronised);
  EXPECT_EQ(r.value->level_um, 2U);
  EXPECT_EQ(rx.counters().sequence, 1U);
  EXPECT_EQ(rx.counters().lost_frames, 3U);
  // 2 -> 1 is a jump of 15 (14 lost), not a step back.
  const auto back = rx.receive(level_frame(3, true, 1), 3 * kMs);
  ASSERT_EQ(back.status, RxStatus::accepted);
  EXPECT_EQ(back.skipped, 14);
  EXPECT_EQ(rx.counters().sequence, 2U);
  EXPECT_EQ(rx.counters().lost_frames, 17U);
  EXPECT_EQ(rx.counters().accepted, 3U);
}

TEST(E2eReceiver, TimeoutIsReportedCountedOnceAndClearedByTheNextValidFrame) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  rx.reset(0);
  ASSERT_EQ(rx.receive(level_frame(1, true, 0), 10 * kMs).status, RxStatus::accepted);
  TimeoutStatus s = rx.poll(60 * kMs);  // exactly the timeout: not yet
  EXPECT_FALSE(s.timed_out);
  EXPECT_EQ(s.age_ns, 50 * kMs);
  s = rx.poll(60 * kMs + 1);
  EXPECT_TRUE(s.timed_out);
  EXPECT_TRUE(s.newly);
  EXPECT_EQ(s.age_ns, 50 * kMs + 1);
  s = rx.poll(200 * kMs);
  EXPECT_TRUE(s.timed_out);
  EXPECT_FALSE(s.newly);
  EXPECT_EQ(s.age_ns, 190 * kMs);
  EXPECT_EQ(rx.counters().timeouts, 1U);
  ASSERT_EQ(rx.receive(level_frame(2, true, 1), 210 * kMs).status, RxStatus::accepted);
  s = rx.poll(220 * kMs);
  EXPECT_FALSE(s.timed_out);
  EXPECT_EQ(s.age_ns, 10 * kMs);
  EXPECT_EQ(rx.poll(261 * kMs).timed_out, true);
  EXPECT_EQ(rx.counters().timeouts, 2U);
}

TEST(E2eReceiver, TimeoutIsMeasuredFromResetBeforeTheFirstFrame) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  rx.reset(1000 * kMs);
  EXPECT_FALSE(rx.poll(1050 * kMs).timed_out);
  EXPECT_TRUE(rx.poll(1051 * kMs).timed_out);
  EXPECT_EQ(rx.counters().timeouts, 1U);
  // Without reset, the clock starts at the first call.
  PumpStatusReceiver lazy(kDefaultCanIds.pump_status, kTimeout);
  EXPECT_FALSE(lazy.poll(5000 * kMs).timed_out);
  EXPECT_TRUE(lazy.poll(5051 * kMs).timed_out);
}

TEST(E2eReceiver, LateFrameCountsTheTimeoutEvenWithoutPoll) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  rx.reset(0);
  ASSERT_EQ(rx.receive(level_frame(1, true, 0), 0).status, RxStatus::accepted);
  const auto r = rx.receive(level_frame(2, true, 1), 51 * kMs);
  ASSERT_EQ(r.status, RxStatus::accepted);
  EXPECT_TRUE(r.resynchronised);
  EXPECT_EQ(rx.counters().timeouts, 1U);
  EXPECT_FALSE(rx.poll(52 * kMs).timed_out);
}

TEST(E2eReceiver, CorruptFramesDoNotKeepTheTimeoutAway) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  rx.reset(0);
  ASSERT_EQ(rx.receive(level_frame(1, true, 0), 0).status, RxStatus::accepted);
  for (std::int64_t t = 5 * kMs; t <= 100 * kMs; t += 5 * kMs) {
    CanFrame bad = level_frame(2, true, 1);
    bad.data[0] ^= 0xFF;
    EXPECT_EQ(rx.receive(bad, t).status, RxStatus::crc_mismatch);
    EXPECT_EQ(rx.receive(level_frame(1, true, 0), t).status, RxStatus::repetition);
  }
  EXPECT_TRUE(rx.poll(100 * kMs).timed_out);
  EXPECT_EQ(rx.counters().timeouts, 1U);
}

TEST(E2eReceiver, FirstFrameAfterATimeoutResynchronisesWithoutASequenceError) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  rx.reset(0);
  ASSERT_EQ(rx.receive(level_frame(1, true, 3), 0).status, RxStatus::accepted);
  ASSERT_TRUE(rx.poll(100 * kMs).timed_out);
  const auto r = rx.receive(level_frame(2, true, 9), 110 * kMs);
  ASSERT_EQ(r.status, RxStatus::accepted);
  EXPECT_TRUE(r.resynchronised);
  EXPECT_EQ(r.skipped, 0);
  EXPECT_EQ(rx.counters().sequence, 0U);
  EXPECT_EQ(rx.counters().lost_frames, 0U);
  // After it, the sequence is checked again.
  const auto jump = rx.receive(level_frame(3, true, 11), 120 * kMs);
  EXPECT_EQ(jump.skipped, 1);
  EXPECT_FALSE(jump.resynchronised);
  EXPECT_EQ(rx.counters().sequence, 1U);
}

TEST(E2eReceiver, RepeatedFrameAfterATimeoutIsStillRejected) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  rx.reset(0);
  ASSERT_EQ(rx.receive(level_frame(1, true, 3), 0).status, RxStatus::accepted);
  ASSERT_TRUE(rx.poll(100 * kMs).timed_out);
  EXPECT_EQ(rx.receive(level_frame(1, true, 3), 110 * kMs).status, RxStatus::repetition);
  EXPECT_TRUE(rx.poll(111 * kMs).timed_out);
}

TEST(E2eReceiver, ResetForgetsTheSequenceButKeepsTheCounters) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  rx.reset(0);
  ASSERT_EQ(rx.receive(level_frame(1, true, 3), 0).status, RxStatus::accepted);
  rx.reset(10 * kMs);
  const auto r = rx.receive(level_frame(1, true, 3), 11 * kMs);
  EXPECT_EQ(r.status, RxStatus::accepted);
  EXPECT_TRUE(r.resynchronised);
  EXPECT_EQ(rx.counters().accepted, 2U);
}

TEST(E2eReceiver, TxSequencerFramesAreAllAcceptedInSequence) {
  TxSequencer tx(14);
  EXPECT_EQ(tx.peek(), 14);
  PumpCommandReceiver rx(kDefaultCanIds.pump_command, kTimeout);
  rx.reset(0);
  for (int i = 0; i < 100; ++i) {
    const std::uint8_t c = tx.next();
    EXPECT_EQ(c, (14 + i) % 16);
    const EncodedFrame e = encode_pump_command(1e-5 * i, i % 2 == 0, PumpMode::ftc, false, c);
    const auto r = rx.receive(e.frame, i * 10 * kMs);
    ASSERT_EQ(r.status, RxStatus::accepted);
    EXPECT_EQ(r.value->flow_ul_s, static_cast<std::uint32_t>(i * 10000));
  }
  EXPECT_EQ(rx.counters().accepted, 100U);
  EXPECT_EQ(rx.counters().rejected(), 0U);
  EXPECT_EQ(rx.counters().sequence, 0U);
  tx.reset(20);
  EXPECT_EQ(tx.next(), 4);
}

TEST(E2eReceiver, CountersHaveATelemetryNameForEachClass) {
  const std::array<std::string_view, E2eCounters::kCount> expected{
      "crc",        "dlc",         "reserved", "repetition", "sequence", "lost_frames", "timeouts",
      "foreign_id", "extended_id", "rtr",      "fd",         "accepted", "error_frames"};
  EXPECT_EQ(E2eCounters::kNames, expected);
  E2eCounters c;
  c.crc = 1, c.dlc = 2, c.reserved = 3, c.repetition = 4, c.sequence = 5, c.lost_frames = 6, c.timeouts = 7;
  c.foreign_id = 8, c.extended_id = 9, c.rtr = 10, c.fd = 11, c.accepted = 12, c.error_frames = 13;
  const auto v = c.values();
  for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(v[i], i + 1) << E2eCounters::kNames[i];
}

TEST(E2eReceiver, StatusNamesAreDistinct) {
  std::map<std::string, int> seen;
  for (int s = 0; s <= static_cast<int>(RxStatus::error_frame); ++s) ++seen[to_string(static_cast<RxStatus>(s))];
  EXPECT_EQ(seen.size(), static_cast<std::size_t>(RxStatus::error_frame) + 1);
  EXPECT_EQ(seen.count("unknown"), 0U);
}

TEST(E2eReceiver, ReceivePollEncodeAndClassifyDoNotAllocate) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  PumpStatusReceiver status_rx(kDefaultCanIds.pump_status, kTimeout);
  TxSequencer tx;
  CanFrame error;
  error.error = true;
  error.id = err::kController;
  error.data[1] = err::kCtrlTxPassive;
  std::uint64_t sink = 0;
  g_allocations = 0;
  g_count_allocations = true;
  rx.reset(0);
  for (int i = 0; i < 1000; ++i) {
    const EncodedFrame e = encode_level_sensor(0.001 * i, true, tx.next());
    CanFrame f = e.frame;
    if (i % 7 == 0) f.data[3] ^= 0x40;
    sink += rx.receive(f, i * kMs).value.has_value() ? 1 : 0;
    sink += rx.poll(i * kMs).timed_out ? 1 : 0;
    sink += status_rx.receive(encode_pump_status(1e-6, 0, tx.peek()).frame, i * kMs).counter;
    sink += encode_pump_command(1e-4, true, PumpMode::ftc, false, tx.peek()).frame.data[7];
    sink += static_cast<std::uint64_t>(classify_error_frame(error).state);
    sink += static_cast<std::uint64_t>(route_rx(f));
  }
  g_count_allocations = false;
  EXPECT_EQ(g_allocations.load(), 0U);
  EXPECT_GT(sink, 0U);
}

// -------------------------------------------------------------------------------------
// Seeded randomized property: corruption is never accepted
// -------------------------------------------------------------------------------------

// Independent oracle: is this a valid LevelSensor frame?
bool oracle_valid_level_frame(const CanFrame& f) {
  if (f.error || f.extended || f.rtr || f.fd || f.id != 0x110 || f.dlc != 8) return false;
  const std::uint8_t crc = crc8_j1850(f.data.data(), 7);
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
        f.data[7] = frame_crc(f);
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
      ASSERT_EQ(frame_crc(f), f.data[7]);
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
    if (frame_crc(f) != f.data[7]) {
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

// -------------------------------------------------------------------------------------
// Routing and error frames
// -------------------------------------------------------------------------------------

TEST(CanRoute, ErrorFramesPumpStatusAndEverythingElseGoWhereDocumented) {
  CanFrame e;
  e.error = true;
  e.id = kDefaultCanIds.pump_status;  // class bits that happen to equal the ID: still an error frame
  EXPECT_EQ(route_rx(e), RxRoute::error_frame);
  EXPECT_EQ(route_rx(encode(PumpStatusData{1, 0}, 0)), RxRoute::pump_status);
  CanFrame ext = encode(PumpStatusData{1, 0}, 0);
  ext.extended = true;
  EXPECT_EQ(route_rx(ext), RxRoute::pump_status);
  EXPECT_EQ(route_rx(level_frame()), RxRoute::level_sensor);
  EXPECT_EQ(route_rx(encode(PumpCommandData{}, 0)), RxRoute::level_sensor);  // a foreign pump command
  EXPECT_EQ(route_rx(encode(LevelSensorData{}, 0, 0x123)), RxRoute::level_sensor);
  const CanIds ids{0x100, 0x200, 0x300};
  EXPECT_EQ(route_rx(encode(PumpStatusData{}, 0, 0x300), ids), RxRoute::pump_status);
  EXPECT_EQ(route_rx(encode(PumpStatusData{}, 0), ids), RxRoute::level_sensor);
}

CanFrame error_frame(std::uint32_t classes, std::uint8_t ctrl = 0) {
  CanFrame f;
  f.error = true;
  f.id = classes;
  f.dlc = 8;
  f.data[1] = ctrl;
  return f;
}

TEST(CanErrorFrame, BusOffIsClassified) {
  const ErrorFrameInfo e = classify_error_frame(error_frame(err::kBusOff));
  EXPECT_TRUE(e.is_error_frame);
  EXPECT_TRUE(e.bus_off);
  EXPECT_EQ(e.state, BusState::bus_off);
  EXPECT_FALSE(e.controller);
  // Bus-off wins over passive bits reported in the same frame.
  EXPECT_EQ(classify_error_frame(error_frame(err::kBusOff | err::kController, err::kCtrlTxPassive)).state,
            BusState::bus_off);
}

TEST(CanErrorFrame, ControllerRxOrTxPassiveIsErrorPassive) {
  const ErrorFrameInfo rx = classify_error_frame(error_frame(err::kController, err::kCtrlRxPassive));
  EXPECT_TRUE(rx.controller);
  EXPECT_TRUE(rx.rx_passive);
  EXPECT_FALSE(rx.tx_passive);
  EXPECT_EQ(rx.state, BusState::error_passive);
  const ErrorFrameInfo tx = classify_error_frame(error_frame(err::kController, err::kCtrlTxPassive));
  EXPECT_TRUE(tx.tx_passive);
  EXPECT_FALSE(tx.rx_passive);
  EXPECT_EQ(tx.state, BusState::error_passive);
  // Controller bits in data[1] mean nothing without the controller class.
  const ErrorFrameInfo none = classify_error_frame(error_frame(err::kProtocol, err::kCtrlTxPassive));
  EXPECT_FALSE(none.tx_passive);
  EXPECT_EQ(none.state, BusState::unknown);
}

TEST(CanErrorFrame, WarningOverflowAndOtherClassesAreReported) {
  const ErrorFrameInfo w =
      classify_error_frame(error_frame(err::kController, err::kCtrlRxWarning | err::kCtrlRxOverflow));
  EXPECT_TRUE(w.rx_warning);
  EXPECT_TRUE(w.rx_overflow);
  EXPECT_FALSE(w.tx_overflow);
  EXPECT_EQ(w.state, BusState::error_warning);
  CanFrame p = error_frame(err::kProtocol | err::kNoAck | err::kBusError | err::kTxTimeout | err::kLostArbitration |
                           err::kTransceiver | err::kErrorCounters);
  p.data[2] = 0x04;
  p.data[3] = 0x0F;
  p.data[6] = 130;
  p.data[7] = 7;
  const ErrorFrameInfo e = classify_error_frame(p);
  EXPECT_TRUE(e.protocol_violation && e.no_ack && e.bus_error && e.tx_timeout && e.lost_arbitration && e.transceiver &&
              e.has_error_counters);
  EXPECT_EQ(e.protocol_type, 0x04);
  EXPECT_EQ(e.protocol_location, 0x0F);
  EXPECT_EQ(e.tx_error_count, 130);
  EXPECT_EQ(e.rx_error_count, 7);
  EXPECT_EQ(e.state, BusState::unknown);
}

TEST(CanErrorFrame, RestartedOrBackToActiveIsErrorActive) {
  const ErrorFrameInfo r = classify_error_frame(error_frame(err::kRestarted));
  EXPECT_TRUE(r.restarted);
  EXPECT_EQ(r.state, BusState::error_active);
  const ErrorFrameInfo a = classify_error_frame(error_frame(err::kController, err::kCtrlActive));
  EXPECT_TRUE(a.back_to_active);
  EXPECT_EQ(a.state, BusState::error_active);
  EXPECT_STREQ(to_string(BusState::bus_off), "bus_off");
}

TEST(CanErrorFrame, DataFrameIsNotAnErrorFrame) {
  const ErrorFrameInfo e = classify_error_frame(level_frame());
  EXPECT_FALSE(e.is_error_frame);
  EXPECT_EQ(e.state, BusState::unknown);
  EXPECT_FALSE(e.bus_off);
}

TEST(CanErrorFrame, ErrorFrameIsRejectedByTheReceiverAndLeavesTheSequenceAlone) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  rx.reset(0);
  ASSERT_EQ(rx.receive(level_frame(1, true, 5), 0).status, RxStatus::accepted);
  CanFrame e = error_frame(err::kController, err::kCtrlRxPassive);
  e.data = level_frame(1, true, 6).data;  // even a valid-looking payload
  EXPECT_EQ(rx.receive(e, kMs).status, RxStatus::error_frame);
  EXPECT_EQ(rx.counters().error_frames, 1U);
  const auto r = rx.receive(level_frame(2, true, 6), 2 * kMs);
  EXPECT_EQ(r.status, RxStatus::accepted);
  EXPECT_EQ(r.skipped, 0);
}

#ifdef TANK_HAVE_LINUX_CAN_ERROR_H
TEST(CanErrorFrame, BitMeaningsMatchLinuxCanErrorH) {
  static_assert(err::kTxTimeout == CAN_ERR_TX_TIMEOUT);
  static_assert(err::kLostArbitration == CAN_ERR_LOSTARB);
  static_assert(err::kController == CAN_ERR_CRTL);
  static_assert(err::kProtocol == CAN_ERR_PROT);
  static_assert(err::kTransceiver == CAN_ERR_TRX);
  static_assert(err::kNoAck == CAN_ERR_ACK);
  static_assert(err::kBusOff == CAN_ERR_BUSOFF);
  static_assert(err::kBusError == CAN_ERR_BUSERROR);
  static_assert(err::kRestarted == CAN_ERR_RESTARTED);
  static_assert(err::kCtrlRxOverflow == CAN_ERR_CRTL_RX_OVERFLOW);
  static_assert(err::kCtrlTxOverflow == CAN_ERR_CRTL_TX_OVERFLOW);
  static_assert(err::kCtrlRxWarning == CAN_ERR_CRTL_RX_WARNING);
  static_assert(err::kCtrlTxWarning == CAN_ERR_CRTL_TX_WARNING);
  static_assert(err::kCtrlRxPassive == CAN_ERR_CRTL_RX_PASSIVE);
  static_assert(err::kCtrlTxPassive == CAN_ERR_CRTL_TX_PASSIVE);
  static_assert(err::kCtrlActive == CAN_ERR_CRTL_ACTIVE);
  static_assert(kStandardIdMax == CAN_SFF_MASK);
#ifdef CAN_ERR_CNT
  static_assert(err::kErrorCounters == CAN_ERR_CNT);
#endif
  SUCCEED();
}
#endif

// -------------------------------------------------------------------------------------
// DBC
// -------------------------------------------------------------------------------------

const std::filesystem::path kDbcPath = std::filesystem::path(TANK_SOURCE_DIR) / "config" / "tank.dbc";

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(CanDbc, GeneratedTextIsConfigTankDbcByteForByte) {
  ASSERT_TRUE(std::filesystem::exists(kDbcPath)) << kDbcPath;
  const std::string file = read_file(kDbcPath);
  const std::string generated = generate_dbc(kDefaultCanIds);
  EXPECT_EQ(generated.size(), file.size());
  if (generated != file) {
    std::size_t i = 0;
    while (i < generated.size() && i < file.size() && generated[i] == file[i]) ++i;
    ADD_FAILURE() << "config/tank.dbc differs from generate_dbc() at byte " << i
                  << ":\n  file:      " << file.substr(i, 60) << "\n  generated: " << generated.substr(i, 60);
  }
  EXPECT_EQ(generate_dbc(), generated);
}

TEST(CanDbc, GeneratedTextUsesTheGivenIds) {
  const std::string s = generate_dbc(CanIds{0x100, 0x7FF, 0x001});
  EXPECT_NE(s.find("BO_ 256 LevelSensor: 8 LEVEL_SENSOR\n"), std::string::npos);
  EXPECT_NE(s.find("BO_ 2047 PumpCommand: 8 TANKD\n"), std::string::npos);
  EXPECT_NE(s.find("BO_ 1 PumpStatus: 8 PUMP\n"), std::string::npos);
  EXPECT_NE(s.find("VAL_ 2047 Pump_Mode 0 \"Nominal\" 1 \"FTC\" 2 \"ActiveFTC\" ;\n"), std::string::npos);
  EXPECT_EQ(s.find(" 272 "), std::string::npos);
  EXPECT_EQ(s.find(" 528 "), std::string::npos);
  EXPECT_EQ(s.find(" 529 "), std::string::npos);
}

// Loads the DBC with canmatrix; for every "id:hex" argument decodes the frame
// (prints each signal's raw and physical value) and encodes the decoded raw
// values again (prints the bytes).
constexpr const char* kCanmatrixCheck = R"PY(
import sys
try:
    import canmatrix
    import canmatrix.formats
except Exception as e:
    print("\nERROR import canmatrix failed (apt-get install python3-canmatrix): %r" % (e,))
    sys.exit(2)
print("")
try:
    db = canmatrix.formats.loadp_flat(sys.argv[1])
    print("FRAMES %d" % len(db.frames))
    for arg in sys.argv[2:]:
        fid, data = arg.split(":")
        fid = int(fid)
        frame = db.frame_by_id(canmatrix.ArbitrationId(fid))
        if frame is None:
            print("ERROR no frame %d" % fid)
            sys.exit(3)
        decoded = frame.decode(bytearray.fromhex(data))
        for name, sig in decoded.items():
            print("SIG %d %s %s %s %s" % (fid, data, name, sig.raw_value, sig.phys_value))
        raw = dict((name, sig.raw_value) for name, sig in decoded.items())
        print("ENC %d %s %s" % (fid, data, bytes(frame.encode(raw)).hex()))
    print("DONE")
except Exception as e:
    import traceback
    print("ERROR " + repr(e))
    traceback.print_exc(file=sys.stdout)
    sys.exit(4)
)PY";

struct PythonRun {
  int exit_code{-1};
  std::string output;
};

PythonRun run_python(const std::string& script, const std::vector<std::string>& args) {
  char tmpl[] = "/tmp/tank_can_dbc_check_XXXXXX";
  const int fd = mkstemp(tmpl);
  if (fd < 0) return {};
  const std::string script_path = tmpl;
  if (write(fd, script.data(), script.size()) != static_cast<ssize_t>(script.size())) {
    close(fd);
    return {};
  }
  close(fd);
  std::string cmd = "/usr/bin/python3 '" + script_path + "'";
  for (const std::string& a : args) cmd += " '" + a + "'";
  cmd += " 2>&1";
  PythonRun r;
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[4096];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
    const int status = pclose(p);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::filesystem::remove(script_path);
  return r;
}

TEST(CanDbc, CanmatrixDecodesCxxEncodedFramesToTheSameValuesAndEncodesTheSameBytes) {
  ASSERT_TRUE(std::filesystem::exists(kDbcPath)) << kDbcPath;
  struct Expected {
    CanFrame frame;
    std::map<std::string, std::uint64_t> raw;  // signal -> raw value the C++ decoder gives
    double level_m{std::nan("")};              // LevelSensor only
  };
  std::vector<Expected> cases;
  for (double m : {0.0, 1e-6, 0.305419896, 0.5, 1.25, 4294.967295}) {
    for (std::uint8_t counter : {0, 7, 15}) {
      const EncodedFrame e = encode_level_sensor(m, counter != 7, counter);
      const auto d = decode_level_sensor(e.frame);
      cases.push_back({e.frame,
                       {{"Level_um", d.data.level_um},
                        {"Level_Valid", d.data.valid ? 1U : 0U},
                        {"Level_Counter", d.counter},
                        {"Level_Crc", e.frame.data[7]}},
                       d.data.level_m()});
    }
  }
  for (int bits = 0; bits < 8; ++bits) {
    const EncodedFrame e = encode_pump_command(1e-9 * (0x89ABCDEF >> bits), (bits & 1) != 0,
                                               (bits & 2) != 0 ? PumpMode::ftc : PumpMode::nominal, (bits & 4) != 0,
                                               static_cast<std::uint8_t>(bits * 2));
    const auto d = decode_pump_command(e.frame);
    cases.push_back({e.frame,
                     {{"Pump_Flow_uLps", d.data.flow_ul_s},
                      {"Pump_Enable", d.data.enable ? 1U : 0U},
                      {"Pump_Mode", static_cast<std::uint64_t>(d.data.mode)},
                      {"Pump_SafeState", d.data.safe_state ? 1U : 0U},
                      {"Pump_Counter", d.counter},
                      {"Pump_Crc", e.frame.data[7]}}});
  }
  for (std::uint8_t faults : {0x00, 0x01, 0x80, 0xFF}) {
    const EncodedFrame e = encode_pump_status(2.5e-4, faults, faults & 0x0F);
    const auto d = decode_pump_status(e.frame);
    cases.push_back({e.frame,
                     {{"PumpStatus_Flow_uLps", d.data.delivered_ul_s},
                      {"PumpStatus_Faults", d.data.faults},
                      {"PumpStatus_Counter", d.counter},
                      {"PumpStatus_Crc", e.frame.data[7]}}});
  }
  std::vector<std::string> args{kDbcPath.string()};
  for (const Expected& c : cases) args.push_back(std::to_string(c.frame.id) + ":" + hex(c.frame));

  const PythonRun run = run_python(kCanmatrixCheck, args);
  ASSERT_EQ(run.exit_code, 0) << "the canmatrix check failed:\n" << run.output;

  // key "id:hex" -> signal -> (raw, phys); and -> re-encoded hex
  std::map<std::string, std::map<std::string, std::pair<std::string, std::string>>> sigs;
  std::map<std::string, std::string> encoded;
  std::istringstream lines(run.output);
  std::string line;
  bool done = false;
  int frames = -1;
  while (std::getline(lines, line)) {
    std::istringstream w(line);
    std::string tag, id, data;
    w >> tag;
    if (tag == "SIG") {
      std::string name, raw, phys;
      w >> id >> data >> name >> raw >> phys;
      sigs[id + ":" + data][name] = {raw, phys};
    } else if (tag == "ENC") {
      std::string bytes;
      w >> id >> data >> bytes;
      encoded[id + ":" + data] = bytes;
    } else if (tag == "FRAMES") {
      w >> frames;
    } else if (tag == "DONE") {
      done = true;
    }
  }
  ASSERT_TRUE(done) << run.output;
  EXPECT_EQ(frames, 3);
  for (const Expected& c : cases) {
    const std::string key = std::to_string(c.frame.id) + ":" + hex(c.frame);
    SCOPED_TRACE(key);
    ASSERT_EQ(sigs.count(key), 1U) << run.output;
    const auto& got = sigs.at(key);
    EXPECT_EQ(got.size(), c.raw.size()) << "the DBC has other signals than the C++ codec";
    for (const auto& [name, raw] : c.raw) {
      ASSERT_EQ(got.count(name), 1U) << "signal " << name << " missing";
      EXPECT_EQ(got.at(name).first, std::to_string(raw)) << name;
      // Factor 1, offset 0: the physical value is the raw value (um, uL/s, flags).
      EXPECT_EQ(std::stod(got.at(name).second), static_cast<double>(raw)) << name;
    }
    if (!std::isnan(c.level_m)) {
      const double canmatrix_level_m = std::stod(got.at("Level_um").second) / 1e6;
      EXPECT_DOUBLE_EQ(canmatrix_level_m, c.level_m);
    }
    EXPECT_EQ(encoded[key], hex(c.frame)) << "canmatrix encodes other bytes than the C++ encoder";
  }
}

}  // namespace
