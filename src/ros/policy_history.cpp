#include "sa_rl/ros/policy_history.h"

#include <algorithm>

namespace sa_rl::ros_bridge {

PolicyHistory::PolicyHistory(size_t capacity) : capacity_(std::max<size_t>(capacity, 1)) {}

void PolicyHistory::add(uint64_t learner_epoch, PolicySnapshot policy) {
  auto p = std::make_shared<const PolicySnapshot>(std::move(policy));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // A version sent again (a latched topic on reconnection, new grants) replaces its entry.
    entries_.erase(std::remove_if(entries_.begin(), entries_.end(),
                                  [&](const Entry& e) {
                                    return e.epoch == learner_epoch &&
                                           e.policy->version == p->version;
                                  }),
                   entries_.end());
    entries_.push_back(Entry{learner_epoch, std::move(p)});
    while (entries_.size() > capacity_) entries_.pop_front();
    if (std::find(epochs_seen_.begin(), epochs_seen_.end(), learner_epoch) == epochs_seen_.end()) {
      epochs_seen_.push_back(learner_epoch);
      while (epochs_seen_.size() > 8) epochs_seen_.pop_front();
    }
  }
  arrived_.notify_all();
}

std::shared_ptr<const PolicySnapshot> PolicyHistory::kept(uint64_t epoch, uint64_t version) const {
  for (auto it = entries_.rbegin(); it != entries_.rend(); ++it) {
    if (it->epoch == epoch && it->policy->version == version) return it->policy;
  }
  return nullptr;
}

bool PolicyHistory::ahead(uint64_t epoch, uint64_t version) const {
  if (entries_.empty()) return true;
  const Entry& newest = entries_.back();
  if (epoch == newest.epoch) return version > newest.policy->version;
  // Another epoch: a learner started since (not seen yet), or one replaced since (seen).
  return std::find(epochs_seen_.begin(), epochs_seen_.end(), epoch) == epochs_seen_.end();
}

PolicyHistory::Lookup PolicyHistory::find(uint64_t epoch, uint64_t version,
                                          std::chrono::duration<double> wait) {
  std::unique_lock<std::mutex> lock(mutex_);
  auto exact = [&](std::shared_ptr<const PolicySnapshot> p) {
    return Lookup{p, true, p == entries_.back().policy};
  };
  if (auto p = kept(epoch, version)) return exact(p);
  const std::pair<uint64_t, uint64_t> wanted{epoch, version};
  if (ahead(epoch, version) && wait.count() > 0 && given_up_ != wanted) {
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(wait);
    // Until it arrives, or something newer does (then it never will).
    arrived_.wait_until(lock, deadline,
                        [&] { return kept(epoch, version) != nullptr || !ahead(epoch, version); });
    if (auto p = kept(epoch, version)) return exact(p);
    if (ahead(epoch, version)) given_up_ = wanted;
  }
  if (entries_.empty()) return Lookup{};
  return Lookup{entries_.back().policy, false, true};
}

std::shared_ptr<const PolicySnapshot> PolicyHistory::newest() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return entries_.empty() ? nullptr : entries_.back().policy;
}

size_t PolicyHistory::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return entries_.size();
}

}  // namespace sa_rl::ros_bridge
