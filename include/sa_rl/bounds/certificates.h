#pragma once

// The paper's three certificates, computed from output bounds over the perturbation set
// (seed appendix E and I.3).

#include <vector>

#include "sa_rl/bounds/bounds.h"

namespace sa_rl::bounds {

// Gaussian policy with a state-independent std sigma: KL(pi(.|s) || pi(.|s')) equals
// sum_j (mu_j(s) - mu_j(s'))^2 / (2 sigma_j^2). Its upper bound over the set, per state
// (batch x 1), is sum_j max(|lb_j - mu_j(s)|, |ub_j - mu_j(s)|)^2 / (2 sigma_j^2): the KL itself,
// with the 1/2. (The reference's SA-PPO regularizer omits the 1/2: it is twice this.)
// Differentiable in the bounds, the clean mean and log_std (1 x A).
template <typename T>
Var<T> gaussian_kl_upper_bound(const OutputBounds<T>& mean_bounds, Var<T> clean_mean,
                               Var<T> log_std);

// Deterministic policy: upper bounds on ||pi(s') - pi(s)|| per state, from per-dimension
// bounds lower <= pi(s') <= upper, and the average output range ||upper - lower||_1 / |A|
// (the appendix's Table 7).
struct ActionChangeBounds {
  Eigen::VectorXd l1, l2, linf, range;
};
ActionChangeBounds action_change_bounds(const nn::Matrix& lower, const nn::Matrix& upper,
                                        const nn::Matrix& clean_actions);

// The box |s'_i - s_i| <= eps * scale_i around each state (scale empty: eps in every
// dimension; DDPG's scale is the state std), intersected with `clip` when given. Throws
// InputError for a scale of the wrong size or a negative entry.
InputBox<float> scaled_box(const nn::Matrix& states, double eps, const std::vector<float>& scale,
                           std::optional<std::pair<float, float>> clip = std::nullopt);

// The deterministic policy's action-change bounds over the box. A monotone last activation
// (DDPG's tanh) is bounded before it and applied to both ends (monotone_head_bounds) for CROWN
// and CROWN-IBP; IBP does exactly that anyway.
ActionChangeBounds certify_action_change(const nn::Network& actor, const nn::Matrix& states,
                                         const InputBox<float>& box, Method method,
                                         const AlphaCrownOptions& alpha = {});

// Q network: rows e_a - e_{a*} (a != a*, a* = argmax of q_values per state) as a per-sample
// specification; K = actions - 1.
template <typename T>
Specification<T> greedy_action_specification(const MatrixT<T>& q_values, std::vector<int>* greedy);

// An action is certified when every upper bound of Q(s', a) - Q(s', a*) over the set is <= 0:
// no perturbation in the set can make another action strictly better.
struct ActionCertification {
  std::vector<int> greedy;
  std::vector<uint8_t> certified;
  Eigen::VectorXd worst_margin;  // max over a != a* of the upper bound of Q(s', a) - Q(s', a*)
  double rate = 0;
};
ActionCertification certify_greedy_actions(const nn::Network& q, const nn::Matrix& states,
                                           const InputBox<float>& box, Method method,
                                           const AlphaCrownOptions& alpha = {});

}  // namespace sa_rl::bounds
