// WindowedCount: the overrun warning's rate limit, and SourceLogLimiter: the
// command log's budget per source, in simulated time.
#include <gtest/gtest.h>

#include <cstdint>
#include <optional>
#include <vector>

#include "tank/daemon/rate_limit.hpp"

namespace {

using tank::daemon::SourceLogLimiter;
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

// The case SIGSTOP/SIGCONT on a running tankd shows: a 1-cycle overrun, then
// 2 s later a 3 s stall (299 cycles). Unless poll() flushes them when the
// window ends, the 299 wait for a further overrun and may never reach the log.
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

TEST(SourceLogLimiter, AFloodFromOneSourceIsCutAtTheBurstAndTheOthersStillLog) {
  SourceLogLimiter l(3, 10 * kS, 8);
  std::optional<SourceLogLimiter::Suppressed> ended;
  int logged = 0;
  for (int i = 0; i < 100; ++i) logged += l.admit(1000, i * 1'000'000, ended) ? 1 : 0;
  EXPECT_EQ(logged, 3);
  EXPECT_FALSE(ended.has_value());
  // Another source has its own budget.
  EXPECT_TRUE(l.admit(0, 200'000'000, ended));
  // Nothing is reported before the window is over...
  std::vector<SourceLogLimiter::Suppressed> reports;
  l.poll(9 * kS, [&](const SourceLogLimiter::Suppressed& s) { reports.push_back(s); });
  EXPECT_TRUE(reports.empty());
  // ...then once, with the count.
  l.poll(10 * kS, [&](const SourceLogLimiter::Suppressed& s) { reports.push_back(s); });
  ASSERT_EQ(reports.size(), 1U);
  EXPECT_EQ(reports[0].key, 1000U);
  EXPECT_EQ(reports[0].count, 97U);
  EXPECT_EQ(reports[0].window_ns, 10 * kS);
  l.poll(30 * kS, [&](const SourceLogLimiter::Suppressed& s) { reports.push_back(s); });
  EXPECT_EQ(reports.size(), 1U);
  // A fresh window: a fresh budget.
  EXPECT_TRUE(l.admit(1000, 31 * kS, ended));
}

TEST(SourceLogLimiter, TheNextEntryAfterTheWindowBringsTheSummaryWhenNoPollCame) {
  SourceLogLimiter l(1, 10 * kS, 8);
  std::optional<SourceLogLimiter::Suppressed> ended;
  EXPECT_TRUE(l.admit(7, 0, ended));
  EXPECT_FALSE(l.admit(7, kS, ended));
  EXPECT_FALSE(l.admit(7, 2 * kS, ended));
  EXPECT_TRUE(l.admit(7, 12 * kS, ended));
  ASSERT_TRUE(ended.has_value());
  EXPECT_EQ(ended->count, 2U);
}

TEST(SourceLogLimiter, ManySourcesShareOneEntryBeyondTheTableSoItStaysBounded) {
  SourceLogLimiter l(2, 10 * kS, 4);
  std::optional<SourceLogLimiter::Suppressed> ended;
  int logged = 0;
  // 1000 sources (a uid each) at once: the first three get their own budget,
  // all the others share one.
  for (std::uint64_t uid = 0; uid < 1000; ++uid) logged += l.admit(uid, 0, ended) ? 1 : 0;
  EXPECT_LE(l.sources(), 4U);
  EXPECT_EQ(logged, 3 + 2);
  std::vector<SourceLogLimiter::Suppressed> reports;
  l.flush(kS, [&](const SourceLogLimiter::Suppressed& s) { reports.push_back(s); });
  ASSERT_EQ(reports.size(), 1U);
  EXPECT_EQ(reports[0].key, SourceLogLimiter::kOtherSources);
  EXPECT_EQ(reports[0].count, 1000U - 5U);
}

}  // namespace
