#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace sa_rl {

// xoshiro256** seeded through splitmix64, with our own uniform/normal transforms: unlike the
// <random> distributions, results are bit-identical across standard libraries.
class Rng {
 public:
  explicit Rng(uint64_t seed = 0);

  // Inline: the SGLD inner loops draw one or two per perturbed coordinate.
  uint64_t next_u64() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  // Uniform in [0, 1).
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n).
  uint64_t uniform_int(uint64_t n);
  // Standard normal (Marsaglia polar method, the spare value is kept).
  double normal();

  // The same draw as normal() (same stream, same value) in two parts, value = x * m(s) with
  // m(s) = sqrt(-2 log(s) / s) > 0 and 0 < s < 1: its sign is that of x, and m(s)^2 <=
  // 2 (1 - s) / s^2 bounds it, so a caller that needs only a sign can skip the logarithm.
  struct NormalParts {
    double x, s;
    double value() const { return x * std::sqrt(-2.0 * std::log(s) / s); }
  };
  NormalParts normal_parts();
  // n draws into x[0..n) and s[0..n): the same stream and values as n calls of normal_parts().
  void normal_parts(size_t n, double* x, double* s);

  // An independent stream derived from this generator's seed and `stream` (e.g. one per env copy).
  Rng split(uint64_t stream) const;

  // The whole state as words (checkpoints: a resumed run draws what the uninterrupted one would),
  // and back; restore throws std::invalid_argument for words not made by state().
  std::vector<uint64_t> state() const;
  void restore(const std::vector<uint64_t>& words);

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

  uint64_t seed_;
  uint64_t s_[4];
  bool has_spare_ = false;
  NormalParts spare_{0.0, 0.5};
};

}  // namespace sa_rl
