#include <gtest/gtest.h>

#include <cmath>

#include "sa_rl/attacks/attack.h"
#include "sa_rl/common/error.h"

namespace sa_rl::attacks {
namespace {

// An attack that ignores its budget, to test the projection.
class Overshoot : public Attack {
 public:
  const std::string& name() const override { return name_; }
  nn::Matrix perturb(const nn::Matrix& obs, double eps, const Victim&, Rng&) const override {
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
  Rng init(4);
  nn::Network mean =
      nn::Network::mlp(11, {16, 16}, 3, nn::Activation::kTanh, nn::Activation::kIdentity);
  mean.initialize_orthogonal(init, std::sqrt(2.0), 1.0);
  nn::Network value =
      nn::Network::mlp(11, {16}, 1, nn::Activation::kTanh, nn::Activation::kIdentity);
  value.initialize_orthogonal(init, std::sqrt(2.0), 1.0);
  nn::Network q = nn::Network::mlp(14, {16}, 1, nn::Activation::kRelu, nn::Activation::kIdentity);
  q.initialize_orthogonal(init, std::sqrt(2.0), 1.0);
  Victim victim;
  victim.policy_mean = &mean;
  victim.log_std = {-0.5f, 0.0f, 0.3f};
  victim.value = &value;
  victim.rs_critic = &q;
  for (const std::string& name : attack_names()) {
    const auto attack = make_attack(name);
    for (double eps : {0.0, 0.01, 0.3}) {
      const BudgetedPerturbation p = perturb_within_budget(*attack, x, eps, victim, rng);
      EXPECT_EQ(p.out_of_budget, 0) << name;
      EXPECT_LE((p.observations - x).cwiseAbs().maxCoeff(), static_cast<float>(eps) + 1e-6f)
          << name;
    }
  }
  EXPECT_EQ(perturb_within_budget(*make_attack("none"), x, 0.3, victim, rng).observations, x);
  for (const std::string& name : {"random", "critic", "mad", "rs", "rs_mad"}) {
    const nn::Matrix r =
        perturb_within_budget(*make_attack(name), x, 0.3, victim, rng).observations;
    EXPECT_GT((r - x).cwiseAbs().maxCoeff(), 0.25f) << name << " does use the ball";
  }
}

TEST(Attacks, OutOfBudgetOutputIsProjectedAndCounted) {
  Rng rng(2);
  const nn::Matrix x = nn::Matrix::Random(4, 3);
  const BudgetedPerturbation p = perturb_within_budget(Overshoot(), x, 0.1, Victim{}, rng);
  EXPECT_EQ(p.out_of_budget, 12);
  EXPECT_LE((p.observations - x).cwiseAbs().maxCoeff(), 0.1f + 1e-6f);
  EXPECT_EQ(p.observations(0, 0), x(0, 0));  // a NaN falls back to the clean value
}

TEST(Attacks, BadInput) {
  try {
    make_attack("fgsm");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "unknown attack 'fgsm' (attacks: none, random, critic, mad, rs, rs_mad)");
  }
  Rng rng(3);
  EXPECT_THROW(
      perturb_within_budget(*make_attack("random"), nn::Matrix::Zero(1, 1), -0.1, Victim{}, rng),
      InputError);
  // An attack without what it needs says so; rs says how to get a critic.
  try {
    perturb_within_budget(*make_attack("rs"), nn::Matrix::Zero(1, 11), 0.1, Victim{}, rng);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("rs_train"), std::string::npos) << e.what();
  }
  EXPECT_THROW(
      perturb_within_budget(*make_attack("critic"), nn::Matrix::Zero(1, 11), 0.1, Victim{}, rng),
      InputError);
  AttackOptions bad;
  bad.rs_mad_alpha = 2;
  EXPECT_THROW(make_attack("rs_mad", bad), InputError);
}

}  // namespace
}  // namespace sa_rl::attacks
