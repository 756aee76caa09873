#pragma once

// Flow control of an off-policy learner fed by asynchronous actors, in the spirit of Reverb's
// SampleToInsertRatio: after `min_steps` env steps (the warm-up), the learner may do an update
// only while updates <= (steps - min_steps + 1) * ratio, and the actors may step only while
// steps <= min_steps + (updates + slack) / ratio. Whichever side runs ahead waits, so the
// ratio of updates to env steps stays within slack of its target however fast either side is.
// StepCredits hands the actors' side out to the live actor processes as cumulative step
// counts each may reach.

#include <cstddef>
#include <cstdint>
#include <map>
#include <vector>

#include "sa_rl/algorithms/actor_stream.h"

namespace sa_rl::algorithms {

struct RateLimiterOptions {
  double updates_per_step = 1.0;
  int64_t min_steps = 10000;  // steps before the first update (the warm-up)
  int64_t slack = 256;        // steps the actors may run ahead of the ratio
};

class RateLimiter {
 public:
  // Throws InputError naming the option for a ratio <= 0, negative min_steps or slack < 1.
  explicit RateLimiter(RateLimiterOptions options);

  bool can_update() const;
  void record_update() { ++updates_; }
  void record_steps(int64_t steps) { steps_ += steps; }
  // Env steps the learner may have received in all (the actors' side of the limit).
  int64_t step_allowance() const;
  // updates / (steps - min_steps); 0 before the warm-up ends.
  double ratio() const;
  int64_t steps() const { return steps_; }
  int64_t updates() const { return updates_; }
  // Continues from a checkpoint's counts.
  void restore(int64_t steps, int64_t updates);
  const RateLimiterOptions& options() const { return options_; }

 private:
  RateLimiterOptions options_;
  int64_t steps_ = 0, updates_ = 0;
};

class StepCredits {
 public:
  // A process joins having stepped `stepped` steps already (its credit starts there); each
  // credit it gets is a multiple of `quantum` (its chunk: envs x chunk steps).
  void join(const StreamId& stream, int64_t stepped, int64_t quantum);
  void leave(const StreamId& stream);  // its unused credit returns to the pool
  bool has(const StreamId& stream) const { return actors_.count(stream) > 0; }
  // What the process says it has stepped (its heartbeat) and what the learner received from it:
  // credit is in use until both have passed it (steps stepped but lost are not in flight).
  void stepped(const StreamId& stream, int64_t steps);
  void received(const StreamId& stream, int64_t steps);
  // Hands out what `allowance` leaves after the `received_total` steps and the credit in use,
  // in quanta, to the processes using least, none holding more than max(quantum, cap) unused;
  // among those using equally little, to the one granted least since it joined (else processes
  // that use their credit at once would all tie at zero and the first in order would take every
  // quantum). True if any credit grew.
  bool distribute(int64_t allowance, int64_t received_total, int64_t cap);
  // Each process's cumulative credit: it may step until its own count reaches it.
  std::vector<std::pair<StreamId, int64_t>> credits() const;
  int64_t outstanding() const;  // credit handed out and not yet used
  int64_t largest_quantum() const;
  size_t size() const { return actors_.size(); }

 private:
  struct Actor {
    int64_t credit = 0, stepped = 0, received = 0, quantum = 1;
    int64_t granted = 0;  // credit handed out since the process joined
    int64_t unused() const;
  };
  std::map<StreamId, Actor> actors_;
};

}  // namespace sa_rl::algorithms
