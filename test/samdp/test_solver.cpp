#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "sa_rl/samdp/samdp.h"
#include "sa_rl/samdp/solver.h"
#include "samdp/random_samdp.h"

namespace sa_rl::samdp {
namespace {

const char* kToy = "config/samdp/toy3.yaml";

Policy toy_policy(double p11, double p21, double p31) {
  Policy p(3, 2);
  p << p11, 1 - p11, p21, 1 - p21, p31, 1 - p31;
  return p;
}

void expect_values(const Eigen::VectorXd& v, std::vector<double> expected, double tol) {
  ASSERT_EQ(v.size(), static_cast<Eigen::Index>(expected.size()));
  for (size_t i = 0; i < expected.size(); ++i) EXPECT_NEAR(v(i), expected[i], tol) << "state " << i;
}

// pi o nu: the policy the agent effectively follows when nu shows nu(s) in s.
Policy compose(const Policy& pi, const std::vector<int>& nu) {
  Policy out(pi.rows(), pi.cols());
  for (int s = 0; s < pi.rows(); ++s) out.row(s) = pi.row(nu[s]);
  return out;
}

// V^pi exactly: (I - gamma P_pi)^-1 r_pi.
Eigen::VectorXd exact_value(const FiniteMdp& mdp, const Policy& pi) {
  const int S = mdp.num_states;
  Eigen::MatrixXd p = Eigen::MatrixXd::Zero(S, S);
  Eigen::VectorXd r = Eigen::VectorXd::Zero(S);
  for (int s = 0; s < S; ++s)
    for (int a = 0; a < mdp.num_actions; ++a)
      for (const Outcome& o : mdp.at(s, a)) {
        p(s, o.next) += pi(s, a) * o.probability;
        r(s) += pi(s, a) * o.probability * o.reward;
      }
  return (Eigen::MatrixXd::Identity(S, S) - mdp.gamma * p).lu().solve(r);
}

TEST(ToySamdp, ErratumValuesOfTheFourPolicies) {
  const Samdp toy = load_samdp(kToy).samdp;
  const double g = 0.99, c = 1 - g * g * g;
  // (0, 1, 1): optimal in the MDP, worth nothing under the adversary.
  expect_values(evaluate_policy(toy.mdp, toy_policy(0, 1, 1)).value, {100, 100, 100}, 0.01);
  expect_values(evaluate_under_optimal_adversary(toy, toy_policy(0, 1, 1)).value, {0, 0, 0}, 0.01);
  // Uniform: the adversary has no power.
  expect_values(evaluate_policy(toy.mdp, toy_policy(0.5, 0.5, 0.5)).value, {50, 50, 50}, 0.01);
  expect_values(evaluate_under_optimal_adversary(toy, toy_policy(0.5, 0.5, 0.5)).value,
                {50, 50, 50}, 0.01);
  expect_values(evaluate_under_optimal_adversary(toy, toy_policy(1, 1, 1)).value, {0, 100, 100},
                0.01);
  expect_values(evaluate_under_optimal_adversary(toy, toy_policy(0, 0, 0)).value,
                {1 / c, g * g / c, g / c}, 0.01);
  expect_values(evaluate_under_optimal_adversary(toy, toy_policy(0, 0, 0)).value,
                {33.67, 33.00, 33.33}, 0.01);
}

TEST(ToySamdp, AdversaryOfTheMdpOptimalPolicy) {
  const Samdp toy = load_samdp(kToy).samdp;
  const AdversarialEvaluation e = evaluate_under_optimal_adversary(toy, toy_policy(0, 1, 1));
  // The appendix's nu: S1 shown as S2 (take A1, stay at reward 0), S2 and S3 shown as S1 (take
  // A2, leave at reward 0).
  EXPECT_EQ(e.adversary, (std::vector<int>{1, 0, 0}));
  EXPECT_NEAR(exact_value(toy.mdp, compose(toy_policy(0, 1, 1), e.adversary)).cwiseAbs().maxCoeff(),
              0.0, 1e-9);
}

TEST(ToySamdp, OptimalPolicyOfTheMdp) {
  const Samdp toy = load_samdp(kToy).samdp;
  const OptimalSolution opt = solve_optimal(toy.mdp);
  EXPECT_EQ(opt.greedy, (std::vector<int>{1, 0, 0}));  // A2, A1, A1
  expect_values(opt.value, {100, 100, 100}, 1e-6);
}

TEST(ToySamdp, Theorem3NoDeterministicPolicyDominatesTheUniformOne) {
  const Samdp toy = load_samdp(kToy).samdp;
  const Eigen::VectorXd uniform =
      evaluate_under_optimal_adversary(toy, toy_policy(0.5, 0.5, 0.5)).value;
  int checked = 0;
  for (int bits = 0; bits < 8; ++bits) {
    const Policy det = toy_policy(bits & 1, (bits >> 1) & 1, (bits >> 2) & 1);
    const Eigen::VectorXd v = evaluate_under_optimal_adversary(toy, det).value;
    bool dominates = true;
    for (int s = 0; s < 3; ++s) dominates = dominates && v(s) >= uniform(s) - 1e-9;
    EXPECT_FALSE(dominates) << "deterministic policy " << bits;
    ++checked;
  }
  EXPECT_EQ(checked, 8);
}

TEST(ToySamdp, Lemma1AgreesWithAlgorithm1) {
  const Samdp toy = load_samdp(kToy).samdp;
  for (const Policy& pi : {toy_policy(0, 1, 1), toy_policy(0.3, 0.8, 0.1), toy_policy(0, 0, 0)}) {
    const OptimalSolution adv = solve_optimal(adversary_mdp(toy, pi));
    const AdversarialEvaluation alg1 = evaluate_under_optimal_adversary(toy, pi);
    EXPECT_LT((-adv.value - alg1.value).cwiseAbs().maxCoeff(), 1e-6);
  }
}

TEST(RandomSamdps, EvaluationMatchesTheLinearSolve) {
  Rng rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    const Samdp m = test::random_samdp(rng, 2 + trial % 7, 1 + trial % 3, 0.9);
    const Policy pi = test::random_policy(rng, m.mdp.num_states, m.mdp.num_actions);
    EXPECT_LT((evaluate_policy(m.mdp, pi).value - exact_value(m.mdp, pi)).cwiseAbs().maxCoeff(),
              1e-7);
  }
}

TEST(RandomSamdps, Lemma1AdversaryMdpGivesTheSameValueAndAnOptimalAdversary) {
  Rng rng(12);
  for (int trial = 0; trial < 100; ++trial) {
    const Samdp m = test::random_samdp(rng, 2 + trial % 8, 1 + trial % 4, trial % 2 ? 0.9 : 0.95);
    const Policy pi = test::random_policy(rng, m.mdp.num_states, m.mdp.num_actions);
    const AdversarialEvaluation alg1 = evaluate_under_optimal_adversary(m, pi);
    const OptimalSolution lemma1 = solve_optimal(adversary_mdp(m, pi));
    ASSERT_LT((-lemma1.value - alg1.value).cwiseAbs().maxCoeff(), 1e-6) << "trial " << trial;
    // Both adversaries stay in B(s), and following either yields V-tilde.
    for (const auto& nu : {alg1.adversary, lemma1.greedy}) {
      for (int s = 0; s < m.mdp.num_states; ++s) {
        const auto& ball = m.perturbation[s];
        ASSERT_NE(std::find(ball.begin(), ball.end(), nu[s]), ball.end());
      }
      EXPECT_LT((exact_value(m.mdp, compose(pi, nu)) - alg1.value).cwiseAbs().maxCoeff(), 1e-6);
    }
    // No adversary does worse for the agent than nu*: V-tilde <= V (s is in B(s)).
    EXPECT_TRUE((alg1.value.array() <= evaluate_policy(m.mdp, pi).value.array() + 1e-9).all());
  }
}

TEST(RandomSamdps, Theorem2ContractionAndFixedPoint) {
  Rng rng(13);
  for (int trial = 0; trial < 200; ++trial) {
    const double gamma = 0.5 + 0.49 * rng.uniform();
    const Samdp m = test::random_samdp(rng, 2 + trial % 9, 1 + trial % 3, gamma);
    const Policy pi = test::random_policy(rng, m.mdp.num_states, m.mdp.num_actions);
    const int S = m.mdp.num_states;
    Eigen::VectorXd v1(S), v2(S);
    for (int s = 0; s < S; ++s) {
      v1(s) = rng.uniform(-50, 50);
      v2(s) = rng.uniform(-50, 50);
    }
    const double before = (v1 - v2).cwiseAbs().maxCoeff();
    const double after =
        (adversarial_bellman(m, pi, v1) - adversarial_bellman(m, pi, v2)).cwiseAbs().maxCoeff();
    EXPECT_LE(after, gamma * before + 1e-9) << "trial " << trial;
    const Eigen::VectorXd fixed = evaluate_under_optimal_adversary(m, pi).value;
    EXPECT_LT((adversarial_bellman(m, pi, fixed) - fixed).cwiseAbs().maxCoeff(), 1e-8);
  }
}

TEST(RandomSamdps, Theorem5BoundHolds) {
  Rng rng(14);
  int tight_enough = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const double gamma = trial % 2 ? 0.5 : 0.9;
    const Samdp m = test::random_samdp(rng, 2 + trial % 6, 2 + trial % 3, gamma);
    // Policies close to uniform make the bound informative; far ones test the general case.
    Policy pi = test::random_policy(rng, m.mdp.num_states, m.mdp.num_actions);
    if (trial % 3 == 0) {
      pi = 0.98 * Policy::Constant(pi.rows(), pi.cols(), 1.0 / pi.cols()) + 0.02 * pi;
    }
    const Eigen::VectorXd v = evaluate_policy(m.mdp, pi).value;
    const Eigen::VectorXd vt = evaluate_under_optimal_adversary(m, pi).value;
    const double gap = (v - vt).maxCoeff();
    const double bound = theorem5_bound(m, pi);
    EXPECT_LE(gap, bound + 1e-9) << "trial " << trial;
    tight_enough += bound < 10 * std::max(gap, 1e-3);
  }
  EXPECT_GT(tight_enough, 0);  // the check is not vacuous for every instance
}

TEST(RandomSamdps, NoPerturbationMeansNoLoss) {
  Rng rng(15);
  Samdp m = test::random_samdp(rng, 6, 3, 0.9);
  for (int s = 0; s < 6; ++s) m.perturbation[s] = {s};
  const Policy pi = test::random_policy(rng, 6, 3);
  EXPECT_LT((evaluate_under_optimal_adversary(m, pi).value - evaluate_policy(m.mdp, pi).value)
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
  EXPECT_EQ(theorem5_bound(m, pi), 0.0);
}

TEST(RandomSamdps, OptimalValueDominatesRandomPolicies) {
  Rng rng(16);
  for (int trial = 0; trial < 30; ++trial) {
    const Samdp m = test::random_samdp(rng, 5, 3, 0.9);
    const OptimalSolution opt = solve_optimal(m.mdp);
    const Eigen::VectorXd greedy_value = exact_value(m.mdp, deterministic_policy(opt.greedy, 3));
    EXPECT_LT((greedy_value - opt.value).cwiseAbs().maxCoeff(), 1e-7);
    for (int k = 0; k < 5; ++k) {
      const Eigen::VectorXd v = exact_value(m.mdp, test::random_policy(rng, 5, 3));
      EXPECT_TRUE((v.array() <= opt.value.array() + 1e-7).all());
    }
  }
}

}  // namespace
}  // namespace sa_rl::samdp
