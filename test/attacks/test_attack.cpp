#include <gtest/gtest.h>

#include "sa_rl/attacks/attack.h"
#include "sa_rl/common/error.h"

namespace sa_rl::attacks {
namespace {

// An attack that ignores its budget, to test the projection.
class Overshoot : public Attack {
 public:
  const std::string& name() const override { return name_; }
  nn::Matrix perturb(const nn::Matrix& obs, double eps, Rng&) const override {
    nn::Matrix out = obs;
    out.array() += static_cast<float>(3 * eps);
    out(0, 0) = std::nanf("");
    return out;
  }

 private:
  std::string name_ = "overshoot";
};

TEST(Attacks, EveryRegisteredAttackStaysInTheBall) {
  Rng rng(1);
  const nn::Matrix x = nn::Matrix::Random(64, 11) * 5.0f;
  for (const std::string& name : attack_names()) {
    const auto attack = make_attack(name);
    for (double eps : {0.0, 0.01, 0.3}) {
      const BudgetedPerturbation p = perturb_within_budget(*attack, x, eps, rng);
      EXPECT_EQ(p.out_of_budget, 0) << name;
      EXPECT_LE((p.observations - x).cwiseAbs().maxCoeff(), static_cast<float>(eps) + 1e-6f)
          << name;
    }
  }
  EXPECT_EQ(perturb_within_budget(*make_attack("none"), x, 0.3, rng).observations, x);
  const nn::Matrix r = perturb_within_budget(*make_attack("random"), x, 0.3, rng).observations;
  EXPECT_GT((r - x).cwiseAbs().maxCoeff(), 0.25f);  // it does use the ball
}

TEST(Attacks, OutOfBudgetOutputIsProjectedAndCounted) {
  Rng rng(2);
  const nn::Matrix x = nn::Matrix::Random(4, 3);
  const BudgetedPerturbation p = perturb_within_budget(Overshoot(), x, 0.1, rng);
  EXPECT_EQ(p.out_of_budget, 12);
  EXPECT_LE((p.observations - x).cwiseAbs().maxCoeff(), 0.1f + 1e-6f);
  EXPECT_EQ(p.observations(0, 0), x(0, 0));  // a NaN falls back to the clean value
}

TEST(Attacks, BadInput) {
  try {
    make_attack("fgsm");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "unknown attack 'fgsm' (attacks: none, random)");
  }
  Rng rng(3);
  EXPECT_THROW(perturb_within_budget(*make_attack("random"), nn::Matrix::Zero(1, 1), -0.1, rng),
               InputError);
}

}  // namespace
}  // namespace sa_rl::attacks
