#include <gtest/gtest.h>

#include "gradcheck.h"
#include "sa_rl/nn/distributions.h"
#include "sa_rl/nn/losses.h"
#include "sa_rl/nn/network.h"

namespace sa_rl::nn {
namespace {

using test::expect_gradients_match;
using test::random_matrix;
using Vars = std::vector<Var<double>>;

// Log-probs whose ratios to the old ones fall on both sides of the clip range, away from its
// edges (where the surrogate has kinks).
MatrixD spread_log_probs(const MatrixD& old, Rng& rng) {
  MatrixD lp = old;
  for (int i = 0; i < lp.rows(); ++i) {
    const double choices[] = {-0.6, -0.1, 0.05, 0.12, 0.5};
    lp(i, 0) += choices[rng.uniform_int(5)];
  }
  return lp;
}

TEST(Losses, PpoSurrogateValueAndGradient) {
  Rng rng(1);
  const int n = 40;
  const MatrixD old = random_matrix(rng, n, 1, -3, -1), adv = random_matrix(rng, n, 1, -2, 2);
  const MatrixD lp = spread_log_probs(old, rng);
  const double clip = 0.2;
  Tape<double> t(false);
  const double value = ppo_clipped_surrogate(t.constant(lp), old, adv, clip).value()(0, 0);
  double expected = 0;
  for (int i = 0; i < n; ++i) {
    const double r = std::exp(lp(i, 0) - old(i, 0));
    expected += std::min(r * adv(i, 0), std::clamp(r, 1 - clip, 1 + clip) * adv(i, 0));
  }
  EXPECT_NEAR(value, -expected / n, 1e-12);
  expect_gradients_match(
      [&](Tape<double>&, const Vars& v) { return ppo_clipped_surrogate(v[0], old, adv, clip); },
      {lp});
}

TEST(Losses, PpoSurrogateThroughAGaussianPolicy) {
  Rng rng(2);
  BasicNetwork<double> policy =
      BasicNetwork<double>::mlp(3, {5}, 2, Activation::kTanh, Activation::kIdentity);
  policy.initialize_uniform(rng);
  const MatrixD s = random_matrix(rng, 6, 3), a = random_matrix(rng, 6, 2),
                log_std = random_matrix(rng, 1, 2, -0.5, 0.0);
  const MatrixD adv = random_matrix(rng, 6, 1);
  Tape<double> t0(false);
  MatrixD old =
      gaussian_log_prob(policy.forward(t0, t0.constant(s)), t0.constant(log_std), t0.constant(a))
          .value();
  old.array() += 0.05;  // inside the clip range
  expect_gradients_match(
      [&](Tape<double>& t, const Vars& v) {
        Var<double> mean = policy.forward(t, v[0]);
        return ppo_clipped_surrogate(gaussian_log_prob(mean, v[1], t.constant(a)), old, adv, 0.2);
      },
      {s, log_std});
}

TEST(Losses, ValueLosses) {
  Rng rng(3);
  const MatrixD v = random_matrix(rng, 30, 1), ret = random_matrix(rng, 30, 1);
  MatrixD old = v;
  for (int i = 0; i < old.rows(); ++i) old(i, 0) += (i % 3 == 0) ? 0.5 : 0.05;  // some clipped
  expect_gradients_match([&](Tape<double>&, const Vars& x) { return mse_loss(x[0], ret); }, {v});
  expect_gradients_match(
      [&](Tape<double>&, const Vars& x) { return clipped_value_loss(x[0], old, ret, 0.2); }, {v});
  Tape<double> t(false);
  EXPECT_NEAR(mse_loss(t.constant(v), ret).value()(0, 0), (v - ret).squaredNorm() / 30, 1e-12);
  // With old == v the clipped loss is the plain MSE.
  EXPECT_NEAR(clipped_value_loss(t.constant(v), v, ret, 0.2).value()(0, 0),
              (v - ret).squaredNorm() / 30, 1e-12);
}

TEST(Losses, DqnHuberLoss) {
  Rng rng(4);
  const MatrixD q = random_matrix(rng, 8, 4, -3, 3), target = random_matrix(rng, 8, 1, -3, 3),
                w = random_matrix(rng, 8, 1, 0.1, 1.0);
  const std::vector<int> actions = {0, 1, 2, 3, 3, 2, 1, 0};
  expect_gradients_match(
      [&](Tape<double>&, const Vars& v) { return dqn_loss(v[0], actions, target, MatrixD(), 1.0); },
      {q});
  expect_gradients_match(
      [&](Tape<double>&, const Vars& v) { return dqn_loss(v[0], actions, target, w, 1.0); }, {q});
  Tape<double> t(false);
  double expected = 0;
  for (int i = 0; i < 8; ++i) {
    const double d = std::abs(q(i, actions[i]) - target(i, 0));
    expected += w(i, 0) * (d <= 1 ? 0.5 * d * d : d - 0.5);
  }
  EXPECT_NEAR(dqn_loss(t.constant(q), actions, target, w, 1.0).value()(0, 0), expected / 8, 1e-12);
}

TEST(Losses, DdpgActorLossThroughTheCritic) {
  Rng rng(5);
  BasicNetwork<double> actor =
      BasicNetwork<double>::mlp(3, {6}, 2, Activation::kRelu, Activation::kTanh);
  BasicNetwork<double> critic =
      BasicNetwork<double>::mlp(5, {6}, 1, Activation::kRelu, Activation::kIdentity);
  actor.initialize_uniform(rng);
  critic.initialize_uniform(rng);
  const MatrixD s = random_matrix(rng, 9, 3);
  // d/ds of -mean(Q(s, pi(s))): the path both through the critic's state input and the actor.
  expect_gradients_match(
      [&](Tape<double>& t, const Vars& v) {
        return ddpg_actor_loss(critic.forward(t, concat_cols(v[0], actor.forward(t, v[0]))));
      },
      {s});
}

}  // namespace
}  // namespace sa_rl::nn
