#include "sa_rl/algorithms/on_policy_iteration.h"

#include <algorithm>

namespace sa_rl::algorithms {

std::vector<std::pair<StreamId, long>> split_steps(long steps, const LiveActors& live) {
  std::vector<std::pair<StreamId, long>> shares;
  if (live.empty() || steps <= 0) return shares;
  const long n = static_cast<long>(live.size());
  long left = steps;
  for (const auto& [stream, envs] : live) {
    const long unit = std::max(envs, 1);
    const long share = steps / n / unit * unit;
    shares.emplace_back(stream, share);
    left -= share;
  }
  // The rest one unit at a time, round-robin, so that shares differ by at most a unit.
  for (bool progress = true; left > 0 && progress;) {
    progress = false;
    for (auto& [stream, share] : shares) {
      const long unit = std::max(live.at(stream), 1);
      if (unit <= left) {
        share += unit;
        left -= unit;
        progress = true;
      }
      if (left == 0) break;
    }
  }
  if (left != 0) return {};
  shares.erase(
      std::remove_if(shares.begin(), shares.end(), [](const auto& s) { return s.second == 0; }),
      shares.end());
  return shares;
}

bool SequenceTracker::accept(const StreamId& stream, uint64_t sequence) {
  auto it = highest_.find(stream);
  if (it != highest_.end() && sequence <= it->second) return false;
  highest_[stream] = sequence;
  return true;
}

void OnPolicyIteration::begin(const LiveActors& live) {
  received_ = 0;
  next_grant_ = 1;
  grants_.clear();
  allowance_.clear();
  delivered_.clear();
  chunks_.clear();
  cut_after_.clear();
  grant(split_steps(steps_, live));
}

void OnPolicyIteration::grant(const std::vector<std::pair<StreamId, long>>& shares) {
  for (const auto& [stream, steps] : shares) {
    grants_.push_back({next_grant_++, stream, steps});
    allowance_[stream] += steps;
  }
}

OnPolicyIteration::Verdict OnPolicyIteration::add(const StreamId& stream, uint64_t sequence,
                                                  StepChunk chunk, long* refused_steps) {
  if (refused_steps != nullptr) *refused_steps = 0;
  const long n = static_cast<long>(chunk.steps) * chunk.envs;
  const auto allowance = allowance_.find(stream);
  if (allowance == allowance_.end()) {
    if (refused_steps != nullptr) *refused_steps = n;
    return Verdict::kNoGrant;
  }
  long& delivered = delivered_[stream];
  const long room = allowance->second - delivered;
  // Grants are whole steps of the stream's copies, so the room is too.
  const int fits = chunk.envs > 0 ? static_cast<int>(room / chunk.envs) : 0;
  Verdict verdict = Verdict::kAccepted;
  if (n > room) {
    if (fits <= 0) {
      if (refused_steps != nullptr) *refused_steps = n;
      return Verdict::kOverGrant;
    }
    if (refused_steps != nullptr) *refused_steps = n - static_cast<long>(fits) * chunk.envs;
    chunk = first_steps(std::move(chunk), fits);
    verdict = Verdict::kTruncated;
    // Its trajectory goes on beyond the steps refused: a later chunk does not continue it.
    cut_after_[stream].insert(sequence);
  }
  const long taken = static_cast<long>(chunk.steps) * chunk.envs;
  delivered += taken;
  received_ += taken;
  chunks_[stream].emplace(sequence, std::move(chunk));
  return verdict;
}

bool OnPolicyIteration::revoke(const StreamId& stream, const LiveActors& live) {
  const auto allowance = allowance_.find(stream);
  if (allowance == allowance_.end()) return false;
  const long delivered = received(stream);
  if (allowance->second == delivered) return false;
  allowance->second = delivered;
  // The message says so too: the stream's grants, in order, add up to what it delivered.
  long left = delivered;
  for (Grant& g : grants_) {
    if (g.stream != stream) continue;
    g.steps = std::min(g.steps, left);
    left -= g.steps;
  }
  grant_unassigned(live);
  return true;
}

bool OnPolicyIteration::grant_unassigned(const LiveActors& live) {
  const long rest = unassigned();
  if (rest <= 0) return false;
  const auto shares = split_steps(rest, live);
  if (shares.empty()) return false;
  grant(shares);
  return true;
}

bool OnPolicyIteration::rebalance(const LiveActors& live) {
  const long outstanding = steps_ - received_;
  if (outstanding <= 0) return false;
  const auto shares = split_steps(outstanding, live);
  if (shares.empty()) return false;
  // Each stream keeps what it delivered plus its share of what is still to come.
  std::map<StreamId, long> left;
  for (const auto& [stream, steps] : allowance_) left[stream] = received(stream);
  for (const auto& [stream, share] : shares) left[stream] = received(stream) + share;
  bool changed = false;
  for (Grant& g : grants_) {
    long& rest = left[g.stream];
    const long steps = std::min(g.steps, rest);
    changed = changed || steps != g.steps;
    g.steps = steps;
    rest -= steps;
  }
  allowance_.clear();
  for (const Grant& g : grants_) allowance_[g.stream] += g.steps;
  std::vector<std::pair<StreamId, long>> more;
  for (const auto& [stream, steps] : left) {
    if (steps > 0) more.emplace_back(stream, steps);
  }
  grant(more);
  return changed || !more.empty();
}

long OnPolicyIteration::received(const StreamId& stream) const {
  const auto it = delivered_.find(stream);
  return it == delivered_.end() ? 0 : it->second;
}

long OnPolicyIteration::granted(const StreamId& stream) const {
  const auto it = allowance_.find(stream);
  return it == allowance_.end() ? 0 : it->second;
}

long OnPolicyIteration::unassigned() const {
  long granted = 0;
  for (const auto& [stream, steps] : allowance_) granted += steps;
  return steps_ - granted;
}

std::vector<StreamId> OnPolicyIteration::streams_owing() const {
  std::vector<StreamId> out;
  for (const auto& [stream, steps] : allowance_) {
    if (received(stream) < steps) out.push_back(stream);
  }
  return out;
}

std::vector<OnPolicyIteration::Segment> OnPolicyIteration::take_segments() {
  std::vector<Segment> out;
  for (auto& [stream, chunks] : chunks_) {
    uint64_t next = 0;
    bool cut = true;  // the previous chunk ended its trajectory (or there is none)
    const std::set<uint64_t>& cuts = cut_after_[stream];
    for (auto& [sequence, chunk] : chunks) {
      if (cut || sequence != next || chunk.envs != out.back().chunks.back().envs) {
        out.push_back({stream, sequence, {}});
      }
      out.back().chunks.push_back(std::move(chunk));
      next = sequence + 1;
      cut = cuts.count(sequence) > 0;
    }
  }
  chunks_.clear();
  cut_after_.clear();
  return out;
}

}  // namespace sa_rl::algorithms
