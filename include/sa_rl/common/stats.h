#pragma once

// Summary statistics of result vectors (returns, per-state certificates).

#include <vector>

namespace sa_rl {

// The middle value (the mean of the two middle ones for an even count); NaN when empty.
double median(std::vector<double> values);

}  // namespace sa_rl
