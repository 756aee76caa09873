#include "sa_rl/attacks/attack.h"

#include <functional>
#include <stdexcept>
#include <utility>

#include "sa_rl/common/error.h"

namespace sa_rl::attacks {
namespace {

class NoAttack : public Attack {
 public:
  const std::string& name() const override { return name_; }
  nn::Matrix perturb(const nn::Matrix& obs, double, Rng&) const override { return obs; }

 private:
  std::string name_ = "none";
};

// Uniform in the ball.
class RandomAttack : public Attack {
 public:
  const std::string& name() const override { return name_; }
  nn::Matrix perturb(const nn::Matrix& obs, double eps, Rng& rng) const override {
    nn::Matrix out = obs;
    for (Eigen::Index i = 0; i < out.size(); ++i)
      out.data()[i] += static_cast<float>(rng.uniform(-eps, eps));
    return out;
  }

 private:
  std::string name_ = "random";
};

const std::vector<std::pair<std::string, std::function<std::unique_ptr<Attack>()>>>& registry() {
  static const std::vector<std::pair<std::string, std::function<std::unique_ptr<Attack>()>>> table =
      {
          {"none", [] { return std::make_unique<NoAttack>(); }},
          {"random", [] { return std::make_unique<RandomAttack>(); }},
      };
  return table;
}

}  // namespace

std::vector<std::string> attack_names() {
  std::vector<std::string> names;
  for (const auto& e : registry()) names.push_back(e.first);
  return names;
}

std::unique_ptr<Attack> make_attack(const std::string& name) {
  for (const auto& e : registry()) {
    if (e.first == name) return e.second();
  }
  std::string names;
  for (const auto& e : registry()) names += (names.empty() ? "" : ", ") + e.first;
  throw InputError("unknown attack '" + name + "' (attacks: " + names + ")");
}

BudgetedPerturbation perturb_within_budget(const Attack& attack, const nn::Matrix& obs, double eps,
                                           Rng& rng) {
  if (!(eps >= 0) || !std::isfinite(eps)) throw InputError("eps: expected a finite number >= 0");
  BudgetedPerturbation out;
  out.observations = attack.perturb(obs, eps, rng);
  if (out.observations.rows() != obs.rows() || out.observations.cols() != obs.cols()) {
    throw std::logic_error("attack " + attack.name() + " changed the batch shape");
  }
  const float e = static_cast<float>(eps);
  for (Eigen::Index i = 0; i < obs.size(); ++i) {
    const float lo = obs.data()[i] - e, hi = obs.data()[i] + e;
    float& v = out.observations.data()[i];
    if (!(v >= lo && v <= hi)) {
      ++out.out_of_budget;
      v = std::isfinite(v) ? std::min(std::max(v, lo), hi) : obs.data()[i];
    }
  }
  return out;
}

}  // namespace sa_rl::attacks
