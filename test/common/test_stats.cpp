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

// The ETA's rate: a constant pace is that pace; after a change (an SA-DDPG run's regularizer
// starting) it follows the new pace within a few horizons, not the run's average.
TEST(Stats, RecentRateFollowsAChangeOfPace) {
  RecentRate rate(60);
  EXPECT_TRUE(std::isnan(rate.per_second()));
  EXPECT_TRUE(std::isnan(rate.seconds_for(100)));
  for (int i = 0; i < 100; ++i) rate.add(0.5, 250);  // 500 units/s for 50 s
  EXPECT_NEAR(rate.per_second(), 500, 1e-9);
  EXPECT_NEAR(rate.seconds_for(1000), 2, 1e-9);
  EXPECT_DOUBLE_EQ(rate.seconds_for(0), 0);
  for (int i = 0; i < 600; ++i) rate.add(0.5, 125);  // then 250 units/s for 300 s (5 horizons)
  EXPECT_NEAR(rate.per_second(), 250, 250 * 0.01);
  // The run's average (500 * 50 + 250 * 300) / 350 = 286 would say 2450 s for 700k; the recent
  // rate says ~2800.
  EXPECT_NEAR(rate.seconds_for(700000), 2800, 2800 * 0.01);
  rate.add(std::nan(""), 5);  // a bad sample is ignored
  EXPECT_NEAR(rate.per_second(), 250, 250 * 0.01);
}

}  // namespace
}  // namespace sa_rl
