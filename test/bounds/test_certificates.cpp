#include <gtest/gtest.h>

#include "gradcheck.h"
#include "sa_rl/bounds/certificates.h"
#include "sa_rl/nn/distributions.h"

namespace sa_rl::bounds {
namespace {

using nn::Activation;
using nn::Matrix;
using nn::MatrixD;
using nn::Network;
using test::random_matrix;

Network policy(Rng& rng, int in, int out, Activation out_act = Activation::kIdentity) {
  Network net = Network::mlp(in, {32, 32}, out, Activation::kTanh, out_act);
  net.initialize_uniform(rng);
  return net;
}

Matrix perturb(const Matrix& x, float eps, Rng& rng) {
  Matrix p = x;
  for (int i = 0; i < p.size(); ++i) p.data()[i] += static_cast<float>(rng.uniform(-eps, eps));
  return p;
}

TEST(Certificates, GaussianKlBoundIsTheKlAndIsSound) {
  Rng rng(1);
  const Network net = policy(rng, 6, 3);
  const Matrix x = random_matrix(rng, 10, 6).cast<float>();
  Matrix log_std(1, 3);
  log_std << -0.5f, 0.0f, -1.0f;
  const float eps = 0.1f;
  Tape<float> t(false);
  const OutputBounds<float> b = compute_bounds(t, net, linf_box<float>(x, eps), Method::kCrown);
  const Matrix kl_bound =
      gaussian_kl_upper_bound(b, t.constant(net.predict(x)), t.constant(log_std)).value();
  ASSERT_EQ(kl_bound.rows(), 10);
  for (int s = 0; s < 200; ++s) {
    const Matrix xp = perturb(x, eps, rng);
    const Matrix kl = nn::gaussian_kl(t.constant(net.predict(x)), t.constant(log_std),
                                      t.constant(net.predict(xp)), t.constant(log_std))
                          .value();
    ASSERT_TRUE((kl.array() <= kl_bound.array() + 1e-6f).all());
  }
  // With a point box the bound is 0; with a box of one output dimension it is the KL formula.
  const OutputBounds<float> zero = compute_bounds(t, net, linf_box<float>(x, 0.0f), Method::kIbp);
  EXPECT_LT(gaussian_kl_upper_bound(zero, t.constant(net.predict(x)), t.constant(log_std))
                .value()
                .maxCoeff(),
            1e-10f);
  Matrix mu(1, 1), lo(1, 1), hi(1, 1), ls(1, 1);
  mu << 0.0f;
  lo << -0.3f;
  hi << 0.1f;
  ls << std::log(0.5f);
  const OutputBounds<float> manual{t.constant(lo), t.constant(hi)};
  // max deviation 0.3, sigma 0.5: 0.09 / (2 * 0.25) = 0.18
  EXPECT_NEAR(gaussian_kl_upper_bound(manual, t.constant(mu), t.constant(ls)).value()(0, 0), 0.18f,
              1e-6f);
}

TEST(Certificates, KlBoundGradient) {
  Rng rng(2);
  const MatrixD lo = random_matrix(rng, 4, 3, -1.0, -0.1), hi = random_matrix(rng, 4, 3, 0.1, 1.0),
                mu = random_matrix(rng, 4, 3, -0.05, 0.05), ls = random_matrix(rng, 1, 3, -1, 0);
  test::expect_gradients_match(
      [](Tape<double>&, const std::vector<Var<double>>& v) {
        return gaussian_kl_upper_bound(OutputBounds<double>{v[0], v[1]}, v[2], v[3]);
      },
      {lo, hi, mu, ls});
}

TEST(Certificates, ActionChangeBoundsAreSound) {
  Rng rng(3);
  const Network actor = policy(rng, 5, 2, Activation::kTanh);
  const Matrix x = random_matrix(rng, 8, 5).cast<float>();
  const float eps = 0.2f;
  Tape<float> t(false);
  const OutputBounds<float> b =
      compute_bounds(t, actor, linf_box<float>(x, eps), Method::kCrownIbp);
  const Matrix clean = actor.predict(x);
  const ActionChangeBounds c = action_change_bounds(b.lower.value(), b.upper.value(), clean);
  for (int s = 0; s < 300; ++s) {
    const Matrix d = (actor.predict(perturb(x, eps, rng)) - clean).cwiseAbs();
    for (int i = 0; i < x.rows(); ++i) {
      ASSERT_LE(d.row(i).sum(), c.l1(i) + 1e-5);
      ASSERT_LE(d.row(i).norm(), c.l2(i) + 1e-5);
      ASSERT_LE(d.row(i).maxCoeff(), c.linf(i) + 1e-5);
    }
  }
  // alpha-CROWN's action-change bounds (tanh head bounded before it) are sound and no looser.
  const ActionChangeBounds crown =
      certify_action_change(actor, x, linf_box<float>(x, eps), Method::kCrown);
  const ActionChangeBounds alpha =
      certify_action_change(actor, x, linf_box<float>(x, eps), Method::kAlphaCrown);
  for (int i = 0; i < x.rows(); ++i) EXPECT_LE(alpha.l2(i), crown.l2(i) + 1e-6);
  for (int s = 0; s < 300; ++s) {
    const Matrix d = (actor.predict(perturb(x, eps, rng)) - clean).cwiseAbs();
    for (int i = 0; i < x.rows(); ++i) ASSERT_LE(d.row(i).norm(), alpha.l2(i) + 1e-5);
  }
  for (int i = 0; i < x.rows(); ++i) {
    EXPECT_LE(c.linf(i), c.l2(i) + 1e-12);
    EXPECT_LE(c.l2(i), c.l1(i) + 1e-12);
    EXPECT_LE(c.range(i), 2.0 + 1e-6);  // a tanh output lies in [-1, 1]
    EXPECT_GE(c.range(i), 0.0);
  }
}

// No sampled perturbation within eps changes a certified greedy action.
void expect_certified_actions_hold(const Network& q, const Matrix& x, float eps,
                                   const ActionCertification& c, Rng& rng) {
  for (int s = 0; s < 100; ++s) {
    const Matrix qp = q.predict(perturb(x, eps, rng));
    for (int i = 0; i < x.rows(); ++i) {
      if (!c.certified[i]) continue;
      Eigen::Index best;
      qp.row(i).maxCoeff(&best);
      ASSERT_EQ(best, c.greedy[i]) << "a certified action changed (eps " << eps << ")";
    }
  }
}

TEST(Certificates, CertifiedActionsNeverChange) {
  Rng rng(4);
  Network q = Network::mlp(6, {24}, 4, Activation::kRelu, Activation::kIdentity);
  q.initialize_uniform(rng);
  const Matrix x = random_matrix(rng, 40, 6).cast<float>();
  for (float eps : {0.0f, 0.01f, 0.05f, 0.3f}) {
    const ActionCertification c =
        certify_greedy_actions(q, x, linf_box<float>(x, eps), Method::kCrown);
    ASSERT_EQ(c.greedy.size(), 40u);
    EXPECT_GE(c.rate, 0.0);
    EXPECT_LE(c.rate, 1.0);
    if (eps == 0.0f) {
      EXPECT_EQ(c.rate, 1.0);
    }
    expect_certified_actions_hold(q, x, eps, c, rng);
  }
  const ActionCertification small =
      certify_greedy_actions(q, x, linf_box<float>(x, 0.01f), Method::kCrown);
  const ActionCertification large =
      certify_greedy_actions(q, x, linf_box<float>(x, 0.3f), Method::kCrown);
  EXPECT_GE(small.rate, large.rate);
  EXPECT_LT(large.rate, 1.0);  // the test has states that are not certified
  // alpha-CROWN through the per-sample specification: every CROWN-certified state stays
  // certified, margins never worse, and what it certifies never changes under sampling.
  for (float eps : {0.05f, 0.3f}) {
    const ActionCertification crown =
        certify_greedy_actions(q, x, linf_box<float>(x, eps), Method::kCrown);
    const ActionCertification alpha =
        certify_greedy_actions(q, x, linf_box<float>(x, eps), Method::kAlphaCrown);
    for (int i = 0; i < x.rows(); ++i) {
      EXPECT_LE(alpha.worst_margin(i), crown.worst_margin(i) + 1e-6);
      if (crown.certified[i]) {
        EXPECT_TRUE(alpha.certified[i]);
      }
    }
    expect_certified_actions_hold(q, x, eps, alpha, rng);
  }
}

// The DQN certificate as the certifier computes it on MinAtar: a conv Q network, IBP, the box
// clipped to the [0, 1] cell range; no sampled perturbation in that box (corners included)
// changes a certified greedy action, and some states are certified, some not.
TEST(Certificates, CertifiedActionsOfAConvQNetworkInTheClippedBoxNeverChange) {
  Rng rng(8);
  Network q(3, 5, 5);
  q.conv2d(4, 3, 1, 0, Activation::kRelu)
      .flatten()
      .dense(16, Activation::kRelu)
      .dense(3, Activation::kIdentity);
  q.initialize_uniform(rng);
  for (float& w : q.parameters()) w *= 2.0f;
  Matrix x(60, 75);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = rng.uniform() < 0.3 ? 1.0f : 0.0f;
  std::vector<int> counts;
  for (const float eps : {0.002f, 0.01f, 0.05f}) {
    const ActionCertification c = certify_greedy_actions(
        q, x, linf_box<float>(x, eps, std::make_pair(0.0f, 1.0f)), Method::kIbp);
    int certified = 0;
    for (int i = 0; i < x.rows(); ++i) certified += c.certified[i];
    counts.push_back(certified);
    for (int s = 0; s < 200; ++s) {
      Matrix p = x;
      for (Eigen::Index i = 0; i < p.size(); ++i) {
        const float d = s % 2 == 0 ? static_cast<float>(rng.uniform(-eps, eps))
                                   : (rng.uniform() < 0.5 ? -eps : eps);  // corners
        p.data()[i] = std::clamp(p.data()[i] + d, 0.0f, 1.0f);
      }
      const Matrix qp = q.predict(p);
      for (int i = 0; i < x.rows(); ++i) {
        if (!c.certified[i]) continue;
        Eigen::Index best;
        qp.row(i).maxCoeff(&best);
        ASSERT_EQ(best, c.greedy[i]) << "a certified action changed (eps " << eps << ")";
      }
    }
  }
  EXPECT_GT(counts.front(), 30) << "most states certified in a tiny box";
  EXPECT_LT(counts.back(), counts.front()) << "fewer in a larger one";
}

TEST(Certificates, GreedySpecification) {
  MatrixD q(2, 3);
  q << 1, 5, 2, 0, -1, -3;
  std::vector<int> greedy;
  const Specification<double> s = greedy_action_specification(q, &greedy);
  EXPECT_EQ(greedy, (std::vector<int>{1, 0}));
  EXPECT_EQ(s.rows_per_sample, 2);
  MatrixD expected(4, 3);
  expected << 1, -1, 0, 0, -1, 1, -1, 1, 0, -1, 0, 1;
  EXPECT_EQ(s.matrix, expected);
}

}  // namespace
}  // namespace sa_rl::bounds
