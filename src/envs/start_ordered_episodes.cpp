#include "sa_rl/envs/start_ordered_episodes.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace sa_rl::envs {

StartOrderedEpisodes::StartOrderedEpisodes(int copies, int wanted) : wanted_(wanted) {
  if (copies < 1) throw std::invalid_argument("StartOrderedEpisodes: copies must be >= 1");
  if (wanted < 1) throw std::invalid_argument("StartOrderedEpisodes: wanted must be >= 1");
  steps_.assign(static_cast<size_t>(copies), 0);
  running_.reserve(static_cast<size_t>(copies));
  for (int i = 0; i < copies; ++i) running_.push_back({0, i});
}

void StartOrderedEpisodes::step(int copy, bool ended, const FinishedEpisode& finished) {
  if (copy < 0 || copy >= static_cast<int>(steps_.size()))
    throw std::out_of_range("StartOrderedEpisodes: copy " + std::to_string(copy) + " of " +
                            std::to_string(steps_.size()));
  const size_t c = static_cast<size_t>(copy);
  ++steps_[c];
  if (!ended) return;
  FinishedEpisode e = finished;
  e.env = copy;
  done_.emplace_back(running_[c], e);
  running_[c] = {steps_[c], copy};
}

bool StartOrderedEpisodes::complete() const {
  // Every episode yet to finish started at or after the earliest running one.
  const Started first_running = *std::min_element(running_.begin(), running_.end());
  int before = 0;
  for (const auto& d : done_) before += d.first < first_running ? 1 : 0;
  return before >= wanted_;
}

std::vector<FinishedEpisode> StartOrderedEpisodes::episodes() const {
  std::vector<std::pair<Started, FinishedEpisode>> sorted = done_;
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  if (static_cast<int>(sorted.size()) > wanted_) sorted.resize(static_cast<size_t>(wanted_));
  std::vector<FinishedEpisode> out;
  out.reserve(sorted.size());
  for (const auto& s : sorted) out.push_back(s.second);
  return out;
}

}  // namespace sa_rl::envs
