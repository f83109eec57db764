// WindowedCount: the overrun warning's rate limit, in simulated time.
#include <gtest/gtest.h>

#include <cstdint>

#include "tank/daemon/rate_limit.hpp"

namespace {

using tank::daemon::WindowedCount;
constexpr std::int64_t kS = 1'000'000'000;

TEST(WindowedCount, FirstCountIsReportedAtOnce) {
  WindowedCount w(5 * kS);
  const auto r = w.add(1, 100 * kS);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->count, 1U);
  EXPECT_TRUE(r->first);
  EXPECT_EQ(w.held(), 0U);
}

// The case the issue found with SIGSTOP/SIGCONT: a 1-cycle overrun, then 2 s
// later a 3 s stall (299 cycles). Before, the 299 were held until a further
// overrun came after the window, so they never reached the log.
TEST(WindowedCount, StallInsideTheWindowIsFlushedByPoll) {
  WindowedCount w(5 * kS);
  const std::int64_t t0 = 100 * kS;
  ASSERT_TRUE(w.add(1, t0).has_value());
  EXPECT_FALSE(w.add(299, t0 + 2 * kS).has_value()) << "inside the window: held";
  EXPECT_EQ(w.held(), 299U);
  // The I/O thread polls every 5 ms: nothing before the window ends...
  for (std::int64_t t = t0 + 2 * kS; t < t0 + 5 * kS; t += 5'000'000) {
    ASSERT_FALSE(w.poll(t).has_value()) << "at " << (t - t0) << " ns";
  }
  // ...then the 299 are reported, once.
  const auto r = w.poll(t0 + 5 * kS);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->count, 299U);
  EXPECT_FALSE(r->first);
  EXPECT_EQ(r->since_ns, 5 * kS);
  EXPECT_FALSE(w.poll(t0 + 6 * kS).has_value());
  EXPECT_EQ(w.held(), 0U);
}

TEST(WindowedCount, AtMostOneReportPerWindow) {
  WindowedCount w(5 * kS);
  int reports = 0;
  std::uint64_t reported = 0;
  // An overrun every 100 ms for 20 s, polled every 5 ms.
  for (std::int64_t t = 0; t <= 20 * kS; t += 5'000'000) {
    std::optional<WindowedCount::Report> r;
    if (t % (100'000'000) == 0) r = w.add(1, t + 1);
    if (!r) r = w.poll(t + 1);
    if (r) {
      ++reports;
      reported += r->count;
    }
  }
  EXPECT_EQ(reports, 5);  // at 0, 5, 10, 15, 20 s
  EXPECT_EQ(reported + w.held(), 201U) << "nothing is lost";
}

TEST(WindowedCount, FlushReportsWhatIsHeldAtTheStop) {
  WindowedCount w(5 * kS);
  ASSERT_TRUE(w.add(1, 0).has_value());
  EXPECT_FALSE(w.add(7, kS).has_value());
  const auto r = w.flush(2 * kS);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->count, 7U);
  EXPECT_FALSE(w.flush(3 * kS).has_value());
}

}  // namespace
