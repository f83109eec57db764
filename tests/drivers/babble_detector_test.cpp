// The babbling-node detector on a fake clock: what trips it (a rate far above
// the sensor's, or the drain bound K cycles in a row), what does not (a
// healthy sensor with jitter, the backlog after a stall), and how an episode
// ends (a whole quiet window, with hysteresis).
#include "tank/drivers/babble_detector.hpp"

#include <gtest/gtest.h>

#include <cstdint>

namespace tank::drivers {
namespace {

constexpr std::int64_t kCycleNs = 10'000'000;  // loop.period_ms 10

BabbleParams params() {
  BabbleParams p;
  p.sensor_rate_hz = 100.0;
  p.rate_factor = 4.0;
  p.bound_cycles = 3;
  return p;
}

// A detector fed once per 10 ms cycle from t = 0.
struct Feed {
  explicit Feed(const BabbleParams& p = params()) : d(p) { d.reset(0); }
  bool cycle(std::uint64_t frames, bool bound_hit = false) {
    now += kCycleNs;
    return d.update(now, frames, bound_hit);
  }
  BabbleDetector d;
  std::int64_t now{0};
};

TEST(BabbleDetector, TheWindowIsTenSensorPeriodsAndAtLeastOneHundredMs) {
  BabbleParams p = params();
  EXPECT_EQ(BabbleDetector(p).window_ns(), 100'000'000);
  EXPECT_EQ(BabbleDetector(p).end_quiet_ns(), 500'000'000) << "an episode ends after 0.5 s of quiet";
  p.sensor_rate_hz = 10.0;
  EXPECT_EQ(BabbleDetector(p).window_ns(), 1'000'000'000);
  EXPECT_EQ(BabbleDetector(p).end_quiet_ns(), 1'000'000'000) << "or one window, when it is longer";
  p.sensor_rate_hz = 1000.0;
  EXPECT_EQ(BabbleDetector(p).window_ns(), 100'000'000);
  // The limit: factor x rate x elapsed + 2 frames of slack.
  EXPECT_DOUBLE_EQ(BabbleDetector(params()).limit_frames(100'000'000), 42.0);
  EXPECT_DOUBLE_EQ(BabbleDetector(params()).clear_limit_frames(100'000'000), 17.0);
}

TEST(BabbleDetector, AHealthySensorWithJitterNeverTripsIt) {
  Feed f;
  // 60 s at 100 Hz, with the frames bunched as a late cycle bunches them:
  // 0, 2, 1, 1, 3, 0, 0, 1, ... (10 frames per 100 ms on average).
  const std::uint64_t pattern[] = {1, 0, 2, 1, 1, 3, 0, 0, 1, 1};
  for (int i = 0; i < 6000; ++i) ASSERT_FALSE(f.cycle(pattern[i % 10])) << "cycle " << i;
  EXPECT_EQ(f.d.events(), 0U);
  EXPECT_EQ(f.d.cause(), BabbleCause::none);
  EXPECT_NEAR(f.d.window_rate_hz(), 100.0, 0.5);
}

TEST(BabbleDetector, TheBacklogAfterAStallOfTheLoopIsJudgedOverTheStall) {
  Feed f;
  for (int i = 0; i < 50; ++i) f.cycle(1);
  // The loop stalls 1.5 s; the next reads take its 150 frames (91 + 59, the
  // first at the bound): 100 frames/s over the time they came in.
  f.now += 1'500'000'000;
  EXPECT_FALSE(f.d.update(f.now, 91, true));
  EXPECT_FALSE(f.cycle(59));
  for (int i = 0; i < 100; ++i) EXPECT_FALSE(f.cycle(1));
  EXPECT_EQ(f.d.events(), 0U);
}

TEST(BabbleDetector, AFloodOnTheSensorsIdTripsTheRateTestInTheCycleItArrives) {
  Feed f;
  for (int i = 0; i < 25; ++i) f.cycle(1);  // mid-window: 5 frames in 50 ms so far
  // 91 frames in one cycle (a vcan flood at the bound would also hit the
  // bound; here only the count matters): far beyond 4 x 100 Hz.
  EXPECT_TRUE(f.cycle(91));
  EXPECT_EQ(f.d.cause(), BabbleCause::rate);
  EXPECT_EQ(f.d.events(), 1U);
  EXPECT_GT(f.d.window_rate_hz(), 1000.0);
}

TEST(BabbleDetector, JustAboveFourTimesTheRateTripsItAndJustBelowDoesNot) {
  // 4.5 frames per cycle (450 Hz) against the limit of 400 Hz + 2 frames.
  Feed above;
  bool tripped = false;
  for (int i = 0; i < 20 && !tripped; ++i) tripped = above.cycle(i % 2 == 0 ? 5 : 4);
  EXPECT_TRUE(tripped);
  EXPECT_EQ(above.d.cause(), BabbleCause::rate);
  // 3.5 frames per cycle (350 Hz) for 10 s: below the limit.
  Feed below;
  for (int i = 0; i < 1000; ++i) ASSERT_FALSE(below.cycle(i % 2 == 0 ? 4 : 3)) << "cycle " << i;
}

TEST(BabbleDetector, TheDrainBoundKCyclesInARowTripsTheBoundTest) {
  // A flood on another received ID (PumpStatus): the sensor's frames are
  // normal, the drain stops at its bound.
  Feed f;
  EXPECT_FALSE(f.cycle(1, true));
  EXPECT_FALSE(f.cycle(1, true));
  EXPECT_FALSE(f.cycle(1, false));  // the streak breaks
  EXPECT_FALSE(f.cycle(1, true));
  EXPECT_FALSE(f.cycle(1, true));
  EXPECT_TRUE(f.cycle(1, true));  // the third in a row
  EXPECT_EQ(f.d.cause(), BabbleCause::bound);
  EXPECT_EQ(f.d.events(), 1U);
}

TEST(BabbleDetector, AnEpisodeEndsHalfASecondAfterTheLastFloodedCycle) {
  Feed f;
  ASSERT_TRUE(f.cycle(91, true));
  for (int i = 0; i < 200; ++i) ASSERT_TRUE(f.cycle(91, true));  // 2 s of flood at the bound
  ASSERT_TRUE(f.cycle(40));  // the backlog's tail: above the clearing limit, restarts the span
  // Now the sensor alone: 50 cycles (500 ms) of quiet end the episode, not fewer.
  for (int i = 0; i < 49; ++i) EXPECT_TRUE(f.cycle(1)) << "cycle " << i;
  EXPECT_FALSE(f.cycle(1));
  EXPECT_EQ(f.d.events(), 1U) << "one episode";
  for (int i = 0; i < 100; ++i) EXPECT_FALSE(f.cycle(1));
}

TEST(BabbleDetector, ABabblerThatPausesForLessThanHalfASecondKeepsTheEpisode) {
  Feed f;
  ASSERT_TRUE(f.cycle(91, true));
  for (int burst = 0; burst < 10; ++burst) {
    for (int i = 0; i < 20; ++i) ASSERT_TRUE(f.cycle(91, true));
    for (int i = 0; i < 40; ++i) ASSERT_TRUE(f.cycle(1)) << "a pause of 400 ms, burst " << burst;
  }
  EXPECT_EQ(f.d.events(), 1U);
}

TEST(BabbleDetector, ABabblerThatSlowsDownKeepsTheEpisodeUntilTheRateIsBackNearTheSensors) {
  Feed f;
  ASSERT_TRUE(f.cycle(91));
  // 300 Hz on the ID (the sensor and a babbler at 200 Hz): below the trip
  // limit, above the clearing limit (1.5 x 100 Hz + 2): still babbling.
  for (int i = 0; i < 500; ++i) ASSERT_TRUE(f.cycle(3)) << "cycle " << i;
  // Back to the sensor alone: over after the quiet span (0.5 s, plus what
  // was left of the span in progress).
  bool cleared = false;
  int cycles = 0;
  while (!cleared && cycles < 100) {
    cleared = !f.cycle(1);
    ++cycles;
  }
  EXPECT_TRUE(cleared);
  EXPECT_GE(cycles, 50);
  EXPECT_LE(cycles, 52);
  EXPECT_EQ(f.d.events(), 1U);
}

TEST(BabbleDetector, ANewFloodIsANewEpisodeAndResetKeepsTheCount) {
  Feed f;
  ASSERT_TRUE(f.cycle(91));
  for (int i = 0; i < 60; ++i) f.cycle(1);
  ASSERT_FALSE(f.d.babbling());
  ASSERT_TRUE(f.cycle(91, true));
  EXPECT_EQ(f.d.events(), 2U);
  f.d.reset(f.now);
  EXPECT_FALSE(f.d.babbling());
  EXPECT_EQ(f.d.events(), 2U);
  EXPECT_FALSE(f.cycle(1));
}

TEST(BabbleDetector, CauseNamesAreStable) {
  EXPECT_STREQ(to_string(BabbleCause::none), "none");
  EXPECT_STREQ(to_string(BabbleCause::rate), "rate");
  EXPECT_STREQ(to_string(BabbleCause::bound), "bound");
}

TEST(BabbleDetector, ADrainAtTheBoundOfFramesReceivedAtTheBussOwnRateIsABacklog) {
  const BabbleDetector d(params());
  // The bus's own traffic (LevelSensor + PumpStatus at 100 Hz): 91 frames
  // span 455 ms. A flood past the bound: 91 frames in 10 ms or less.
  EXPECT_TRUE(d.is_backlog(91, 455'000'000));
  EXPECT_TRUE(d.is_backlog(91, 112'000'000)) << "up to 2 x 4 x 100 Hz, plus the slack";
  EXPECT_FALSE(d.is_backlog(91, 100'000'000));
  EXPECT_FALSE(d.is_backlog(91, kCycleNs));
  EXPECT_FALSE(d.is_backlog(91, 0)) << "no receive times: every drain at the bound counts";
}

TEST(BabbleDetector, ABacklogBreaksTheBoundStreak) {
  // A 4 s stall of the loop; then its backlog (400 sensor frames, 800 in
  // all) drains 91 frames, 45 of them the sensor's, per cycle.
  Feed f;
  f.now += 4'000'000'000;
  for (int i = 0; i < 9; ++i) {
    f.now += kCycleNs;
    EXPECT_FALSE(f.d.update(f.now, 45, true, /*backlog=*/true)) << "cycle " << i;
  }
  EXPECT_EQ(f.d.events(), 0U);
  f.cycle(45, true);
  f.cycle(45, true);
  EXPECT_TRUE(f.cycle(45, true)) << "three drains at the bound that are no backlog";
  EXPECT_EQ(f.d.cause(), BabbleCause::bound);
}

TEST(BabbleDetector, FramesDeliveredLateInABurstAreJudgedOverWhenTheyArrived) {
  // The kernel's receive softirq starved for a second: 100 frames the sensor
  // sent at 100 Hz reach the socket at once, right after a window began.
  Feed late;
  for (int i = 0; i < 20; ++i) late.cycle(1);
  late.now += kCycleNs;
  EXPECT_FALSE(late.d.update(late.now, 100, false, false, late.now - 1'000'000'000))
      << "100 frames received over 1 s: the sensor's own rate";
  // The same 100 frames received within this cycle are a flood.
  Feed flood;
  for (int i = 0; i < 20; ++i) flood.cycle(1);
  flood.now += kCycleNs;
  EXPECT_TRUE(flood.d.update(flood.now, 100, false, false, flood.now - kCycleNs / 2));
  EXPECT_EQ(flood.d.cause(), BabbleCause::rate);
}

}  // namespace
}  // namespace tank::drivers
