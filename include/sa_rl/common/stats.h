#pragma once

// Summary statistics of result vectors (returns, per-state certificates).

#include <vector>

namespace sa_rl {

// The middle value (the mean of the two middle ones for an even count); NaN when empty.
double median(std::vector<double> values);

// Seconds until `left` more units at the rate of this process (`done` units in `elapsed` s).
// A resumed run's earlier units are not in `done`: their time is not in `elapsed`. NaN until
// this process has done a unit.
double seconds_left(double elapsed, double done, double left);

}  // namespace sa_rl
