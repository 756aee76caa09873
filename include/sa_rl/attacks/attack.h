#pragma once

// Attacks perturb a batch of normalized observations inside the l-inf ball of radius eps. One
// interface, a registry by name; every attack's output is projected onto the ball by
// `perturb_within_budget`, which also reports whether the attack itself stayed inside.

#include <memory>
#include <string>
#include <vector>

#include "sa_rl/common/rng.h"
#include "sa_rl/nn/tape.h"

namespace sa_rl::attacks {

class Attack {
 public:
  virtual ~Attack() = default;
  virtual const std::string& name() const = 0;
  // Perturbed observations (same shape); may leave the ball (the caller projects).
  virtual nn::Matrix perturb(const nn::Matrix& observations, double eps, Rng& rng) const = 0;
};

std::vector<std::string> attack_names();
// Throws InputError listing the valid names.
std::unique_ptr<Attack> make_attack(const std::string& name);

struct BudgetedPerturbation {
  nn::Matrix observations;  // within the ball
  long out_of_budget = 0;   // entries the attack put outside the ball (before projection)
};

// Runs the attack and enforces ||s' - s||_inf <= eps.
BudgetedPerturbation perturb_within_budget(const Attack& attack, const nn::Matrix& observations,
                                           double eps, Rng& rng);

}  // namespace sa_rl::attacks
