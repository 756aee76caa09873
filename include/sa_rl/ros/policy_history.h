#pragma once

// The last few policies a node received, by (learner epoch, version), so that an answer is
// computed against the network its caller acts with. The policy reaches each node on its own
// connection: an actor can act with a version that has not arrived here yet, and an off-policy
// actor can still act with one that has been replaced here.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <utility>

#include "sa_rl/algorithms/checkpoint.h"

namespace sa_rl::ros_bridge {

using algorithms::PolicySnapshot;

class PolicyHistory {
 public:
  explicit PolicyHistory(size_t capacity = 4);

  // Keeps `policy` as the newest (the oldest kept one goes when full) and wakes the waiters.
  void add(uint64_t learner_epoch, PolicySnapshot policy);

  struct Lookup {
    std::shared_ptr<const PolicySnapshot> policy;  // null: none received
    bool exact = false;                            // policy is (epoch, version)
    bool newest = false;                           // policy is the newest received
  };
  // The policy (epoch, version) if kept. If not, and it is newer than the newest received (a
  // higher version, or a learner epoch not seen here: on its way), waits up to `wait` for it,
  // once per (epoch, version): a version whose wait ran out is not waited for again. Otherwise,
  // or when the wait runs out, the newest, not exact.
  Lookup find(uint64_t epoch, uint64_t version, std::chrono::duration<double> wait);

  std::shared_ptr<const PolicySnapshot> newest() const;
  size_t size() const;

 private:
  struct Entry {
    uint64_t epoch;
    std::shared_ptr<const PolicySnapshot> policy;
  };
  std::shared_ptr<const PolicySnapshot> kept(uint64_t epoch, uint64_t version) const;
  bool ahead(uint64_t epoch, uint64_t version) const;

  const size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable arrived_;
  std::deque<Entry> entries_;         // oldest first
  std::deque<uint64_t> epochs_seen_;  // the last few learner epochs received, newest last
  std::optional<std::pair<uint64_t, uint64_t>> given_up_;  // the last wait that ran out
};

}  // namespace sa_rl::ros_bridge
