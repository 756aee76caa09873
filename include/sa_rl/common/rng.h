#pragma once

#include <cstdint>

namespace sa_rl {

// xoshiro256** seeded through splitmix64, with our own uniform/normal transforms: unlike the
// <random> distributions, results are bit-identical across standard libraries.
class Rng {
 public:
  explicit Rng(uint64_t seed = 0);

  uint64_t next_u64();
  // Uniform in [0, 1).
  double uniform();
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n).
  uint64_t uniform_int(uint64_t n);
  // Standard normal (Marsaglia polar method, the spare value is kept).
  double normal();

  // An independent stream derived from this generator's seed and `stream` (e.g. one per env copy).
  Rng split(uint64_t stream) const;

 private:
  uint64_t seed_;
  uint64_t s_[4];
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace sa_rl
