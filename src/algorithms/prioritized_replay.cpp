#include "sa_rl/algorithms/prioritized_replay.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {

PrioritizedSampler::PrioritizedSampler(int64_t capacity, double alpha)
    : capacity_(capacity), alpha_(alpha) {
  if (capacity < 1) throw InputError("prioritized replay: capacity must be >= 1");
  if (!(alpha >= 0 && alpha <= 10)) throw InputError("per_alpha: expected a number in [0, 10]");
  leaves_ = 1;
  while (leaves_ < capacity) leaves_ *= 2;
  raw_.assign(static_cast<size_t>(capacity), 0.0);
  sum_.assign(static_cast<size_t>(2 * leaves_), 0.0);
  min_.assign(static_cast<size_t>(2 * leaves_), std::numeric_limits<double>::infinity());
}

void PrioritizedSampler::set(int64_t slot, double raw) {
  raw_[static_cast<size_t>(slot)] = raw;
  const double p = std::pow(raw, alpha_);
  size_t node = static_cast<size_t>(leaves_ + slot);
  sum_[node] = p;
  min_[node] = p;
  for (node /= 2; node >= 1; node /= 2) {
    sum_[node] = sum_[2 * node] + sum_[2 * node + 1];
    min_[node] = std::min(min_[2 * node], min_[2 * node + 1]);
  }
}

void PrioritizedSampler::on_insert(int64_t slot) {
  if (slot < 0 || slot >= capacity_) throw std::out_of_range("PrioritizedSampler: bad slot");
  set(slot, max_priority_);
}

std::vector<int64_t> PrioritizedSampler::sample(int batch, int64_t size, Rng& rng) const {
  if (size < 1 || size > capacity_ || raw_[static_cast<size_t>(size - 1)] == 0.0) {
    throw std::logic_error("PrioritizedSampler::sample: no transitions to sample");
  }
  std::vector<int64_t> out(static_cast<size_t>(batch));
  const double total = sum_[1];
  for (int64_t& slot : out) {
    double u = rng.uniform() * total;
    size_t node = 1;
    while (node < static_cast<size_t>(leaves_)) {
      if (u < sum_[2 * node] || sum_[2 * node + 1] == 0.0) {
        node = 2 * node;
      } else {
        u -= sum_[2 * node];
        node = 2 * node + 1;
      }
    }
    // Rounding can land on an empty leaf at the right edge; fall back to the last used slot.
    slot = std::min<int64_t>(static_cast<int64_t>(node) - leaves_, size - 1);
  }
  return out;
}

std::vector<float> PrioritizedSampler::weights(const std::vector<int64_t>& slots, double beta,
                                               int64_t size) const {
  const double total = sum_[1];
  const double p_min = min_[1] / total;
  const double max_weight = std::pow(static_cast<double>(size) * p_min, -beta);
  std::vector<float> w;
  w.reserve(slots.size());
  for (const int64_t slot : slots) {
    const double p = sum_[static_cast<size_t>(leaves_ + slot)] / total;
    w.push_back(static_cast<float>(std::pow(static_cast<double>(size) * p, -beta) / max_weight));
  }
  return w;
}

void PrioritizedSampler::update(const std::vector<int64_t>& slots,
                                const std::vector<double>& priorities) {
  if (slots.size() != priorities.size()) {
    throw std::invalid_argument("PrioritizedSampler::update: sizes differ");
  }
  for (size_t k = 0; k < slots.size(); ++k) {
    const double p = priorities[k];
    if (!(p > 0) || !std::isfinite(p)) {
      throw std::invalid_argument("PrioritizedSampler::update: priority must be finite and > 0");
    }
    if (slots[k] < 0 || slots[k] >= capacity_) {
      throw std::out_of_range("PrioritizedSampler::update: bad slot");
    }
    set(slots[k], p);
    max_priority_ = std::max(max_priority_, p);
  }
}

double PrioritizedSampler::priority(int64_t slot) const { return raw_.at(slot); }

double PrioritizedSampler::probability(int64_t slot) const {
  return sum_[static_cast<size_t>(leaves_ + slot)] / sum_[1];
}

std::string PrioritizedSampler::serialize() const {
  std::ostringstream header;
  header.precision(17);
  header << "sa_rl.per 1 " << capacity_ << " " << alpha_ << " " << max_priority_ << "\n";
  std::string out = header.str();
  const size_t at = out.size();
  out.resize(at + raw_.size() * sizeof(double));
  std::memcpy(&out[at], raw_.data(), raw_.size() * sizeof(double));
  return out;
}

PrioritizedSampler PrioritizedSampler::deserialize(const std::string& data,
                                                   int64_t expected_capacity,
                                                   const std::string& name) {
  const size_t eol = data.find('\n');
  if (eol == std::string::npos || eol > 200) throw InputError(name + ": no header line");
  std::istringstream header(data.substr(0, eol));
  std::string magic;
  int version = 0;
  int64_t capacity = 0;
  double alpha = 0, max_priority = 0;
  if (!(header >> magic >> version >> capacity >> alpha >> max_priority) || magic != "sa_rl.per" ||
      version != 1) {
    throw InputError(name + ": expected the header 'sa_rl.per 1 capacity alpha max_priority'");
  }
  if (capacity != expected_capacity) {
    throw InputError(name + ": capacity " + std::to_string(capacity) + ", expected " +
                     std::to_string(expected_capacity));
  }
  if (!(max_priority > 0) || !std::isfinite(max_priority)) {
    throw InputError(name + ": bad max_priority");
  }
  PrioritizedSampler s(capacity, alpha);
  if (data.size() != eol + 1 + static_cast<size_t>(capacity) * sizeof(double)) {
    throw InputError(name + ": truncated or oversized priorities");
  }
  std::vector<double> raw(static_cast<size_t>(capacity));
  std::memcpy(raw.data(), data.data() + eol + 1, raw.size() * sizeof(double));
  for (int64_t i = 0; i < capacity; ++i) {
    const double p = raw[static_cast<size_t>(i)];
    if (p == 0.0) continue;
    if (!(p > 0) || !std::isfinite(p)) throw InputError(name + ": bad priority");
    s.set(i, p);
  }
  s.max_priority_ = max_priority;
  return s;
}

double per_beta_at(double beta_start, int64_t from, int64_t to, int64_t env_steps) {
  if (to <= from) return 1.0;
  if (env_steps <= from) return beta_start;
  const double f = std::min(1.0, static_cast<double>(env_steps - from) / (to - from));
  return beta_start + f * (1.0 - beta_start);
}

}  // namespace sa_rl::algorithms
