#include "sa_rl/algorithms/minibatches.h"

#include <utility>

namespace sa_rl::algorithms {

void shuffle(std::vector<int>& index, Rng& rng) {
  for (size_t i = index.size(); i > 1; --i) std::swap(index[i - 1], index[rng.uniform_int(i)]);
}

nn::Matrix rows_of(const nn::Matrix& m, const std::vector<int>& index, size_t begin, size_t end) {
  nn::Matrix out(static_cast<Eigen::Index>(end - begin), m.cols());
  for (size_t i = begin; i < end; ++i)
    out.row(static_cast<Eigen::Index>(i - begin)) = m.row(index[i]);
  return out;
}

}  // namespace sa_rl::algorithms
