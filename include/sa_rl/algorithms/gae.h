#pragma once

// Generalized advantage estimation over a rollout of T steps of N parallel envs.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace sa_rl::algorithms {

struct GaeInput {
  // T x N, row t = step t of every env.
  Eigen::MatrixXd rewards;
  Eigen::MatrixXd values;  // V(s_t) under the current value function
  // Where the episode ended after step t: terminated (no bootstrap) or truncated (bootstrap
  // with the value of the episode's last observation, `final_values`).
  std::vector<std::vector<uint8_t>> terminated, truncated;  // [t][n]
  Eigen::MatrixXd final_values;                             // T x N, read where truncated
  Eigen::VectorXd last_values;  // N: V of the observation after the last step (bootstrap)
};

struct GaeOutput {
  Eigen::MatrixXd advantages;  // T x N
  Eigen::MatrixXd returns;     // advantages + values: the value targets
};

// delta_t = r_t + gamma * V(s_{t+1}) * (1 - terminated_t) - V(s_t), where V(s_{t+1}) is the
// final observation's value on truncation; A_t = delta_t + gamma * lambda * (1 - done_t) A_{t+1}.
GaeOutput compute_gae(const GaeInput& in, double gamma, double lambda);

}  // namespace sa_rl::algorithms
