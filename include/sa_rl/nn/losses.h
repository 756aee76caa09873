#pragma once

// The training losses of PPO, DDPG and DQN, written with tape operations. Targets (returns,
// advantages, old log-probs, TD targets) are constants: batch x 1 matrices.

#include <vector>

#include "sa_rl/nn/tape.h"

namespace sa_rl::nn {

// PPO's clipped surrogate, negated for minimization:
// -mean(min(r * A, clip(r, 1 - c, 1 + c) * A)), r = exp(log_prob - old_log_prob).
template <typename T>
Var<T> ppo_clipped_surrogate(Var<T> log_prob, const MatrixT<T>& old_log_prob,
                             const MatrixT<T>& advantages, T clip);

// mean((v - R)^2).
template <typename T>
Var<T> mse_loss(Var<T> prediction, const MatrixT<T>& target);

// The reference PPO's clipped value loss: mean(max((v - R)^2, (v_c - R)^2)) with
// v_c = v_old + clip(v - v_old, -c, c).
template <typename T>
Var<T> clipped_value_loss(Var<T> values, const MatrixT<T>& old_values, const MatrixT<T>& returns,
                          T clip);

// DQN: mean(w * huber(Q(s, a) - target)); `weights` (importance weights of prioritized replay)
// may be empty for all ones.
template <typename T>
Var<T> dqn_loss(Var<T> q_values, const std::vector<int>& actions, const MatrixT<T>& target,
                const MatrixT<T>& weights, T huber_delta = T(1));

// DDPG's actor loss: -mean(Q(s, pi(s))).
template <typename T>
Var<T> ddpg_actor_loss(Var<T> q);

}  // namespace sa_rl::nn
