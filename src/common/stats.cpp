#include "sa_rl/common/stats.h"

#include <algorithm>
#include <cmath>

namespace sa_rl {

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  const size_t n = v.size(), mid = n / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(mid), v.end());
  if (n % 2) return v[mid];
  const double upper = v[mid];
  return 0.5 * (*std::max_element(v.begin(), v.begin() + static_cast<long>(mid)) + upper);
}

double seconds_left(double elapsed, double done, double left) {
  if (!(done > 0)) return std::nan("");
  return elapsed / done * std::max(left, 0.0);
}

}  // namespace sa_rl
