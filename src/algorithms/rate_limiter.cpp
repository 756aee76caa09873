#include "sa_rl/algorithms/rate_limiter.h"

#include <algorithm>
#include <cmath>

#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {

RateLimiter::RateLimiter(RateLimiterOptions options) : options_(options) {
  if (!(options.updates_per_step > 0) || !std::isfinite(options.updates_per_step))
    throw InputError("updates_per_step: expected a finite number > 0");
  if (options.min_steps < 0) throw InputError("warmup_steps: expected an integer >= 0");
  if (options.slack < 1) throw InputError("rate_slack: expected an integer >= 1");
}

bool RateLimiter::can_update() const {
  if (steps_ < std::max<int64_t>(options_.min_steps, 1)) return false;
  return static_cast<double>(updates_ + 1) <=
         static_cast<double>(steps_ - options_.min_steps + 1) * options_.updates_per_step;
}

int64_t RateLimiter::step_allowance() const {
  return options_.min_steps +
         static_cast<int64_t>(std::floor(static_cast<double>(updates_ + options_.slack) /
                                         options_.updates_per_step));
}

double RateLimiter::ratio() const {
  const int64_t after = steps_ - options_.min_steps;
  return after > 0 ? static_cast<double>(updates_) / static_cast<double>(after) : 0.0;
}

void RateLimiter::restore(int64_t steps, int64_t updates) {
  if (steps < 0 || updates < 0) throw InputError("rate limiter: negative counts");
  steps_ = steps;
  updates_ = updates;
}

int64_t StepCredits::Actor::unused() const {
  return std::max<int64_t>(0, credit - std::max(stepped, received));
}

void StepCredits::join(const StreamId& stream, int64_t stepped, int64_t quantum) {
  Actor a;
  a.credit = a.stepped = a.received = std::max<int64_t>(0, stepped);
  a.quantum = std::max<int64_t>(1, quantum);
  actors_[stream] = a;
}

void StepCredits::leave(const StreamId& stream) { actors_.erase(stream); }

void StepCredits::stepped(const StreamId& stream, int64_t steps) {
  auto it = actors_.find(stream);
  if (it != actors_.end()) it->second.stepped = std::max(it->second.stepped, steps);
}

void StepCredits::received(const StreamId& stream, int64_t steps) {
  auto it = actors_.find(stream);
  if (it != actors_.end()) it->second.received += steps;
}

int64_t StepCredits::outstanding() const {
  int64_t sum = 0;
  for (const auto& [stream, a] : actors_) sum += a.unused();
  return sum;
}

int64_t StepCredits::largest_quantum() const {
  int64_t q = 1;
  for (const auto& [stream, a] : actors_) q = std::max(q, a.quantum);
  return q;
}

bool StepCredits::distribute(int64_t allowance, int64_t received_total, int64_t cap) {
  int64_t available = allowance - received_total - outstanding();
  bool changed = false;
  for (;;) {
    Actor* taker = nullptr;
    for (auto& [stream, a] : actors_) {
      if (a.quantum > available || a.unused() + a.quantum > std::max(a.quantum, cap)) continue;
      if (taker == nullptr || a.unused() < taker->unused() ||
          (a.unused() == taker->unused() && a.granted < taker->granted))
        taker = &a;
    }
    if (taker == nullptr) return changed;
    taker->credit += taker->quantum;
    taker->granted += taker->quantum;
    available -= taker->quantum;
    changed = true;
  }
}

std::vector<std::pair<StreamId, int64_t>> StepCredits::credits() const {
  std::vector<std::pair<StreamId, int64_t>> out;
  for (const auto& [stream, a] : actors_) out.emplace_back(stream, a.credit);
  return out;
}

}  // namespace sa_rl::algorithms
