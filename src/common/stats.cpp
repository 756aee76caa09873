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

void RecentRate::add(double seconds, double units) {
  if (!(seconds >= 0) || !std::isfinite(units)) return;
  const double keep = std::exp(-seconds / horizon_);
  seconds_ = seconds_ * keep + seconds;
  units_ = units_ * keep + units;
}

double RecentRate::per_second() const { return seconds_ > 0 ? units_ / seconds_ : std::nan(""); }

double RecentRate::seconds_for(double left) const {
  if (!(left > 0)) return 0;
  const double rate = per_second();
  return rate > 0 ? left / rate : std::nan("");
}

}  // namespace sa_rl
