// can::Channel's bounded drain and the SocketCAN driver's babbling detection,
// on a fake socket: one end of a socketpair(AF_UNIX, SOCK_SEQPACKET) whose
// packets are struct can_frame of CAN_MTU bytes, which the channel reads as
// it reads a raw CAN socket (non-blocking, one frame per datagram).
#include <linux/can.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <optional>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "tank/config/can_bus.hpp"
#include "tank/drivers/can_channel.hpp"
#include "tank/drivers/can_protocol.hpp"
#include "tank/drivers/socketcan_driver.hpp"
#include "tank/sys/fd.hpp"

namespace tank::drivers {
namespace {

// A socketpair: `ours` goes to the channel, `peer` plays the bus. The
// kernel stamps what `ours` receives (SO_TIMESTAMPNS) when `stamped`, as it
// does on the raw CAN socket Channel::open() sets up.
struct FakeBus {
  explicit FakeBus(bool stamped = false) {
    int fds[2] = {-1, -1};
    if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK | SOCK_CLOEXEC, 0, fds) != 0) {
      ADD_FAILURE() << "socketpair: " << errno;
      return;
    }
    ours = sys::Fd(fds[0]);
    peer = sys::Fd(fds[1]);
    // Room for a flood: the default unix buffer holds far fewer datagrams.
    const int bytes = 4 * 1024 * 1024;
    ::setsockopt(ours.get(), SOL_SOCKET, SO_RCVBUF, &bytes, sizeof bytes);
    ::setsockopt(peer.get(), SOL_SOCKET, SO_SNDBUF, &bytes, sizeof bytes);
    const int on = 1;
    if (stamped && ::setsockopt(ours.get(), SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) != 0) {
      ADD_FAILURE() << "SO_TIMESTAMPNS: " << errno;
    }
  }
  // Queues one frame; false when the socket is full.
  bool send(const can::CanFrame& f) {
    const can_frame k = can::to_kernel(f);
    return ::send(peer.get(), &k, sizeof k, MSG_DONTWAIT) == static_cast<ssize_t>(sizeof k);
  }
  // The next frame the channel sent, if any.
  std::optional<can::CanFrame> receive() {
    can_frame k{};
    if (::recv(peer.get(), &k, sizeof k, MSG_DONTWAIT) != static_cast<ssize_t>(sizeof k)) return std::nullopt;
    canfd_frame fd{};
    std::memcpy(&fd, &k, sizeof k);
    return can::from_kernel(fd, false);
  }
  bool send_raw(const void* data, std::size_t n) {
    return ::send(peer.get(), data, n, MSG_DONTWAIT) == static_cast<ssize_t>(n);
  }
  // A frame on `id` whose first byte numbers it.
  static can::CanFrame numbered(std::uint32_t id, std::uint8_t n) {
    can::CanFrame f;
    f.id = id;
    f.dlc = 8;
    f.data[0] = n;
    return f;
  }
  sys::Fd ours;
  sys::Fd peer;
};

// A channel on the fake bus.
struct ChannelOnFakeBus {
  static can::ChannelOptions options() {
    can::ChannelOptions o;
    o.interface = "fake0";
    return o;
  }
  ChannelOnFakeBus() { ch.adopt(std::move(bus.ours)); }
  FakeBus bus;
  can::Channel ch{options()};
};

TEST(CanChannel, DrainStopsAtItsBoundAndLeavesTheRestQueuedInOrder) {
  ChannelOnFakeBus t;
  FakeBus& bus = t.bus;
  can::Channel& ch = t.ch;
  ASSERT_TRUE(ch.attached());
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(bus.send(FakeBus::numbered(0x110, static_cast<std::uint8_t>(i))));
  std::vector<int> seen;
  const auto collect = [&](const can::CanFrame& f) { seen.push_back(f.data[0]); };

  // 40 of 100 (two batches of 32 and one of 8): at the bound.
  can::DrainResult r = ch.drain(0, 40, collect);
  EXPECT_EQ(r.frames, 40U);
  EXPECT_EQ(r.taken, 40U);
  EXPECT_TRUE(r.bound_hit);
  EXPECT_FALSE(r.lost);
  // The next 40, then the last 20: the queue empties before the bound.
  r = ch.drain(0, 40, collect);
  EXPECT_EQ(r.frames, 40U);
  EXPECT_TRUE(r.bound_hit);
  r = ch.drain(0, 40, collect);
  EXPECT_EQ(r.frames, 20U);
  EXPECT_FALSE(r.bound_hit);
  ASSERT_EQ(seen.size(), 100U);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(seen[static_cast<std::size_t>(i)], i) << "FIFO order";
  // Nothing queued: nothing taken, not at the bound.
  r = ch.drain(0, 40, collect);
  EXPECT_EQ(r.frames, 0U);
  EXPECT_FALSE(r.bound_hit);
}

TEST(CanChannel, ABoundOfOneTakesOneFrame) {
  ChannelOnFakeBus t;
  FakeBus& bus = t.bus;
  can::Channel& ch = t.ch;
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(bus.send(FakeBus::numbered(0x110, static_cast<std::uint8_t>(i))));
  int n = 0;
  const can::DrainResult r = ch.drain(0, 1, [&](const can::CanFrame& f) { n += 1 + f.data[0]; });
  EXPECT_EQ(r.frames, 1U);
  EXPECT_TRUE(r.bound_hit);
  EXPECT_EQ(n, 1) << "the oldest frame";
}

TEST(CanChannel, ReadsOfABadSizeCountTowardTheBoundAndAsErrors) {
  ChannelOnFakeBus t;
  FakeBus& bus = t.bus;
  can::Channel& ch = t.ch;
  const unsigned char junk[5] = {1, 2, 3, 4, 5};
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(bus.send_raw(junk, sizeof junk));
  ASSERT_TRUE(bus.send(FakeBus::numbered(0x110, 7)));
  int frames = 0;
  can::DrainResult r = ch.drain(0, 8, [&](const can::CanFrame&) { ++frames; });
  EXPECT_EQ(r.taken, 8U);
  EXPECT_EQ(r.frames, 0U);
  EXPECT_TRUE(r.bound_hit) << "a flood of bad reads is bounded too";
  EXPECT_EQ(ch.counters().rx_errors, 8U);
  r = ch.drain(0, 8, [&](const can::CanFrame& f) {
    ++frames;
    EXPECT_EQ(f.data[0], 7);
  });
  EXPECT_EQ(r.taken, 3U);
  EXPECT_EQ(frames, 1);
  EXPECT_EQ(ch.counters().rx_errors, 10U);
}

TEST(CanChannel, AClosedPeerIsLikeAnEmptyQueueOrAtMostTheBound) {
  // A raw CAN socket never reports end-of-file; a socketpair does. Either
  // way the drain must return, within its bound.
  ChannelOnFakeBus t;
  FakeBus& bus = t.bus;
  can::Channel& ch = t.ch;
  bus.peer.reset();
  const can::DrainResult r = ch.drain(0, 16, [](const can::CanFrame&) {});
  EXPECT_EQ(r.frames, 0U);
  EXPECT_LE(r.taken, 16U);
}

// --- Receive times --------------------------------------------------------

constexpr std::int64_t kSec = 1'000'000'000;
constexpr std::int64_t kMsec = 1'000'000;

TEST(FrameAge, IsTheTimeSinceTheKernelStampedItOnAStillClock) {
  const can::ClockPair now{1'700'000'000 * kSec, 5000 * kSec};
  EXPECT_EQ(can::frame_age_ns(now.realtime_ns - 250 * kMsec, now, now.offset_ns()), 250 * kMsec);
  EXPECT_EQ(can::frame_age_ns(now.realtime_ns, now, now.offset_ns()), 0);
  EXPECT_EQ(can::frame_age_ns(now.realtime_ns + 500'000, now, now.offset_ns()), 0) << "within the slack: new, never negative";
}

TEST(FrameAge, AStepOfTheRealtimeClockBetweenDrainsNeverAgesAFrame) {
  // The previous drain saw offset `before`; CLOCK_REALTIME then stepped by
  // `step`. Frames stamped before the step carry the old offset, those after
  // it the new one.
  const std::int64_t mono_now = 5000 * kSec;
  const std::int64_t before = 1'700'000'000 * kSec;
  for (const std::int64_t step : {3600 * kSec, -3600 * kSec, 30 * kSec, -30 * kSec}) {
    const can::ClockPair now{mono_now + before + step, mono_now};
    // Received 4 s ago, before the step:
    EXPECT_EQ(can::frame_age_ns(mono_now - 4 * kSec + before, now, before), 4 * kSec) << "step " << step;
    // Received 10 ms ago, after the step:
    EXPECT_EQ(can::frame_age_ns(mono_now - 10 * kMsec + before + step, now, before), 10 * kMsec) << "step " << step;
  }
  // A step shorter than a frame's age can make that frame seem younger by
  // at most the step, never older.
  const std::int64_t step = 2 * kSec;
  const can::ClockPair now{mono_now + before + step, mono_now};
  const std::int64_t age = can::frame_age_ns(mono_now - 3 * kSec + before + step, now, before);
  EXPECT_LE(age, 3 * kSec);
  EXPECT_GE(age, 3 * kSec - step);
}

TEST(CanChannel, HandsEachFrameItsKernelReceiveTimeOnTheCallersClock) {
  FakeBus bus(/*stamped=*/true);
  can::Channel ch{ChannelOnFakeBus::options()};
  ch.adopt(std::move(bus.ours));
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(bus.send(FakeBus::numbered(0x110, static_cast<std::uint8_t>(i))));
  // These five wait in the queue (tankd stalled) for at least 200 ms.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_TRUE(bus.send(FakeBus::numbered(0x110, 5)));
  const std::int64_t now = 42 * kSec;  // any clock of the caller's
  std::vector<std::int64_t> rx;
  const can::DrainResult r = ch.drain(now, 40, [&](const can::CanFrame&, std::int64_t rx_ns) { rx.push_back(rx_ns); });
  ASSERT_EQ(r.frames, 6U);
  for (int i = 0; i < 5; ++i) EXPECT_LE(rx[i], now - 200 * kMsec) << "frame " << i << " waited 200 ms or more";
  EXPECT_GT(rx[5], rx[4]) << "the one sent after the wait is newer";
  EXPECT_LE(rx[5], now);
}

TEST(CanChannel, FramesWithoutAStampTakeTheDrainsTime) {
  ChannelOnFakeBus t;  // not stamped
  ASSERT_TRUE(t.bus.send(FakeBus::numbered(0x110, 1)));
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::int64_t rx = -1;
  (void)t.ch.drain(7 * kSec, 4, [&](const can::CanFrame&, std::int64_t rx_ns) { rx = rx_ns; });
  EXPECT_EQ(rx, 7 * kSec);
}

TEST(CanChannel, DerivedBoundsFollowTheBitRateAndThePeriod) {
  // 2 x the 8-byte frames (111 bits at the shortest) the bus carries.
  EXPECT_EQ(config::derived_rx_bound(0.010, 500000), 91U);  // 2 x 45.05
  EXPECT_EQ(config::derived_rx_bound(0.001, 500000), 10U);  // 2 x 4.5
  EXPECT_EQ(config::derived_rx_bound(0.001, 1000000), 19U);
  EXPECT_EQ(config::derived_rx_bound(0.001, 125000), 3U);
  EXPECT_EQ(config::derived_rx_bound(1e-6, 500000), 1U) << "never 0";
  EXPECT_EQ(config::can_frames_in(0.010, 500000), 46U);
  EXPECT_EQ(SocketCanParams{}.max_rx_per_cycle, config::derived_rx_bound(0.010, 500000))
      << "the driver's default is the derived bound at the defaults";
  config::Config c;
  EXPECT_EQ(config::resolved_max_rx_per_cycle(c), 91U);
  c.loop.period_ms = 1.0;
  EXPECT_EQ(config::resolved_max_rx_per_cycle(c), 10U);
  c.driver.socketcan.max_rx_per_cycle = 500;
  EXPECT_EQ(config::resolved_max_rx_per_cycle(c), 500U);
}

// --- The SocketCAN driver on the fake bus -----------------------------------

// A command that runs the pump at 0.1 L/s.
PumpCommand pumping() {
  PumpCommand cmd;
  cmd.flow_m3_s = 1e-4;
  cmd.enable = true;
  cmd.safe_state = false;
  return cmd;
}

struct DriverOnFakeBus {
  static SocketCanParams params() {
    SocketCanParams p;
    p.interface = "fake0";
    p.max_rx_per_cycle = 91;
    p.babble = BabbleParams{100.0, 4.0, 3};
    return p;
  }
  // `stamped`: the kernel stamps the frames (Channel::open()'s SO_TIMESTAMPNS).
  explicit DriverOnFakeBus(const SocketCanParams& p = params(), bool stamped = false) : bus(stamped), driver(p) {
    driver.configure_with(std::move(bus.ours));
    driver.activate(now);
  }
  // One 10 ms cycle's read.
  DriverStatus read() {
    now += 10'000'000;
    return driver.read(now, sample);
  }
  void sensor_frame(double level_m) {
    const can::EncodedFrame e = can::encode_level_sensor(level_m, true, seq.next(), 0x110);
    ASSERT_TRUE(bus.send(e.frame));
  }
  void flood(int frames) {
    // Random-looking payloads on the sensor's ID: they fail the CRC.
    for (int i = 0; i < frames; ++i) {
      can::CanFrame f = FakeBus::numbered(0x110, static_cast<std::uint8_t>(i));
      f.data[7] = static_cast<std::uint8_t>(0x5A ^ i);
      if (can::frame_crc(f, can::MessageType::level_sensor) == f.data[7]) f.data[7] ^= 0x01;
      ASSERT_TRUE(bus.send(f)) << "frame " << i;
    }
  }
  FakeBus bus;
  SocketCanDriver driver;
  can::TxSequencer seq{};
  LevelSample sample{};
  std::int64_t now{1'000'000'000};
};

TEST(SocketCanDriver, AFloodIsDrainedAtTheBoundReportedAsBabblingAndTheNewestSampleComesThrough) {
  DriverOnFakeBus d;
  // A healthy sensor for 0.5 s.
  for (int i = 0; i < 50; ++i) {
    d.sensor_frame(0.40);
    ASSERT_EQ(d.read(), DriverStatus::ok);
    ASSERT_FALSE(d.driver.bus_counters().babbling);
  }
  EXPECT_DOUBLE_EQ(d.sample.level_m, 0.40);

  // A babbler queues 900 bad frames, then the sensor one good one.
  d.flood(900);
  d.sensor_frame(0.41);
  // The first read takes 91 frames, stops at the bound and reports babbling
  // (rate: 91 frames in 10 ms against 4 x 100 Hz).
  d.read();
  BusCounters c = d.driver.bus_counters();
  EXPECT_TRUE(c.babbling);
  EXPECT_EQ(c.babble_cause, static_cast<std::uint8_t>(BabbleCause::rate));
  EXPECT_EQ(c.babble_events, 1U);
  EXPECT_EQ(c.rx_bound_hits, 1U);
  EXPECT_EQ(c.e2e_crc, 91U) << "exactly the bound";
  // The rest drains over the next reads, 91 at a time: 901 frames in 10.
  int reads = 1;
  while (d.sample.level_m != 0.41 && reads < 20) {
    d.read();
    ++reads;
  }
  EXPECT_EQ(reads, 10) << "ceil(901 / 91) reads until the sensor's frame behind the flood";
  c = d.driver.bus_counters();
  EXPECT_EQ(c.e2e_crc, 900U);
  EXPECT_EQ(c.rx_bound_hits, 9U) << "9 reads stopped at the bound, the 10th emptied the queue";
  EXPECT_TRUE(c.babbling);

  // The flood is over: the sensor alone for 500 ms (50 reads) ends the episode.
  int quiet = 0;
  while (d.driver.bus_counters().babbling && quiet < 100) {
    d.sensor_frame(0.41);
    d.read();
    ++quiet;
  }
  EXPECT_EQ(quiet, 50);
  EXPECT_EQ(d.driver.bus_counters().babble_events, 1U);
  EXPECT_NEAR(d.driver.bus_counters().sensor_frames_hz, 100.0, 1.0);
}

TEST(SocketCanDriver, AFloodThatFillsEveryReadTripsTheBoundTestWithoutTheSensorsId) {
  // Frames on PumpStatus's ID (0x211) only: the sensor's rate is normal, but
  // every read stops at the bound: babbling (bound) on the third.
  DriverOnFakeBus d;
  for (int cycle = 0; cycle < 3; ++cycle) {
    for (int i = 0; i < 200; ++i) ASSERT_TRUE(d.bus.send(FakeBus::numbered(0x211, static_cast<std::uint8_t>(i))));
    d.sensor_frame(0.40);
    d.read();
    EXPECT_EQ(d.driver.bus_counters().babbling, cycle == 2) << "cycle " << cycle;
  }
  EXPECT_EQ(d.driver.bus_counters().babble_cause, static_cast<std::uint8_t>(BabbleCause::bound));
  EXPECT_EQ(d.driver.bus_counters().rx_bound_hits, 3U);
}

TEST(SocketCanDriver, WhatQueuedBeforeActivateIsDroppedNotTakenForAFlood) {
  // tankd configures the driver, then sets up its sockets and the loop: the
  // sensor's frames of that time wait in the socket. They are stale.
  FakeBus bus;
  SocketCanDriver driver(DriverOnFakeBus::params());
  driver.configure_with(std::move(bus.ours));
  can::TxSequencer seq{};
  for (int i = 0; i < 300; ++i) {  // 3 s at 100 Hz: more than 3 reads at the bound of 91
    ASSERT_TRUE(bus.send(can::encode_level_sensor(0.30, true, seq.next(), 0x110).frame));
  }
  std::int64_t now = 5'000'000'000;
  driver.activate(now);
  EXPECT_EQ(driver.stale_frames_dropped(), 300U);
  LevelSample s{};
  EXPECT_EQ(driver.read(now + 10'000'000, s), DriverStatus::no_new_sample) << "no stale sample";
  for (int i = 0; i < 100; ++i) {
    now += 10'000'000;
    ASSERT_TRUE(bus.send(can::encode_level_sensor(0.31, true, seq.next(), 0x110).frame));
    ASSERT_EQ(driver.read(now, s), DriverStatus::ok);
    ASSERT_FALSE(driver.bus_counters().babbling) << "read " << i;
  }
  EXPECT_DOUBLE_EQ(s.level_m, 0.31);
  EXPECT_EQ(driver.bus_counters().rx_bound_hits, 0U);
}

TEST(SocketCanDriver, ReadsUnderAFloodAllocateNothing) {
  ASSERT_TRUE(test::allocation_hooks_installed());
  DriverOnFakeBus d;
  d.flood(2000);
  std::uint64_t allocations = 0;
  {
    test::AllocationScope counting;
    for (int i = 0; i < 40; ++i) {
      d.read();
      (void)d.driver.bus_counters();
      const PumpCommand cmd = pumping();
      (void)d.driver.write(d.now, cmd);
    }
    allocations = counting.allocations();
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_EQ(d.driver.bus_counters().e2e_crc, 2000U) << "the flood was drained, 91 per read";
  EXPECT_TRUE(d.driver.bus_counters().babbling);
}

TEST(SocketCanDriver, LimitsAreTheBoundAndNoBufferOnAnAdoptedSocket) {
  DriverOnFakeBus d;
  EXPECT_EQ(d.driver.bus_limits().max_rx_per_cycle, 91U);
  EXPECT_EQ(d.driver.bus_limits().rcvbuf_bytes, 0U) << "set by configure() on a real socket only";
}

// --- PumpStatus ------------------------------------------------------------

// --- Another commander on tankd's command ID ------------------------------------

TEST(SocketCanDriver, AValidPumpCommandFromAnotherSenderIsAForeignCommanderAndItsOwnAreNot) {
  DriverOnFakeBus d;
  const PumpCommand cmd = pumping();
  // GIVEN tankd commanding the pump with a healthy sensor: its own commands
  // (sent, never received back) are no foreign commander.
  for (int i = 0; i < 20; ++i) {
    d.sensor_frame(0.40);
    ASSERT_EQ(d.read(), DriverStatus::ok);
    ASSERT_EQ(d.driver.write(d.now, cmd), DriverStatus::ok);
  }
  EXPECT_FALSE(d.driver.bus_counters().foreign_commander);
  EXPECT_EQ(d.driver.bus_counters().foreign_commands, 0U);

  // A corrupted command and a LevelSensor payload masquerading on the command
  // ID are insertions, not a commander: no pump would take them.
  can::CanFrame corrupt = can::encode_pump_command(1e-4, true, can::PumpMode::nominal, false, 3).frame;
  corrupt.data[7] ^= 0x5A;
  ASSERT_TRUE(d.bus.send(corrupt));
  ASSERT_TRUE(d.bus.send(can::encode_level_sensor(0.15, true, 4, 0x210).frame));
  d.sensor_frame(0.40);
  d.read();
  BusCounters c = d.driver.bus_counters();
  EXPECT_FALSE(c.foreign_commander);
  EXPECT_EQ(c.foreign_commands, 0U);
  EXPECT_EQ(c.e2e_insertion, 2U);

  // WHEN another node sends a valid PumpCommand on tankd's ID
  ASSERT_TRUE(d.bus.send(can::encode_pump_command(9.0 / 60000.0, true, can::PumpMode::nominal, false, 5).frame));
  d.sensor_frame(0.40);
  ASSERT_EQ(d.read(), DriverStatus::ok) << "the sample still comes through";
  c = d.driver.bus_counters();
  // THEN the driver reports a foreign commander
  EXPECT_TRUE(c.foreign_commander);
  EXPECT_EQ(c.foreign_commands, 1U);
  EXPECT_EQ(c.e2e_insertion, 2U) << "counted once, as a commander";
  // for the sensor timeout after its last frame (the safety layer latches it)
  for (int i = 0; i < 9; ++i) {
    d.sensor_frame(0.40);
    d.read();
    EXPECT_TRUE(d.driver.bus_counters().foreign_commander) << i;
  }
  for (int i = 0; i < 2; ++i) {
    d.sensor_frame(0.40);
    d.read();
  }
  EXPECT_FALSE(d.driver.bus_counters().foreign_commander);
  EXPECT_EQ(d.driver.bus_counters().foreign_commands, 1U);
}

// --- The last gasp --------------------------------------------------------

TEST(SocketCanDriver, TheEmergencyStopSendsFlowZeroOnceAsTheNextCommandAndNothingFollowsIt) {
  DriverOnFakeBus d;
  const PumpCommand cmd = pumping();
  std::uint8_t last_counter = 0;
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(d.driver.write(d.now, cmd), DriverStatus::ok);
    const auto f = d.bus.receive();
    ASSERT_TRUE(f);
    const auto c = can::decode_pump_command(*f);
    ASSERT_EQ(c.status, can::RxStatus::accepted);
    EXPECT_TRUE(c.data.enable);
    last_counter = c.counter;
  }
  d.driver.emergency_stop();
  const auto f = d.bus.receive();
  ASSERT_TRUE(f) << "the last gasp was sent";
  const auto stop = can::decode_pump_command(*f);
  ASSERT_EQ(stop.status, can::RxStatus::accepted);
  EXPECT_EQ(stop.data.flow_ul_s, 0U);
  EXPECT_FALSE(stop.data.enable);
  EXPECT_TRUE(stop.data.safe_state);
  EXPECT_EQ(stop.counter, (last_counter + 1) & 0x0F) << "the next counter: a pump takes it, not a repetition";
  // Nothing after it: neither the loop's next command nor a second gasp.
  EXPECT_EQ(d.driver.write(d.now, cmd), DriverStatus::unavailable);
  d.driver.emergency_stop();
  EXPECT_FALSE(d.bus.receive());
}

TEST(SocketCanDriver, AfterDeactivateTheEmergencyStopHasNoSocketAndSendsNothing) {
  DriverOnFakeBus d;
  d.driver.deactivate(d.now);
  const auto off = d.bus.receive();
  ASSERT_TRUE(off) << "deactivate's own flow 0";
  EXPECT_EQ(can::decode_pump_command(*off).data.flow_ul_s, 0U);
  d.driver.emergency_stop();  // the socket is closed: nothing, and no crash
  EXPECT_FALSE(d.bus.receive());
}

// --- A stall of tankd ------------------------------------------------------------

TEST(SocketCanDriver, AfterAStallTheQueuedFramesAreKnownAsOldAndTheirBacklogIsNoFlood) {
  // tankd (10 ms cycle, 100 ms sensor timeout, a drain bound of 20) stops
  // while the sensor goes on at 200 Hz: 100 frames queue over 0.5 s or more.
  SocketCanParams p = DriverOnFakeBus::params();
  p.max_rx_per_cycle = 20;
  DriverOnFakeBus d(p, /*stamped=*/true);
  FakeBus& bus = d.bus;
  SocketCanDriver& driver = d.driver;
  can::TxSequencer& seq = d.seq;
  LevelSample& s = d.sample;
  std::int64_t now = d.now;
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(bus.send(can::encode_level_sensor(0.40, true, seq.next(), 0x110).frame));
    now += 10 * kMsec;
    ASSERT_EQ(driver.read(now, s), DriverStatus::ok);
  }
  const std::int64_t stall_start = now;
  for (int i = 0; i < 100; ++i) {
    ASSERT_TRUE(bus.send(can::encode_level_sensor(0.41, true, seq.next(), 0x110).frame));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // at least 5 ms apart: at most 200 Hz
  }
  // Resumed after the stall: five drains at the bound of 20 take the backlog.
  now = stall_start + 500 * kMsec + 10 * kMsec;
  ASSERT_EQ(driver.read(now, s), DriverStatus::ok);
  // The newest frame of the first drain (the 20th queued) waited 400 ms or
  // more: its sample carries its reception time, older than the sensor
  // timeout (the safety layer holds flow 0 on it, the law does not take it
  // as a fresh measurement).
  EXPECT_LE(s.stamp_ns, now - 400 * kMsec);
  EXPECT_GT(now - s.stamp_ns, p.sensor_timeout_ns);
  std::int64_t previous_stamp = s.stamp_ns;
  for (int i = 1; i < 5; ++i) {
    now += 10 * kMsec;
    ASSERT_EQ(driver.read(now, s), DriverStatus::ok);
    EXPECT_GT(s.stamp_ns, previous_stamp) << "drain " << i << ": newer frames, in order";
    previous_stamp = s.stamp_ns;
  }
  const BusCounters c = driver.bus_counters();
  EXPECT_EQ(c.rx_bound_hits, 5U) << "every drain of the backlog stopped at the bound";
  EXPECT_FALSE(c.babbling) << "a backlog at the bus's own rate is not a flood";
  EXPECT_EQ(c.babble_events, 0U);
  EXPECT_GE(c.e2e_timeouts, 1U) << "what it delivered was older than the timeout (unacceptable delay)";
  EXPECT_EQ(c.e2e_lost_frames, 0U) << "but no frame was lost on the bus";
  // Fresh frames come through as fresh.
  ASSERT_TRUE(bus.send(can::encode_level_sensor(0.42, true, seq.next(), 0x110).frame));
  now += 10 * kMsec;
  ASSERT_EQ(driver.read(now, s), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(s.level_m, 0.42);
  EXPECT_GE(s.stamp_ns, previous_stamp);
}

TEST(SocketCanDriver, AFloodIsStillAFloodWithReceiveTimes) {
  // 300 frames in a burst on PumpStatus's ID, three cycles: the kernel
  // received them far faster than the bus's own traffic (a burst of
  // sends takes microseconds each).
  DriverOnFakeBus d(DriverOnFakeBus::params(), /*stamped=*/true);
  for (int cycle = 0; cycle < 3; ++cycle) {
    for (int i = 0; i < 200; ++i) ASSERT_TRUE(d.bus.send(FakeBus::numbered(0x211, static_cast<std::uint8_t>(i))));
    (void)d.read();
  }
  EXPECT_TRUE(d.driver.bus_counters().babbling);
  EXPECT_EQ(d.driver.bus_counters().babble_cause, static_cast<std::uint8_t>(BabbleCause::bound));
}

// A driver with pump_status `mode` on a fake bus, active at `now`.
struct StatusOnFakeBus {
  explicit StatusOnFakeBus(control::PumpStatusMode mode) : driver(with_mode(mode)) {
    driver.configure_with(std::move(bus.ours));
    driver.activate(now);
  }
  static SocketCanParams with_mode(control::PumpStatusMode mode) {
    SocketCanParams p = DriverOnFakeBus::params();
    p.pump_status = mode;
    return p;
  }
  void status_frame(double flow_m3_s, std::uint8_t bits) {
    ASSERT_TRUE(bus.send(can::encode_pump_status(flow_m3_s, bits, seq.next(), 0x211).frame));
  }
  void cycle() {
    now += 10'000'000;
    (void)driver.read(now, level);
  }
  FakeBus bus;
  SocketCanDriver driver;
  can::TxSequencer seq{};
  LevelSample level{};
  std::int64_t now{1'000'000'000};
};

TEST(SocketCanDriver, KeepsTheNewestValidPumpStatusWithItsReceiveStampUntilTaken) {
  StatusOnFakeBus d(control::PumpStatusMode::required);
  EXPECT_EQ(d.driver.pump_status_mode(), control::PumpStatusMode::required);
  PumpStatusSample s{};
  EXPECT_EQ(d.driver.read_pump_status(d.now, s), DriverStatus::no_new_sample);

  d.status_frame(1.0e-4, 0);
  d.status_frame(1.2e-4, 0x01);
  d.cycle();
  ASSERT_EQ(d.driver.read_pump_status(d.now, s), DriverStatus::ok);
  EXPECT_DOUBLE_EQ(s.delivered_flow_m3_s, 1.2e-4) << "the newest of the cycle";
  EXPECT_EQ(s.fault_bits, 0x01);
  EXPECT_TRUE(s.reports_command_timeout);
  EXPECT_EQ(s.command_timeout_ms, 0U) << "the frames carried none";
  EXPECT_EQ(s.stamp_ns, d.now);
  EXPECT_EQ(s.sequence, 2U);
  const PumpStatusSample before = s;
  EXPECT_EQ(d.driver.read_pump_status(d.now, s), DriverStatus::no_new_sample) << "taken once";
  EXPECT_EQ(s.sequence, before.sequence) << "unchanged";

  // A corrupted frame is counted and never used.
  can::CanFrame bad = can::encode_pump_status(3.0e-4, 0, d.seq.next(), 0x211).frame;
  bad.data[7] ^= 0xFF;
  ASSERT_TRUE(d.bus.send(bad));
  d.cycle();
  EXPECT_EQ(d.driver.read_pump_status(d.now, s), DriverStatus::no_new_sample);
  EXPECT_EQ(d.driver.status_counters().crc, 1U);
  EXPECT_EQ(d.driver.bus_counters().e2e_crc, 0U) << "the level's E2E counters are the level's";
}

TEST(SocketCanDriver, IgnoresPumpStatusWhenAbsent) {
  StatusOnFakeBus d(control::PumpStatusMode::absent);
  EXPECT_EQ(d.driver.pump_status_mode(), control::PumpStatusMode::absent);
  d.status_frame(1.0e-4, 0);
  d.cycle();
  PumpStatusSample s{};
  EXPECT_EQ(d.driver.read_pump_status(d.now, s), DriverStatus::no_new_sample);
  EXPECT_EQ(d.driver.status_counters().accepted, 0U) << "not even checked";
}

TEST(SocketCanDriver, PumpStatusIsUnavailableWhenNotActiveAndReadsAllocateNothing) {
  ASSERT_TRUE(test::allocation_hooks_installed());
  StatusOnFakeBus d(control::PumpStatusMode::optional);
  std::uint64_t allocations = 0;
  PumpStatusSample s{};
  {
    test::AllocationScope counting;
    for (int i = 0; i < 20; ++i) {
      d.status_frame(1.0e-4, 0);
      d.cycle();
      (void)d.driver.read_pump_status(d.now, s);
    }
    allocations = counting.allocations();
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_EQ(s.sequence, 20U);
  d.driver.deactivate(d.now);
  EXPECT_EQ(d.driver.read_pump_status(d.now, s), DriverStatus::unavailable);
}

}  // namespace
}  // namespace tank::drivers
