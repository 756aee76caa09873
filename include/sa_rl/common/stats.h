#pragma once

// Summary statistics of result vectors (returns, per-state certificates).

#include <vector>

namespace sa_rl {

// The middle value (the mean of the two middle ones for an even count); NaN when empty.
double median(std::vector<double> values);

// Units per second over about the last `horizon` seconds (weights decay exponentially with
// age), so that a progress ETA follows a change of pace (SA-DDPG's regularizer halves the update
// rate at 1M steps; a resumed run's earlier steps are not this process's).
class RecentRate {
 public:
  explicit RecentRate(double horizon_seconds) : horizon_(horizon_seconds) {}
  void add(double seconds, double units);
  double per_second() const;  // NaN until time has passed
  // Seconds for `left` more units at the recent rate (0 when nothing is left, NaN before a rate).
  double seconds_for(double left) const;

 private:
  double horizon_, seconds_ = 0, units_ = 0;
};

}  // namespace sa_rl
