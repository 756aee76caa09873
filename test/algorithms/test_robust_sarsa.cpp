#include <gtest/gtest.h>

#include <numeric>

#include "sa_rl/algorithms/robust_sarsa.h"
#include "sa_rl/attacks/attack.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/network_json.h"

namespace sa_rl::algorithms {
namespace {

nn::NetworkFile pendulum_policy() {
  return nn::load_network_file(std::string(SA_RL_SOURCE_DIR) +
                               "/test/fixtures/ppo_pendulum/policy.json");
}

// A short Robust Sarsa training on the pendulum: 12 rounds of 512 steps.
RobustSarsaConfig short_training() {
  RobustSarsaConfig c;
  c.iterations = 12;
  c.steps_per_iteration = 512;
  c.minibatches = 8;
  c.epochs = 5;
  c.eps = 0.05;
  return c;
}

// The rs attack with critic `q` on `v` at eps 0.1 stays in the ball and uses it.
void expect_rs_uses_the_ball(attacks::Victim v, const nn::Network& q) {
  v.rs_critic = &q;
  Rng rng(2);
  const nn::Matrix s = nn::Matrix::Random(16, 4) * 0.5f;
  const attacks::BudgetedPerturbation out =
      attacks::perturb_within_budget(*attacks::make_attack("rs"), s, 0.1, v, rng);
  EXPECT_EQ(out.out_of_budget, 0);
  EXPECT_GT((out.observations - s).cwiseAbs().maxCoeff(), 0.05f);
}

double mean_of(const std::vector<double>& v, size_t begin, size_t end) {
  return std::accumulate(v.begin() + static_cast<long>(begin), v.begin() + static_cast<long>(end),
                         0.0) /
         static_cast<double>(end - begin);
}

TEST(RobustSarsa, TrainingReducesTheTdLossAndTheCriticDrivesTheAttack) {
  const nn::NetworkFile p = pendulum_policy();
  RobustSarsaConfig c = short_training();
  c.lambda = 1.0;
  RobustSarsaReport report;
  const nn::Network q = train_robust_sarsa("InvertedPendulum-v2", {p.network, p.log_std},
                                           *p.observation_filter, c, 1, &report);
  ASSERT_EQ(report.td_loss.size(), 12u);
  EXPECT_LT(mean_of(report.td_loss, 9, 12), 0.5 * mean_of(report.td_loss, 0, 3))
      << "TD loss " << report.td_loss.front() << " -> " << report.td_loss.back();
  EXPECT_EQ(report.robust_loss.front() > 0, true);  // eps ramps from its first round
  EXPECT_EQ(q.input_size(), 5);
  EXPECT_EQ(q.output_size(), 1);

  // The rs attack, given the critic, runs and stays in the ball.
  attacks::Victim v;
  v.policy_mean = &p.network;
  v.log_std = p.log_std;
  expect_rs_uses_the_ball(v, q);
}

// A recurrent policy (ppo_lstm) acting with each copy's carried LSTM state: the critic learns
// (the TD loss falls), one grid point equals the single training, and the rs attack at the
// victim's states uses the ball.
TEST(RobustSarsa, ARecurrentPolicysCriticTrainsOnItsRollouts) {
  const nn::NetworkFile p = pendulum_policy();
  Rng init(3);
  RecurrentGaussianPolicy policy{nn::RecurrentNetwork(4, 8, 6, 1), {-0.5f}};
  policy.mean.initialize_reference(init, 1.0, 1.0);
  RobustSarsaConfig c = short_training();
  c.deterministic = true;  // the mean action: Sarsa's targets without the policy's noise
  RobustSarsaReport report;
  const nn::Network q =
      train_robust_sarsa("InvertedPendulum-v2", policy, *p.observation_filter, c, 1, &report);
  // An untrained policy's episodes last a few steps, so its targets stay noisier than the
  // trained policy's above (0.58x here, with 0.5x asked of the trained one).
  EXPECT_LT(mean_of(report.td_loss, 9, 12), 0.7 * mean_of(report.td_loss, 0, 3))
      << "TD loss " << report.td_loss.front() << " -> " << report.td_loss.back();
  const std::vector<nn::Network> grid = train_robust_sarsa_grid(
      "InvertedPendulum-v2", policy, *p.observation_filter, c, {{0.0, 0.0}, {c.eps, c.lambda}}, 1);
  EXPECT_EQ(grid[1].parameters(), q.parameters());
  attacks::Victim v;
  v.recurrent_mean = &policy.mean;
  v.log_std = policy.log_std;
  v.mean_state = {nn::Matrix::Random(16, 6), nn::Matrix::Random(16, 6)};
  expect_rs_uses_the_ball(v, q);
}

TEST(RobustSarsa, BadSettingsAreRefused) {
  const nn::NetworkFile p = pendulum_policy();
  RobustSarsaConfig c;
  c.lambda = -1;
  EXPECT_THROW(train_robust_sarsa("InvertedPendulum-v2", {p.network, p.log_std},
                                  *p.observation_filter, c, 0),
               InputError);
  c = RobustSarsaConfig{};
  EXPECT_THROW(train_robust_sarsa("Hopper-v3", {p.network, p.log_std}, *p.observation_filter, c, 0),
               InputError);  // the policy does not fit the task
}

}  // namespace
}  // namespace sa_rl::algorithms
