#include "sa_rl/common/rng.h"

#include <cstring>
#include <stdexcept>

#include <cmath>

namespace sa_rl {
namespace {

uint64_t splitmix64(uint64_t& x) {
  uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

}  // namespace

Rng::Rng(uint64_t seed) : seed_(seed) {
  uint64_t x = seed;
  for (uint64_t& s : s_) s = splitmix64(x);
}

uint64_t Rng::uniform_int(uint64_t n) {
  // Rejection keeps the result exactly uniform.
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  uint64_t x;
  do {
    x = next_u64();
  } while (x >= limit);
  return x % n;
}

double Rng::normal() { return normal_parts().value(); }

Rng::NormalParts Rng::normal_parts() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u, v, s;
  do {
    u = 2.0 * uniform() - 1.0;
    v = 2.0 * uniform() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  spare_ = {v, s};
  has_spare_ = true;
  return {u, s};
}

void Rng::normal_parts(size_t n, double* x, double* s) {
  size_t i = 0;
  if (n > 0 && has_spare_) {
    has_spare_ = false;
    x[0] = spare_.x;
    s[0] = spare_.s;
    i = 1;
  }
  // Each accepted pair gives two draws sharing s. Written unconditionally and kept by advancing:
  // a branch on the (random) acceptance would mispredict a fifth of the time.
  while (i + 1 < n) {
    const double u = 2.0 * uniform() - 1.0;
    const double v = 2.0 * uniform() - 1.0;
    const double q = u * u + v * v;
    x[i] = u;
    s[i] = q;
    x[i + 1] = v;
    s[i + 1] = q;
    i += static_cast<size_t>(q < 1.0 && q != 0.0) * 2;
  }
  // An odd count: the last draw is a single one, which leaves its pair's second as the spare.
  if (i < n) {
    const NormalParts p = normal_parts();
    x[i] = p.x;
    s[i] = p.s;
  }
}

std::vector<uint64_t> Rng::state() const {
  uint64_t x = 0, s = 0;
  std::memcpy(&x, &spare_.x, sizeof x);
  std::memcpy(&s, &spare_.s, sizeof s);
  return {seed_, s_[0], s_[1], s_[2], s_[3], has_spare_ ? 1u : 0u, x, s};
}

void Rng::restore(const std::vector<uint64_t>& w) {
  if (w.size() != 8 || w[5] > 1) throw std::invalid_argument("rng: not a generator's state");
  seed_ = w[0];
  for (int k = 0; k < 4; ++k) s_[k] = w[1 + k];
  has_spare_ = w[5] == 1;
  std::memcpy(&spare_.x, &w[6], sizeof spare_.x);
  std::memcpy(&spare_.s, &w[7], sizeof spare_.s);
}

Rng Rng::split(uint64_t stream) const {
  uint64_t x = seed_ ^ (0xd1b54a32d192ed03ULL * (stream + 1));
  return Rng(splitmix64(x));
}

}  // namespace sa_rl
