#pragma once

// The identity of one actor process, shared by the on-policy grants and the off-policy step
// credits.

#include <cstdint>
#include <tuple>

namespace sa_rl::algorithms {

// One actor process: the actor id names the node, the epoch the process (drawn at its start).
struct StreamId {
  uint32_t actor = 0;
  uint64_t epoch = 0;
  bool operator<(const StreamId& o) const {
    return std::tie(actor, epoch) < std::tie(o.actor, o.epoch);
  }
  bool operator==(const StreamId& o) const { return actor == o.actor && epoch == o.epoch; }
  bool operator!=(const StreamId& o) const { return !(*this == o); }
  // The reward filter's stream group: unique per process as long as epochs fit in 32 bits.
  uint64_t group() const { return (static_cast<uint64_t>(actor) << 32) | (epoch & 0xffffffffu); }
};

}  // namespace sa_rl::algorithms
