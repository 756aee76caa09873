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

}  // namespace
}  // namespace sa_rl
