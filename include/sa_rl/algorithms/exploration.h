#pragma once

// DDPG's exploration noise as the reference has it (DeepRL's OrnsteinUhlenbeckProcess): per
// action dimension x <- x + theta (mu - x) dt + sigma sqrt(dt) N(0, 1), from x0 = 0, restarted
// at every episode's end. With theta 0.15, sigma 0.2, dt 0.01 the per-step increment's std is
// 0.02 and the stationary std sqrt(sigma^2 dt / (1 - (1 - theta dt)^2)) ~ 0.365.

#include <vector>

#include "sa_rl/common/rng.h"

namespace sa_rl::algorithms {

struct OuOptions {
  double theta = 0.15, sigma = 0.2, dt = 0.01, mu = 0.0;
};

class OrnsteinUhlenbeck {
 public:
  // Throws InputError unless size >= 1, theta >= 0, sigma >= 0, dt > 0 and theta * dt < 2.
  OrnsteinUhlenbeck(int size, OuOptions options);
  // Advances the process one step and returns it.
  const std::vector<double>& sample(Rng& rng);
  void reset();  // back to x0 = 0
  const std::vector<double>& value() const { return x_; }
  const OuOptions& options() const { return options_; }

  // The closed form of the process from x0 = 0: the std of x after `steps` steps, and the
  // correlation of x_t and x_{t+lag} in the stationary regime.
  static double std_after(const OuOptions& o, long steps);
  static double stationary_std(const OuOptions& o);
  static double stationary_correlation(const OuOptions& o, long lag);

 private:
  OuOptions options_;
  std::vector<double> x_;
};

}  // namespace sa_rl::algorithms
