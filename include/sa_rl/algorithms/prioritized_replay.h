#pragma once

// Proportional prioritized sampling over a ReplayBuffer's slots (Schaul et al. 2016, as the
// reference SA-DQN uses it through cpprb): slot i is drawn with probability p_i^alpha / sum,
// new slots get the largest priority seen so far, and importance weights
// (N P(i))^-beta / max_j (N P(j))^-beta correct the bias. Sum and min segment trees make
// sampling and updates O(log capacity).

#include <cstdint>
#include <string>
#include <vector>

#include "sa_rl/common/rng.h"

namespace sa_rl::algorithms {

class PrioritizedSampler {
 public:
  // Throws InputError unless capacity >= 1 and alpha >= 0.
  PrioritizedSampler(int64_t capacity, double alpha);

  // The slot was (over)written: it takes the largest priority so far (1 at the start).
  void on_insert(int64_t slot);
  // `batch` slots among the first `size` (the buffer's size), drawn proportionally, with
  // replacement. Throws std::logic_error when size is 0 or exceeds the slots inserted.
  std::vector<int64_t> sample(int batch, int64_t size, Rng& rng) const;
  // Importance weights of `slots` at beta, normalized by the largest weight over the first
  // `size` slots (so every weight is <= 1).
  std::vector<float> weights(const std::vector<int64_t>& slots, double beta, int64_t size) const;
  // New raw priorities (> 0; non-finite or non-positive ones throw std::invalid_argument).
  void update(const std::vector<int64_t>& slots, const std::vector<double>& priorities);

  double alpha() const { return alpha_; }
  double priority(int64_t slot) const;  // raw (before ^alpha)
  double probability(int64_t slot) const;
  double max_priority() const { return max_priority_; }

  // "sa_rl.per 1 capacity alpha max_priority\n" then capacity float64 raw priorities.
  std::string serialize() const;
  // Throws InputError (prefixed with `name`) for malformed text or another capacity.
  static PrioritizedSampler deserialize(const std::string& data, int64_t expected_capacity,
                                        const std::string& name);

 private:
  void set(int64_t slot, double raw);
  int64_t leaves_;  // power of two >= capacity
  int64_t capacity_;
  double alpha_;
  double max_priority_ = 1.0;
  std::vector<double> raw_;        // raw priorities per slot (0: never inserted)
  std::vector<double> sum_, min_;  // trees over p^alpha, 2 * leaves_ nodes, root at 1
};

// The PER beta schedule: beta_start at `from` env steps, linearly to 1 at `to`.
double per_beta_at(double beta_start, int64_t from, int64_t to, int64_t env_steps);

}  // namespace sa_rl::algorithms
