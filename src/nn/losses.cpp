#include "sa_rl/nn/losses.h"

#include <stdexcept>

namespace sa_rl::nn {

template <typename T>
Var<T> ppo_clipped_surrogate(Var<T> log_prob, const MatrixT<T>& old_log_prob,
                             const MatrixT<T>& advantages, T clip) {
  Tape<T>& t = *log_prob.tape;
  Var<T> adv = t.constant(advantages);
  Var<T> ratio = exp(log_prob - t.constant(old_log_prob));
  Var<T> clipped = clamp(ratio, T(1) - clip, T(1) + clip);
  return -mean(minimum(ratio * adv, clipped * adv));
}

template <typename T>
Var<T> mse_loss(Var<T> prediction, const MatrixT<T>& target) {
  return mean(square(prediction - prediction.tape->constant(target)));
}

template <typename T>
Var<T> clipped_value_loss(Var<T> values, const MatrixT<T>& old_values, const MatrixT<T>& returns,
                          T clip) {
  Tape<T>& t = *values.tape;
  Var<T> old = t.constant(old_values);
  Var<T> ret = t.constant(returns);
  Var<T> v_clipped = old + clamp(values - old, -clip, clip);
  return mean(maximum(square(values - ret), square(v_clipped - ret)));
}

template <typename T>
Var<T> dqn_loss(Var<T> q_values, const std::vector<int>& actions, const MatrixT<T>& target,
                const MatrixT<T>& weights, T huber_delta) {
  Tape<T>& t = *q_values.tape;
  Var<T> per_sample = huber(gather(q_values, actions) - t.constant(target), huber_delta);
  if (weights.size() == 0) return mean(per_sample);
  if (weights.rows() != q_values.rows() || weights.cols() != 1) {
    throw std::invalid_argument("dqn_loss: weights must be batch x 1");
  }
  return mean(per_sample * t.constant(weights));
}

template <typename T>
Var<T> ddpg_actor_loss(Var<T> q) {
  return -mean(q);
}

#define SA_RL_INSTANTIATE_LOSSES(T)                                                               \
  template Var<T> ppo_clipped_surrogate(Var<T>, const MatrixT<T>&, const MatrixT<T>&, T);         \
  template Var<T> mse_loss(Var<T>, const MatrixT<T>&);                                            \
  template Var<T> clipped_value_loss(Var<T>, const MatrixT<T>&, const MatrixT<T>&, T);            \
  template Var<T> dqn_loss(Var<T>, const std::vector<int>&, const MatrixT<T>&, const MatrixT<T>&, \
                           T);                                                                    \
  template Var<T> ddpg_actor_loss(Var<T>);

SA_RL_INSTANTIATE_LOSSES(float)
SA_RL_INSTANTIATE_LOSSES(double)

}  // namespace sa_rl::nn
