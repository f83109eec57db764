#include "tank/daemon/spsc_ring.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <thread>

namespace tank::daemon {
namespace {

TEST(SpscRing, RefusesPushWhenFullAndKeepsOrder) {
  SpscRing<int> ring(4);
  ASSERT_EQ(ring.capacity(), 4U);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.push(i));
  EXPECT_FALSE(ring.push(99)) << "a full ring refuses, it never overwrites";
  int v = -1;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(ring.pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(ring.pop(v));
}

TEST(SpscRing, RoundsCapacityUpToAPowerOfTwo) {
  SpscRing<int> ring(1000);
  EXPECT_EQ(ring.capacity(), 1024U);
  EXPECT_THROW(SpscRing<int>(1), std::invalid_argument);
}

TEST(SpscRing, TransfersEveryValueInOrderBetweenTwoThreads) {
  SpscRing<std::uint64_t> ring(64);
  constexpr std::uint64_t kCount = 2'000'000;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kCount;) {
      if (ring.push(i)) ++i;
    }
  });
  std::uint64_t expected = 0;
  std::uint64_t v = 0;
  while (expected < kCount) {
    if (ring.pop(v)) {
      ASSERT_EQ(v, expected);
      ++expected;
    }
  }
  producer.join();
  EXPECT_FALSE(ring.pop(v));
}

}  // namespace
}  // namespace tank::daemon
