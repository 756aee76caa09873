#pragma once

// Robust Sarsa (the seed appendix's Algorithm 4): learns Q^pi_RS(s, a) of a frozen Gaussian
// policy from its own rollouts with the TD (Sarsa) loss plus lambda_RS times a robustness loss,
// max over a' in B(a, eps_t) of (Q(s, a') - Q(s, a))^2, whose inner max is bounded by convex
// relaxation (CROWN-IBP over a box that is the action ball and the fixed state). eps_t ramps
// linearly from 0 to eps over the first half of training. The critic drives the rs and rs_mad
// attacks (attacks/attack.h). No ROS.

#include <string>
#include <vector>

#include "sa_rl/algorithms/ppo.h"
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

// Trains Q_RS over [normalized state, action] inputs (output 1) for `policy` on `env_name`,
// normalizing observations with `filter` (frozen).
nn::Network train_robust_sarsa(const std::string& env_name, const GaussianPolicy& policy,
                               const nn::ObservationFilter& filter, const RobustSarsaConfig& config,
                               uint64_t seed, RobustSarsaReport* report = nullptr);

}  // namespace sa_rl::algorithms
