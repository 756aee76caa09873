#pragma once

// Epochs of shuffled minibatches, as PPO's and Robust Sarsa's updates take them.

#include <vector>

#include "sa_rl/common/rng.h"
#include "sa_rl/nn/tape.h"

namespace sa_rl::algorithms {

// Fisher-Yates shuffle of `index` from `rng`.
void shuffle(std::vector<int>& index, Rng& rng);

// Rows index[begin], ..., index[end - 1] of m.
nn::Matrix rows_of(const nn::Matrix& m, const std::vector<int>& index, size_t begin, size_t end);

}  // namespace sa_rl::algorithms
