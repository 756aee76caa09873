#pragma once

// The first `wanted` episodes of N env copies stepped in lock-step, in the order they started
// (step, then copy) rather than the order they finished. With one copy the two coincide; with
// several, "the first N finished" favours short episodes (a short episode ends before a long one
// that started earlier), which would bias an evaluation towards falls under attack.

#include <cstdint>
#include <vector>

#include "sa_rl/envs/vector_env.h"

namespace sa_rl::envs {

class StartOrderedEpisodes {
 public:
  // Throws std::invalid_argument unless copies >= 1 and wanted >= 1.
  StartOrderedEpisodes(int copies, int wanted);

  // Copy `copy` took one step; `ended` says it ended an episode, whose return and length are
  // `finished`'s. Steps of one copy come in order; copies may interleave in any way as long as
  // they advance together (VectorEnv's lock-step). Throws std::out_of_range on a bad copy.
  void step(int copy, bool ended, const FinishedEpisode& finished = {});

  // True once the `wanted` earliest-started episodes have all finished: no later step can add
  // an episode that started before them.
  bool complete() const;
  int finished() const { return static_cast<int>(done_.size()); }
  int wanted() const { return wanted_; }

  // The `wanted` earliest-started finished episodes in start order (fewer before complete());
  // each with its copy in FinishedEpisode::env.
  std::vector<FinishedEpisode> episodes() const;

 private:
  struct Started {
    int64_t step;  // the copy's step count when the episode began
    int copy;
    bool operator<(const Started& o) const {
      return step != o.step ? step < o.step : copy < o.copy;
    }
  };
  int wanted_;
  std::vector<int64_t> steps_;    // per copy: steps taken
  std::vector<Started> running_;  // per copy: the episode in progress
  std::vector<std::pair<Started, FinishedEpisode>> done_;
};

}  // namespace sa_rl::envs
