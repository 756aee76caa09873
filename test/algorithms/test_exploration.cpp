#include <gtest/gtest.h>

#include <cmath>

#include "sa_rl/algorithms/exploration.h"
#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {
namespace {

// Many independent dimensions from x0 = 0: the spread after t steps against the closed form
// sigma^2 dt (1 - a^2t) / (1 - a^2), a = 1 - theta dt.
TEST(OrnsteinUhlenbeck, SpreadFollowsTheClosedForm) {
  const OuOptions o;  // the reference's theta 0.15, sigma 0.2, dt 0.01
  EXPECT_NEAR(OrnsteinUhlenbeck::stationary_std(o), 0.3653, 1e-4);
  EXPECT_NEAR(OrnsteinUhlenbeck::std_after(o, 1), 0.02, 1e-12);
  const int dims = 4000;
  OrnsteinUhlenbeck ou(dims, o);
  Rng rng(7);
  for (long t = 1; t <= 2000; ++t) {
    const std::vector<double>& x = ou.sample(rng);
    if (t == 1 || t == 100 || t == 2000) {
      double mean = 0, sq = 0;
      for (double v : x) {
        mean += v;
        sq += v * v;
      }
      mean /= dims;
      const double sd = std::sqrt(sq / dims - mean * mean);
      const double expected = OrnsteinUhlenbeck::std_after(o, t);
      // The sample std of 4000 normals is within 5% (4.5 standard errors).
      EXPECT_NEAR(sd, expected, 0.05 * expected) << "step " << t;
      EXPECT_NEAR(mean, 0, 4.5 * expected / std::sqrt(dims)) << "step " << t;
    }
  }
  ou.reset();
  for (double v : ou.value()) EXPECT_EQ(v, 0.0);
}

// In the stationary regime the correlation at lag k is a^k.
TEST(OrnsteinUhlenbeck, StationaryCorrelationIsGeometric) {
  OuOptions o;
  o.theta = 5.0;  // a = 0.95: short memory, so one long run has many independent stretches
  OrnsteinUhlenbeck ou(1, o);
  Rng rng(8);
  for (int t = 0; t < 1000; ++t) ou.sample(rng);
  const int n = 400000, lag = 10;
  std::vector<double> x(n);
  for (double& v : x) v = ou.sample(rng)[0];
  double sxx = 0, sxy = 0;
  for (int t = 0; t + lag < n; ++t) {
    sxx += x[t] * x[t];
    sxy += x[t] * x[t + lag];
  }
  EXPECT_NEAR(sxy / sxx, OrnsteinUhlenbeck::stationary_correlation(o, lag), 0.02);
  EXPECT_NEAR(std::sqrt(sxx / n), OrnsteinUhlenbeck::stationary_std(o), 0.02 * std::sqrt(sxx / n));
}

TEST(OrnsteinUhlenbeck, RejectsBadOptions) {
  OuOptions o;
  o.dt = 0;
  EXPECT_THROW(OrnsteinUhlenbeck(2, o), InputError);
  o = OuOptions{};
  o.sigma = -1;
  EXPECT_THROW(OrnsteinUhlenbeck(2, o), InputError);
  EXPECT_THROW(OrnsteinUhlenbeck(0, OuOptions{}), InputError);
}

}  // namespace
}  // namespace sa_rl::algorithms
