#pragma once

// Action distributions as tape operations, so that losses, KL regularizers and attacks get
// gradients with respect to both parameters and observations.

#include <vector>

#include "sa_rl/common/rng.h"
#include "sa_rl/nn/tape.h"

namespace sa_rl::nn {

// Diagonal Gaussian with a state-independent log standard deviation.
// mean: batch x A; log_std: 1 x A.

// log pi(a|s): batch x 1.
template <typename T>
Var<T> gaussian_log_prob(Var<T> mean, Var<T> log_std, Var<T> actions);
// Entropy (the same for every state): 1 x 1.
template <typename T>
Var<T> gaussian_entropy(Var<T> log_std);
// KL(p || q) per row: batch x 1.
template <typename T>
Var<T> gaussian_kl(Var<T> mean_p, Var<T> log_std_p, Var<T> mean_q, Var<T> log_std_q);
template <typename T>
MatrixT<T> gaussian_sample(const MatrixT<T>& mean, const MatrixT<T>& log_std, Rng& rng);

// Categorical over the columns of logits (batch x K).

template <typename T>
Var<T> categorical_log_prob(Var<T> logits, const std::vector<int>& actions);
template <typename T>
Var<T> categorical_entropy(Var<T> logits);
template <typename T>
Var<T> categorical_kl(Var<T> logits_p, Var<T> logits_q);
template <typename T>
std::vector<int> categorical_sample(const MatrixT<T>& logits, Rng& rng);

}  // namespace sa_rl::nn
