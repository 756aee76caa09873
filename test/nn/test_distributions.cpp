#include <gtest/gtest.h>

#include <cmath>

#include "gradcheck.h"
#include "sa_rl/nn/distributions.h"

namespace sa_rl::nn {
namespace {

using test::expect_gradients_match;
using test::random_matrix;
using Vars = std::vector<Var<double>>;

TEST(Gaussian, LogProbMatchesTheDensity) {
  Rng rng(1);
  const MatrixD mean = random_matrix(rng, 5, 3), log_std = random_matrix(rng, 1, 3, -1, 0.5),
                a = random_matrix(rng, 5, 3, -2, 2);
  Tape<double> t(false);
  const MatrixD lp =
      gaussian_log_prob(t.constant(mean), t.constant(log_std), t.constant(a)).value();
  for (int i = 0; i < 5; ++i) {
    double density = 1;
    for (int j = 0; j < 3; ++j) {
      const double sd = std::exp(log_std(0, j)), z = (a(i, j) - mean(i, j)) / sd;
      density *= std::exp(-0.5 * z * z) / (sd * std::sqrt(2 * M_PI));
    }
    EXPECT_NEAR(lp(i, 0), std::log(density), 1e-12);
  }
}

TEST(Gaussian, EntropyClosedForm) {
  MatrixD log_std(1, 2);
  log_std << -0.3, 0.7;
  Tape<double> t(false);
  const double h = gaussian_entropy(t.constant(log_std)).value()(0, 0);
  double expected = 0;
  for (int j = 0; j < 2; ++j)
    expected += 0.5 * std::log(2 * M_PI * M_E * std::exp(2 * log_std(0, j)));
  EXPECT_NEAR(h, expected, 1e-12);
}

TEST(Gaussian, KlMatchesMonteCarloAndIsZeroForEqualArguments) {
  Rng rng(2);
  MatrixD mp(1, 2), lp(1, 2), mq(1, 2), lq(1, 2);
  mp << 0.3, -0.2;
  lp << -0.5, 0.1;
  mq << -0.1, 0.4;
  lq << 0.2, -0.3;
  Tape<double> t(false);
  const double kl =
      gaussian_kl(t.constant(mp), t.constant(lp), t.constant(mq), t.constant(lq)).value()(0, 0);
  // E_p[log p - log q] by sampling.
  const int n = 200000;
  MatrixD samples(n, 2);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < 2; ++j) samples(i, j) = mp(0, j) + std::exp(lp(0, j)) * rng.normal();
  const MatrixD mpn = mp.replicate(n, 1), mqn = mq.replicate(n, 1);
  const MatrixD logp =
      gaussian_log_prob(t.constant(mpn), t.constant(lp), t.constant(samples)).value();
  const MatrixD logq =
      gaussian_log_prob(t.constant(mqn), t.constant(lq), t.constant(samples)).value();
  EXPECT_NEAR(kl, (logp - logq).mean(), 0.01);
  EXPECT_NEAR(
      gaussian_kl(t.constant(mp), t.constant(lp), t.constant(mp), t.constant(lp)).value()(0, 0),
      0.0, 1e-12);
  EXPECT_GT(kl, 0.0);
}

TEST(Gaussian, Gradients) {
  Rng rng(3);
  const MatrixD mean = random_matrix(rng, 4, 3), log_std = random_matrix(rng, 1, 3, -1, 0.5),
                a = random_matrix(rng, 4, 3), mean_q = random_matrix(rng, 4, 3),
                log_std_q = random_matrix(rng, 1, 3, -1, 0.5);
  expect_gradients_match(
      [](Tape<double>&, const Vars& v) { return gaussian_log_prob(v[0], v[1], v[2]); },
      {mean, log_std, a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return gaussian_entropy(v[0]); },
                         {log_std});
  expect_gradients_match(
      [](Tape<double>&, const Vars& v) { return gaussian_kl(v[0], v[1], v[2], v[3]); },
      {mean, log_std, mean_q, log_std_q});
}

TEST(Gaussian, SamplesHaveTheRightMoments) {
  Rng rng(4);
  const int n = 100000;
  MatrixD mean = MatrixD::Constant(n, 1, 1.5), log_std = MatrixD::Constant(1, 1, std::log(0.5));
  const MatrixD s = gaussian_sample(mean, log_std, rng);
  const double m = s.mean();
  const double sd = std::sqrt((s.array() - m).square().mean());
  EXPECT_NEAR(m, 1.5, 0.01);
  EXPECT_NEAR(sd, 0.5, 0.01);
}

TEST(Categorical, FormulasAgainstDirectSums) {
  Rng rng(5);
  const MatrixD logits = random_matrix(rng, 3, 4, -2, 2),
                logits_q = random_matrix(rng, 3, 4, -2, 2);
  Tape<double> t(false);
  const std::vector<int> actions = {0, 3, 1};
  const MatrixD lp = categorical_log_prob(t.constant(logits), actions).value();
  const MatrixD h = categorical_entropy(t.constant(logits)).value();
  const MatrixD kl = categorical_kl(t.constant(logits), t.constant(logits_q)).value();
  for (int i = 0; i < 3; ++i) {
    const Eigen::VectorXd p = logits.row(i).array().exp() / logits.row(i).array().exp().sum();
    const Eigen::VectorXd q = logits_q.row(i).array().exp() / logits_q.row(i).array().exp().sum();
    EXPECT_NEAR(lp(i, 0), std::log(p(actions[i])), 1e-12);
    EXPECT_NEAR(h(i, 0), -(p.array() * p.array().log()).sum(), 1e-12);
    EXPECT_NEAR(kl(i, 0), (p.array() * (p.array() / q.array()).log()).sum(), 1e-12);
  }
  EXPECT_NEAR(categorical_kl(t.constant(logits), t.constant(logits)).value().cwiseAbs().maxCoeff(),
              0.0, 1e-12);
  // Uniform logits: entropy log K.
  EXPECT_NEAR(categorical_entropy(t.constant(MatrixD::Zero(1, 4))).value()(0, 0), std::log(4.0),
              1e-12);
}

TEST(Categorical, Gradients) {
  Rng rng(6);
  const MatrixD logits = random_matrix(rng, 3, 4, -2, 2),
                logits_q = random_matrix(rng, 3, 4, -2, 2);
  const std::vector<int> actions = {2, 0, 3};
  expect_gradients_match(
      [&](Tape<double>&, const Vars& v) { return categorical_log_prob(v[0], actions); }, {logits});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return categorical_entropy(v[0]); },
                         {logits});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return categorical_kl(v[0], v[1]); },
                         {logits, logits_q});
}

TEST(Categorical, SampleFrequencies) {
  Rng rng(7);
  MatrixD logits(1, 3);
  logits << std::log(0.2), std::log(0.5), std::log(0.3);
  const int n = 60000;
  const MatrixD rows = logits.replicate(n, 1);
  std::vector<int> counts(3, 0);
  for (int a : categorical_sample(rows, rng)) counts[a]++;
  EXPECT_NEAR(counts[0] / double(n), 0.2, 0.01);
  EXPECT_NEAR(counts[1] / double(n), 0.5, 0.01);
  EXPECT_NEAR(counts[2] / double(n), 0.3, 0.01);
}

}  // namespace
}  // namespace sa_rl::nn
