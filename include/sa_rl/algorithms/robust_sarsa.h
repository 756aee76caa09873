#pragma once

// Robust Sarsa (the seed appendix's Algorithm 4): learns Q^pi_RS(s, a) of a frozen Gaussian
// policy from its own rollouts with the TD (Sarsa) loss plus lambda_RS times a robustness loss,
// max over a' in B(a, eps_t) of (Q(s, a') - Q(s, a))^2, whose inner max is bounded by convex
// relaxation (CROWN-IBP over a box that is the action ball and the fixed state). eps_t ramps
// linearly from 0 to eps over the first half of training. The critic drives the rs and rs_mad
// attacks (attacks/attack.h). No ROS.

#include <optional>
#include <string>
#include <vector>

#include "sa_rl/algorithms/exploration.h"
#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/algorithms/recurrent_ppo.h"
#include "sa_rl/nn/network.h"
#include "sa_rl/nn/observation_filter.h"

namespace sa_rl::algorithms {

struct RobustSarsaConfig {
  int iterations = 50;             // collection + training rounds
  int steps_per_iteration = 2048;  // over all env copies
  int envs = 4;
  int epochs = 10;
  int minibatches = 32;
  double gamma = 0.99;
  double learning_rate = 3e-4;
  std::vector<int> hidden = {64, 64};
  double eps = 0.05;           // action-ball radius (the reference's "sarsa eps")
  double lambda = 1.0;         // lambda_RS
  double eps_ramp = 0.5;       // share of the iterations over which eps ramps from 0
  bool deterministic = false;  // collect with the mean action instead of sampling
};

struct RobustSarsaReport {
  std::vector<double> td_loss;      // mean TD loss per iteration
  std::vector<double> robust_loss;  // mean robustness bound per iteration
  double seconds = 0;
};

// The frozen Gaussian policy that Robust Sarsa evaluates: feed-forward (PPO), or recurrent
// (ppo_lstm: each env copy's LSTM state carried through the rollouts, zeroed where its episode
// ended, as the actors carry it).
struct SarsaPolicy {
  SarsaPolicy(nn::Network mean, std::vector<float> log_std)
      : feed_forward(GaussianPolicy{std::move(mean), std::move(log_std)}) {}
  SarsaPolicy(GaussianPolicy p) : feed_forward(std::move(p)) {}  // NOLINT: implicit
  SarsaPolicy(RecurrentGaussianPolicy p) : recurrent(std::move(p)) {}  // NOLINT: implicit
  int input_size() const;
  int output_size() const;
  std::optional<GaussianPolicy> feed_forward;
  std::optional<RecurrentGaussianPolicy> recurrent;
};

// Trains Q_RS over [normalized state, action] inputs (output 1) for `policy` on `env_name`,
// normalizing observations with `filter` (frozen).
nn::Network train_robust_sarsa(const std::string& env_name, const SarsaPolicy& policy,
                               const nn::ObservationFilter& filter, const RobustSarsaConfig& config,
                               uint64_t seed, RobustSarsaReport* report = nullptr);

// Several critics of one policy and seed, one per (eps, lambda) of `grid` (the sweep's grid):
// the rollouts are collected once and shared, and the critics update on up to `threads`
// threads. Critic g equals train_robust_sarsa with config.eps, config.lambda = grid[g] and the
// same seed, exactly (the rollouts do not depend on the critic, and each critic's minibatch
// order is the stream it would have had alone). `reports`, if given, gets one per critic
// (seconds: the whole grid's).
struct RobustSarsaGridPoint {
  double eps = 0.05, lambda = 1.0;
};

std::vector<nn::Network> train_robust_sarsa_grid(
    const std::string& env_name, const SarsaPolicy& policy, const nn::ObservationFilter& filter,
    const RobustSarsaConfig& config, const std::vector<RobustSarsaGridPoint>& grid, uint64_t seed,
    int threads = 1, std::vector<RobustSarsaReport>* reports = nullptr);

// Robust Sarsa for a deterministic actor, as the SA-DDPG reference's train_sarsa.py has it:
// policy evaluation Q(s, a) over [raw state, action] of the frozen actor from sample_size steps
// it takes with its OU exploration noise, `updates` minibatch steps of a freshly initialized
// critic (weights kaiming-uniform, biases N(0, 1)) on 0.5 (Q(s, a) - y)^2 with
// y = r + gamma (1 - done) Q'(s', actor(s')) (target mixed by tau), plus lambda times the mean
// width ub - lb of Q over the action box a +- eps_t * action_scale (the state fixed), eps_t
// ramping 0 -> action_eps over ramp_updates after wait_updates, the bounds from CROWN-IBP to IBP
// over the same window.
struct DeterministicSarsaConfig {
  int64_t sample_size = 100000;
  int updates = 30000;
  int batch_size = 64;
  double learning_rate = 1e-3;  // the training's critic lr
  double tau = 0.01, gamma = 0.99;
  std::vector<int> hidden = {400, 300};
  double action_eps = 0.05, lambda = 0.3;
  int wait_updates = 10000, ramp_updates = 10000;
  std::vector<float> action_scale;  // per-dimension action std (empty: 1)
  OuOptions noise;
  bool bootstrap_truncated = false;  // as the agent was trained: time limits terminal
};

nn::Network train_robust_sarsa_deterministic(const std::string& env_name, const nn::Network& actor,
                                             const DeterministicSarsaConfig& config, uint64_t seed,
                                             RobustSarsaReport* report = nullptr);

}  // namespace sa_rl::algorithms
