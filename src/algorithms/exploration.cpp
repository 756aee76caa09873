#include "sa_rl/algorithms/exploration.h"

#include <cmath>

#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {

OrnsteinUhlenbeck::OrnsteinUhlenbeck(int size, OuOptions options)
    : options_(options), x_(static_cast<size_t>(std::max(size, 0)), 0.0) {
  if (size < 1) throw InputError("ou noise: expected an action size >= 1");
  if (!(options.theta >= 0) || !std::isfinite(options.theta))
    throw InputError("ou_theta: expected a finite number >= 0");
  if (!(options.sigma >= 0) || !std::isfinite(options.sigma))
    throw InputError("ou_sigma: expected a finite number >= 0");
  if (!(options.dt > 0) || !std::isfinite(options.dt))
    throw InputError("ou_dt: expected a finite number > 0");
  if (!(options.theta * options.dt < 2)) throw InputError("ou_theta * ou_dt: expected < 2");
}

const std::vector<double>& OrnsteinUhlenbeck::sample(Rng& rng) {
  const double noise = options_.sigma * std::sqrt(options_.dt);
  for (double& x : x_) x += options_.theta * (options_.mu - x) * options_.dt + noise * rng.normal();
  return x_;
}

void OrnsteinUhlenbeck::reset() {
  for (double& x : x_) x = 0.0;
}

namespace {
double decay(const OuOptions& o) { return 1.0 - o.theta * o.dt; }
}  // namespace

double OrnsteinUhlenbeck::std_after(const OuOptions& o, long steps) {
  // x_t = a x_{t-1} + sigma sqrt(dt) xi: Var x_t = sigma^2 dt sum_{k<t} a^{2k}.
  const double a2 = decay(o) * decay(o);
  const double per_step = o.sigma * o.sigma * o.dt;
  const double sum = a2 == 1.0 ? static_cast<double>(steps)
                               : (1.0 - std::pow(a2, static_cast<double>(steps))) / (1.0 - a2);
  return std::sqrt(per_step * sum);
}

double OrnsteinUhlenbeck::stationary_std(const OuOptions& o) {
  const double a = decay(o);
  return std::sqrt(o.sigma * o.sigma * o.dt / (1.0 - a * a));
}

double OrnsteinUhlenbeck::stationary_correlation(const OuOptions& o, long lag) {
  return std::pow(decay(o), static_cast<double>(lag));
}

}  // namespace sa_rl::algorithms
