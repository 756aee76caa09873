#include <gtest/gtest.h>

#include <cmath>

#include "sa_rl/common/rng.h"
#include "sa_rl/nn/observation_filter.h"

namespace sa_rl::nn {
namespace {

Matrix random_observations(Rng& rng, int rows, int cols) {
  Matrix m(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) m(i, j) = static_cast<float>(3.0 * j + (j + 1) * rng.normal());
  return m;
}

TEST(ObservationFilter, RunningStatisticsMatchTwoPass) {
  Rng rng(1);
  const Matrix x = random_observations(rng, 500, 3);
  ObservationFilter f(3, 10.0);
  Matrix y = x;
  f.apply(y);
  EXPECT_EQ(f.stats().count(), 500u);
  for (int j = 0; j < 3; ++j) {
    const Eigen::VectorXd col = x.col(j).cast<double>();
    const double mean = col.mean();
    const double var = (col.array() - mean).square().sum() / (col.size() - 1);
    EXPECT_NEAR(f.stats().mean()[j], mean, 1e-9);
    EXPECT_NEAR(f.stats().variance(j), var, 1e-7 * var);
  }
}

TEST(ObservationFilter, NormalizesWithTheStatisticsIncludingTheCurrentRow) {
  ObservationFilter f(1, 10.0);
  Matrix a(1, 1);
  a << 2.0f;
  f.apply(a);
  // One sample: mean 2, variance mean^2 = 4 (the reference's convention) -> (2 - 2) / 2 = 0.
  EXPECT_FLOAT_EQ(a(0, 0), 0.0f);
  Matrix b(1, 1);
  b << 4.0f;
  f.apply(b);
  // Two samples {2, 4}: mean 3, sample std sqrt(2).
  EXPECT_NEAR(b(0, 0), 1.0 / std::sqrt(2.0), 1e-6);
}

TEST(ObservationFilter, ClipsAndFreezes) {
  Rng rng(2);
  ObservationFilter f(2, 5.0);
  Matrix warm = random_observations(rng, 100, 2);
  f.apply(warm);
  f.set_frozen(true);
  const uint64_t before = f.stats().count();
  Matrix far(1, 2);
  far << 1e6f, -1e6f;
  f.apply(far);
  EXPECT_EQ(f.stats().count(), before);
  EXPECT_FLOAT_EQ(far(0, 0), 5.0f);
  EXPECT_FLOAT_EQ(far(0, 1), -5.0f);
  const Matrix z = f.normalize(random_observations(rng, 4, 2));
  EXPECT_EQ(f.stats().count(), before);
  EXPECT_LE(z.cwiseAbs().maxCoeff(), 5.0f);
}

TEST(ObservationFilter, BatchingDoesNotChangeResults) {
  Rng rng(3);
  const Matrix x = random_observations(rng, 50, 4);
  ObservationFilter batched(4, 10.0), rowwise(4, 10.0);
  Matrix y = x;
  batched.apply(y);
  for (int i = 0; i < x.rows(); ++i) {
    Matrix r = x.row(i);
    rowwise.apply(r);
    EXPECT_EQ(r, Matrix(y.row(i)));
  }
}

TEST(ObservationFilter, RejectsWrongSizes) {
  ObservationFilter f(3, 10.0);
  Matrix x(2, 4);
  EXPECT_THROW(f.apply(x), std::invalid_argument);
  EXPECT_THROW(f.stats().restore(1, {0.0}, {-1.0}), std::invalid_argument);
  EXPECT_THROW(ObservationFilter(3, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace sa_rl::nn
