// The CAN protocol's decoders and E2E receivers: every IEC 61784-3 error
// class detected and counted by its own counter, from a table of crafted
// frames; sequence, timeout and resynchronisation; no allocation.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "alloc_counter.hpp"
#include "can_test_support.hpp"
#include "tank/drivers/can_protocol.hpp"

namespace {

using namespace tank::drivers::can;
using namespace tank::drivers::can::test;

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
  f = with_crc(f, MessageType::pump_command);
  EXPECT_EQ(decode_pump_command(f).status, RxStatus::reserved_nonzero);
  EXPECT_EQ(rx.receive(f, 0).status, RxStatus::reserved_nonzero);
  CanFrame g = encode(PumpCommandData{1000, true, PumpMode::nominal, false}, 5);
  g.data[4] |= 0x10;
  EXPECT_EQ(decode_pump_command(with_crc(g, MessageType::pump_command)).status, RxStatus::reserved_nonzero);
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
  std::uint64_t allocations = 0;
  {
    tank::test::AllocationScope counting;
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
    allocations = counting.allocations();
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_GT(sink, 0U);
}

}  // namespace
