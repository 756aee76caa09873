#include "sa_rl/algorithms/gae.h"

#include <stdexcept>

namespace sa_rl::algorithms {

GaeOutput compute_gae(const GaeInput& in, double gamma, double lambda) {
  const Eigen::Index steps = in.rewards.rows(), envs = in.rewards.cols();
  if (in.values.rows() != steps || in.values.cols() != envs || in.last_values.size() != envs ||
      static_cast<Eigen::Index>(in.terminated.size()) != steps ||
      static_cast<Eigen::Index>(in.truncated.size()) != steps) {
    throw std::invalid_argument("compute_gae: inconsistent shapes");
  }
  GaeOutput out;
  out.advantages.resize(steps, envs);
  for (Eigen::Index n = 0; n < envs; ++n) {
    double next_advantage = 0;
    double next_value = in.last_values(n);
    for (Eigen::Index t = steps - 1; t >= 0; --t) {
      const bool terminated = in.terminated[t][n] != 0;
      const bool truncated = in.truncated[t][n] != 0;
      double bootstrap = next_value;
      if (terminated) bootstrap = 0;
      if (truncated && !terminated) bootstrap = in.final_values(t, n);
      const double delta = in.rewards(t, n) + gamma * bootstrap - in.values(t, n);
      // The advantage does not flow across an episode boundary.
      const double carry = (terminated || truncated) ? 0.0 : next_advantage;
      out.advantages(t, n) = delta + gamma * lambda * carry;
      next_advantage = out.advantages(t, n);
      next_value = in.values(t, n);
    }
  }
  out.returns = out.advantages + in.values;
  return out;
}

}  // namespace sa_rl::algorithms
