#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sa_rl/common/rng.h"

namespace sa_rl {
namespace {

TEST(Rng, SameSeedSameSequence) {
  Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 1000; ++i) {
    const uint64_t x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    differs = differs || x != c.next_u64();
  }
  EXPECT_TRUE(differs);
}

TEST(Rng, UniformAndNormalMoments) {
  Rng rng(1);
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    su += u;
    const double z = rng.normal();
    sn += z;
    sn2 += z * z;
  }
  EXPECT_NEAR(su / n, 0.5, 0.005);
  EXPECT_NEAR(sn / n, 0.0, 0.01);
  EXPECT_NEAR(sn2 / n, 1.0, 0.02);  // ~6 standard errors
}

TEST(Rng, UniformIntCoversTheRangeEvenly) {
  Rng rng(2);
  std::vector<int> counts(7, 0);
  for (int i = 0; i < 70000; ++i) counts[rng.uniform_int(7)]++;
  for (int c : counts) EXPECT_NEAR(c, 10000, 400);
}

TEST(Rng, SplitStreamsAreDeterministicAndDistinct) {
  const Rng base(5);
  Rng s0 = base.split(0), s0_again = base.split(0), s1 = base.split(1);
  EXPECT_EQ(s0.next_u64(), s0_again.next_u64());
  EXPECT_NE(base.split(0).next_u64(), s1.next_u64());
  EXPECT_NE(Rng(5).split(0).next_u64(), Rng(6).split(0).next_u64());
}

TEST(Rng, NormalPartsAreTheSameDraws) {
  Rng a(21), b(21);
  for (int i = 0; i < 1001; ++i) {
    if (i % 7 == 0) ASSERT_EQ(a.uniform(), b.uniform());
    const Rng::NormalParts p = b.normal_parts();
    ASSERT_GT(p.s, 0.0);
    ASSERT_LT(p.s, 1.0);
    const double m2 = -2.0 * std::log(p.s) / p.s;
    ASSERT_LE(m2, 2.0 * (1.0 - p.s) / (p.s * p.s) * (1 + 1e-12));  // the bound callers use
    ASSERT_EQ(a.normal(), p.value()) << i;
  }
}

// The block draw is n single draws: the same values, the same spare left, the same stream after,
// whatever the pending spare and the parity of n.
TEST(Rng, BlockOfNormalPartsIsTheSingleDraws) {
  Rng a(22), b(22);
  for (size_t n : {0, 1, 2, 3, 7, 64, 65, 704, 1}) {
    std::vector<double> x(n), s(n);
    b.normal_parts(n, x.data(), s.data());
    for (size_t i = 0; i < n; ++i) {
      const Rng::NormalParts p = a.normal_parts();
      ASSERT_EQ(p.x, x[i]) << n << " " << i;
      ASSERT_EQ(p.s, s[i]) << n << " " << i;
      ASSERT_GT(s[i], 0.0);
      ASSERT_LT(s[i], 1.0);
    }
    ASSERT_EQ(a.normal(), b.normal()) << n;  // the pending spare (or the next pair)
    ASSERT_EQ(a.next_u64(), b.next_u64()) << n;
  }
}

}  // namespace
}  // namespace sa_rl
