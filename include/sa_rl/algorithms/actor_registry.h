#pragma once

// The live actor processes of a learner, for both families: who joined (a restarted actor, the
// same id in a new epoch, replaces its predecessor), when each was last heard (its 2 Hz status)
// and last delivered or was granted steps, and so which are dead (silent for actor_timeout)
// and which stalled (owing steps, no progress for stall_timeout). What a departure means for
// the steps (an on-policy grant given to others, an off-policy credit returned) is the
// family's. The clock is the caller's, so that tests drive it. No ROS.

#include <chrono>
#include <map>
#include <utility>
#include <vector>

#include "sa_rl/algorithms/actor_stream.h"
#include "sa_rl/algorithms/on_policy_iteration.h"

namespace sa_rl::algorithms {

class ActorRegistry {
 public:
  using Clock = std::chrono::steady_clock;
  using Time = Clock::time_point;

  // Throws InputError naming the setting for a timeout <= 0.
  ActorRegistry(double actor_timeout, double stall_timeout);

  bool known(const StreamId& stream) const { return actors_.count(stream) > 0; }
  size_t size() const { return actors_.size(); }
  // A heartbeat of a known process.
  void heard(const StreamId& stream, Time now);
  // The live processes a new process of `stream`'s actor id replaces (a restart): the caller
  // removes them, with what their departure means, before it admits the new one.
  std::vector<StreamId> predecessors(const StreamId& stream) const;
  void admit(const StreamId& stream, int envs, Time now);
  void remove(const StreamId& stream) { actors_.erase(stream); }
  // It delivered (or was granted) steps; every process at once (a new version's grants).
  void progressed(const StreamId& stream, Time now);
  void all_progressed(Time now);

  // The processes silent for more than actor_timeout, with their silence in seconds (the caller
  // removes each with what its departure means).
  std::vector<std::pair<StreamId, double>> dead(Time now) const;
  // Of `owing` (streams granted more than they delivered), the live ones without progress for
  // more than stall_timeout, with the seconds since their last progress.
  std::vector<std::pair<StreamId, double>> stalled(const std::vector<StreamId>& owing,
                                                   Time now) const;
  // The caller could not hear anyone since `deaf_from` (its update, or a checkpoint's copy under
  // its lock): heartbeats queued meanwhile are not late, so that time is not counted as silence.
  void excuse_silence_since(Time deaf_from, Time now);

  // The live processes with their env copies (the grants' shares), without `except` if given.
  LiveActors live(const StreamId* except = nullptr) const;

 private:
  struct Record {
    int envs = 1;
    Time heard, progress;
  };
  double actor_timeout_, stall_timeout_;
  std::map<StreamId, Record> actors_;
};

}  // namespace sa_rl::algorithms
