#include "tank/control/delay_line.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

namespace tank::control {
namespace {

using Line = DelayLine<1>;

TEST(DelayLine, FirstSampleFillsTheWholeHistoryAsTheInitialFunction) {
  std::vector<Vec<1>> storage(Line::required_capacity(0.005, 0.001));
  Line line(storage, 0.005, 0.001);
  EXPECT_DOUBLE_EQ(line.push(Vec<1>{0.3})(0), 0.3);
  // Until d has elapsed, x(t - d) is phi = the first sample.
  for (int k = 1; k <= 5; ++k) EXPECT_DOUBLE_EQ(line.push(Vec<1>{0.3 + k})(0), 0.3) << k;
  EXPECT_DOUBLE_EQ(line.push(Vec<1>{9.0})(0), 1.3) << "d = 5 steps after the sample 1.3 was taken";
}

TEST(DelayLine, ReturnsTheSampleFromExactlyDStepsAgoAcrossManyWraps) {
  constexpr int kDelaySteps = 7;
  std::vector<Vec<1>> storage(Line::required_capacity(kDelaySteps * 0.01, 0.01));
  Line line(storage, kDelaySteps * 0.01, 0.01);
  ASSERT_EQ(line.whole_steps(), 7U);
  ASSERT_EQ(line.fraction(), 0.0);
  for (int k = 0; k < 1000; ++k) {  // storage has 9 slots: ~110 wraps
    const double got = line.push(Vec<1>{static_cast<double>(k)})(0);
    const double want = k >= kDelaySteps ? k - kDelaySteps : 0.0;
    ASSERT_DOUBLE_EQ(got, want) << "at step " << k;
  }
}

TEST(DelayLine, ZeroDelayReturnsTheCurrentSample) {
  std::vector<Vec<1>> storage(Line::required_capacity(0.0, 0.001));
  Line line(storage, 0.0, 0.001);
  for (int k = 0; k < 10; ++k) EXPECT_DOUBLE_EQ(line.push(Vec<1>{k * 1.5})(0), k * 1.5);
}

TEST(DelayLine, InterpolatesADelayThatIsNotAWholeNumberOfSteps) {
  // d = 2.5 steps: x(t - d) is halfway between the samples 2 and 3 steps ago.
  std::vector<Vec<1>> storage(Line::required_capacity(0.025, 0.01));
  Line line(storage, 0.025, 0.01);
  EXPECT_EQ(line.whole_steps(), 2U);
  EXPECT_NEAR(line.fraction(), 0.5, 1e-12);
  for (int k = 0; k < 50; ++k) {
    const double got = line.push(Vec<1>{10.0 * k})(0);
    if (k >= 3) {
      ASSERT_NEAR(got, 10.0 * (k - 2.5), 1e-9) << k;
    }
  }
}

TEST(DelayLine, ResetMakesTheNextSampleTheInitialFunctionAgain) {
  std::vector<Vec<1>> storage(Line::required_capacity(0.003, 0.001));
  Line line(storage, 0.003, 0.001);
  for (int k = 0; k < 10; ++k) line.push(Vec<1>{static_cast<double>(k)});
  line.reset();
  EXPECT_FALSE(line.primed());
  EXPECT_DOUBLE_EQ(line.push(Vec<1>{42.0})(0), 42.0);
  EXPECT_DOUBLE_EQ(line.push(Vec<1>{43.0})(0), 42.0);
}

TEST(DelayLine, WorksForVectorStates) {
  std::vector<Vec<2>> storage(DelayLine<2>::required_capacity(0.002, 0.001));
  DelayLine<2> line(storage, 0.002, 0.001);
  line.push(Vec<2>{1.0, -1.0});
  line.push(Vec<2>{2.0, -2.0});
  const Vec<2> xd = line.push(Vec<2>{3.0, -3.0});
  EXPECT_DOUBLE_EQ(xd(0), 1.0);
  EXPECT_DOUBLE_EQ(xd(1), -1.0);
}

TEST(DelayLine, RejectsTooLittleStorageAndInvalidTimesWithTheValue) {
  std::vector<Vec<1>> storage(3);
  try {
    Line line(storage, 0.01, 0.001);
    FAIL() << "accepted 3 slots for 10 steps";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "delay line: storage has 3 slots, needs 12");
  }
  EXPECT_THROW(Line::required_capacity(-1.0, 0.001), std::invalid_argument);
  EXPECT_THROW(Line::required_capacity(1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(Line::required_capacity(1.0, std::nan("")), std::invalid_argument);
}

}  // namespace
}  // namespace tank::control
