// median and the nearest-rank percentile against values worked out by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "platform/statistics.hpp"

namespace {

using ishot::platform::median;
using ishot::platform::percentile;

TEST(Statistics, MedianOfOddAndEvenCounts) {
  EXPECT_EQ(median(std::vector<double>{5, 1, 3}), 3.0);
  EXPECT_EQ(median(std::vector<double>{4, 1, 3, 2}), 2.5);  // the mean of the two middle ones
  EXPECT_EQ(median(std::vector<double>{7}), 7.0);
  EXPECT_TRUE(std::isnan(median(std::vector<double>{})));
}

TEST(Statistics, PercentileIsTheNearestRank) {
  const std::vector<double> v{10, 9, 8, 7, 6, 5, 4, 3, 2, 1};
  EXPECT_EQ(percentile(v, 0.9), 9.0);    // 9 of the 10 values are <= 9
  EXPECT_EQ(percentile(v, 0.91), 10.0);  // more than 9 of them: the next rank
  EXPECT_EQ(percentile(v, 1.0), 10.0);
  EXPECT_EQ(percentile(v, 0.5), 5.0);
  EXPECT_EQ(percentile(v, 0.01), 1.0);
  EXPECT_EQ(percentile(v, 0.0), 1.0);  // p <= 0: the minimum
  EXPECT_EQ(percentile(v, NAN), 1.0);
  EXPECT_EQ(percentile(v, 2.0), 10.0);  // p > 1: the maximum
  EXPECT_TRUE(std::isnan(percentile(std::vector<double>{}, 0.5)));
}

}  // namespace
