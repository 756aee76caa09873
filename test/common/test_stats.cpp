#include <gtest/gtest.h>

#include <cmath>

#include "sa_rl/common/stats.h"

namespace sa_rl {
namespace {

TEST(Stats, Median) {
  EXPECT_DOUBLE_EQ(median({3, 1, 2}), 2);
  EXPECT_DOUBLE_EQ(median({4, 1, 3, 2}), 2.5);
  EXPECT_DOUBLE_EQ(median({5}), 5);
  EXPECT_DOUBLE_EQ(median({-1, 7, 7, 0}), 3.5);
  EXPECT_TRUE(std::isnan(median({})));
}

// A run resumed at 1.27M of 2M steps that has done 10k steps in 40 s: 730k steps left at
// 250 steps/s (the rate of the cumulative count over this process's time would say 23 s).
TEST(Stats, SecondsLeftAtThisProcessRate) {
  EXPECT_DOUBLE_EQ(seconds_left(40, 10000, 730000), 2920);
  EXPECT_DOUBLE_EQ(seconds_left(40, 10000, -5), 0);
  EXPECT_TRUE(std::isnan(seconds_left(3, 0, 100)));
}

}  // namespace
}  // namespace sa_rl
