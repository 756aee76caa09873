#include <gtest/gtest.h>

#include <cmath>

#include "sa_rl/algorithms/gae.h"

namespace sa_rl::algorithms {
namespace {

GaeInput single_env(std::vector<double> r, std::vector<double> v, double last) {
  GaeInput in;
  const int t = static_cast<int>(r.size());
  in.rewards = Eigen::Map<Eigen::MatrixXd>(r.data(), t, 1);
  in.values = Eigen::Map<Eigen::MatrixXd>(v.data(), t, 1);
  in.terminated.assign(t, {0});
  in.truncated.assign(t, {0});
  in.final_values = Eigen::MatrixXd::Zero(t, 1);
  in.last_values = Eigen::VectorXd::Constant(1, last);
  return in;
}

TEST(Gae, MatchesTheSumOfDiscountedTdErrors) {
  const GaeInput in = single_env({1, 2, 3, -1}, {0.5, 0.4, 0.3, 0.2}, 2.0);
  const double g = 0.9, l = 0.8;
  const GaeOutput out = compute_gae(in, g, l);
  // A_t = sum_k (g l)^k delta_{t+k}, delta_t = r_t + g V_{t+1} - V_t.
  const double v[] = {0.5, 0.4, 0.3, 0.2, 2.0}, r[] = {1, 2, 3, -1};
  for (int t = 0; t < 4; ++t) {
    double a = 0;
    for (int k = t; k < 4; ++k) a += std::pow(g * l, k - t) * (r[k] + g * v[k + 1] - v[k]);
    EXPECT_NEAR(out.advantages(t, 0), a, 1e-12);
    EXPECT_NEAR(out.returns(t, 0), a + v[t], 1e-12);
  }
}

TEST(Gae, LambdaOneGivesDiscountedReturnsAndZeroGivesTdErrors) {
  const GaeInput in = single_env({1, 1, 1}, {0, 0, 0}, 10.0);
  EXPECT_NEAR(compute_gae(in, 0.5, 1.0).returns(0, 0), 1 + 0.5 + 0.25 + 0.125 * 10, 1e-12);
  const GaeInput in2 = single_env({1, 2}, {0.3, 0.7}, 1.0);
  const GaeOutput td = compute_gae(in2, 0.9, 0.0);
  EXPECT_NEAR(td.advantages(0, 0), 1 + 0.9 * 0.7 - 0.3, 1e-12);
  EXPECT_NEAR(td.advantages(1, 0), 2 + 0.9 * 1.0 - 0.7, 1e-12);
}

TEST(Gae, TerminationStopsBootstrapAndTruncationBootstrapsFromTheFinalObservation) {
  GaeInput in = single_env({1, 2, 3}, {0.5, 0.4, 0.3}, 7.0);
  in.terminated[1][0] = 1;  // episode ends after step 1: a new one starts at step 2
  GaeOutput out = compute_gae(in, 0.9, 0.95);
  EXPECT_NEAR(out.advantages(1, 0), 2 - 0.4, 1e-12);
  EXPECT_NEAR(out.advantages(2, 0), 3 + 0.9 * 7.0 - 0.3, 1e-12);
  EXPECT_NEAR(out.advantages(0, 0), (1 + 0.9 * 0.4 - 0.5) + 0.9 * 0.95 * (2 - 0.4), 1e-12);
  in.terminated[1][0] = 0;
  in.truncated[1][0] = 1;
  in.final_values(1, 0) = 5.0;
  out = compute_gae(in, 0.9, 0.95);
  EXPECT_NEAR(out.advantages(1, 0), 2 + 0.9 * 5.0 - 0.4, 1e-12);
  EXPECT_NEAR(out.advantages(0, 0), (1 + 0.9 * 0.4 - 0.5) + 0.9 * 0.95 * out.advantages(1, 0),
              1e-12);
}

TEST(Gae, EnvsAreIndependent) {
  GaeInput in;
  in.rewards = Eigen::MatrixXd(2, 2);
  in.rewards << 1, 10, 2, 20;
  in.values = Eigen::MatrixXd::Zero(2, 2);
  in.terminated = {{0, 0}, {0, 1}};
  in.truncated = {{0, 0}, {0, 0}};
  in.final_values = Eigen::MatrixXd::Zero(2, 2);
  in.last_values = Eigen::Vector2d(1.0, 100.0);
  const GaeOutput out = compute_gae(in, 1.0, 1.0);
  EXPECT_NEAR(out.advantages(0, 0), 1 + 2 + 1, 1e-12);
  EXPECT_NEAR(out.advantages(0, 1), 10 + 20, 1e-12);  // terminated: the last value is not used
  in.terminated.pop_back();
  EXPECT_THROW(compute_gae(in, 1.0, 1.0), std::invalid_argument);
}

}  // namespace
}  // namespace sa_rl::algorithms
